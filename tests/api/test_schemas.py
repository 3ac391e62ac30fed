"""The API models against the planner's types: one source of truth for each fact."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from typing import get_args

from app.api.schemas import ContainerDims, MethodName, PlanOptions, PlanReportOut
from app.cli import build_parser
from app.options import PlanningOptions
from planner.checks import CheckOptions
from planner.containers import Container
from planner.defaults import TILT_THRESHOLD_DEG, WALL_M
from planner.transfer import Method, PlanReport

# Report fields of the API that the planner's PlanReport does not hold, and why.
API_ONLY = {"export_refusal": "derived from the report by planner.export.export_refusal"}


def test_report_schema_has_the_plan_report_fields_in_order() -> None:
    planner_fields = [f.name for f in dataclasses.fields(PlanReport)]
    assert [f for f in PlanReportOut.model_fields if f not in API_ONLY] == planner_fields
    assert set(API_ONLY) <= set(PlanReportOut.model_fields)


def test_report_schema_defaults_match_the_plan_report() -> None:
    for f in dataclasses.fields(PlanReport):
        if f.default is not dataclasses.MISSING:
            assert PlanReportOut.model_fields[f.name].default == f.default, f.name


def test_method_names_are_the_planner_methods() -> None:
    assert get_args(MethodName) == tuple(m.value for m in Method)


def test_tilt_threshold_and_wall_defaults_come_from_one_place() -> None:
    argv = ["plan", "d", "--primary", "p", "--passive", "q", "--x", "0.9", "--y", "0"]
    plan = build_parser().parse_args(argv)
    assert (
        PlanOptions().tilt_threshold_deg
        == PlanningOptions().tilt_threshold_deg
        == CheckOptions().tilt_threshold_deg
        == plan.tilt_threshold
        == TILT_THRESHOLD_DEG
    )
    assert Container(0.05, 0.05, 2, 0.1).wall_m == WALL_M
    assert str(WALL_M) in (ContainerDims.model_fields["wall_m"].description or "")


def test_importing_the_schemas_reads_no_preset_file() -> None:
    code = (
        "import app.api.schemas, planner.presets\n"
        "print(planner.presets._cached_presets.cache_info().currsize)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "0"
