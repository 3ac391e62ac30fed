"""The API models against the planner's types: one source of truth for each fact."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from typing import get_args

import pytest
from helpers import python_output
from pydantic import BaseModel, ValidationError

from app.api import convert
from app.api.convert import plan_out
from app.api.schemas import (
    AttemptOut,
    ContainerDims,
    InstanceOut,
    LibraryOut,
    MethodName,
    PassivePose,
    PlanOptions,
    PlanOut,
    PlanPath,
    PlanReportOut,
    PoseOut,
    TimingOut,
)
from app.cli import build_parser
from app.service import PlanRecord
from planner.cframes import LipRule
from planner.checks import CheckOptions
from planner.containers import Container
from planner.defaults import TILT_THRESHOLD_DEG, WALL_M
from planner.document import (
    DOCUMENT_VERSION,
    AttemptSection,
    InstanceSection,
    LibrarySection,
    PathSection,
    PlanDocument,
    PoseWxyz,
    TimingSection,
    plan_document,
)
from planner.options import (
    TILT_THRESHOLD_RANGE_DEG,
    YAW_RANGE_RAD,
    PassivePlacement,
    PlanningOptions,
)
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
from planner.study.config import ExperimentConfig, TableArea
from planner.transfer import Method, PlanReport, PreparedDemonstration, TaskInstance, plan_transfer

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


# Fields of the plan response that the plan document does not hold, and why.
PLAN_API_ONLY = {
    "id": "the stored plan's",
    "demonstration_id": "the stored plan's",
    "created_at": "the stored plan's",
    "source": "the stored plan's",
    "scene_url": "a link",
    "csv_url": "a link",
    "request": "the request that produced it (the record's)",
}
# Each part of the plan response and the section of the plan document it holds.
PLAN_PARTS: dict[type[BaseModel], type] = {
    PlanPath: PathSection,
    TimingOut: TimingSection,
    InstanceOut: InstanceSection,
    LibraryOut: LibrarySection,
    AttemptOut: AttemptSection,
    PoseOut: PoseWxyz,
}

# Optional in the document, always given by the API, and why.
API_REQUIRES = {(AttemptOut, "demonstration_id"): "the service names each attempt's recording"}


def test_plan_schema_has_the_plan_document_fields() -> None:
    names = [f.name for f in dataclasses.fields(PlanDocument)]
    assert {f for f in PlanOut.model_fields if f not in PLAN_API_ONLY} == set(names)
    assert set(PLAN_API_ONLY) <= set(PlanOut.model_fields)
    assert PlanOut.model_fields["version"].default == DOCUMENT_VERSION
    for model, section in PLAN_PARTS.items():
        fields = dataclasses.fields(section)
        assert set(model.model_fields) == {f.name for f in fields}, model.__name__
        for f in fields:  # an optional field of the document is optional in the schema
            if f.default is not dataclasses.MISSING and (model, f.name) not in API_REQUIRES:
                assert model.model_fields[f.name].default == f.default, (model.__name__, f.name)


@pytest.fixture(scope="module")
def document(prepared1: PreparedDemonstration) -> PlanDocument:
    demo = prepared1.demo
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    plan = plan_transfer(prepared1, instance, Method.BASELINE)
    # A table hit the path does not show by its rows alone: only the planner's checks know.
    checks = dataclasses.replace(plan.checks, table_steps=(2, 3))
    report = dataclasses.replace(plan.report, table_collision_free=False)
    return plan_document(dataclasses.replace(plan, checks=checks, report=report))


def _response_json(doc: PlanDocument) -> dict[str, object]:
    record = PlanRecord(
        7, 1, doc.method, "2026-12-19T23:00:00+00:00", {"demonstration_id": 1}, doc.report, doc
    )
    out: dict[str, object] = json.loads(plan_out(record, "/?plan=7").model_dump_json())
    return out


def test_a_plan_document_round_trips_through_the_plan_response(document: PlanDocument) -> None:
    stored = PlanDocument.from_json_dict(json.loads(json.dumps(document.to_json_dict())))
    answered = _response_json(stored)
    assert answered["table_steps"] == [2, 3] and answered["version"] == DOCUMENT_VERSION
    assert PlanDocument.from_json_dict(answered) == document


def test_a_library_document_round_trips_through_the_plan_response(
    document: PlanDocument,
) -> None:
    attempt = AttemptSection(
        "demo1", 0, 0.1, None, 0.1, True, "failed", "hits the table", "it hits the table",
        True, 8, document.report, demonstration_id=1,
    )  # fmt: skip
    library = LibrarySection(False, "none passed", 3, 0.5, (attempt,))
    doc = dataclasses.replace(document, demonstration="demo1", library=library)
    back = PlanDocument.from_json_dict(_response_json(doc))
    assert back == doc and back.library == library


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
        "print(planner.presets._objects_file.cache_info().currsize)\n"
    )
    assert python_output(code) == "0"


def _bounds(model: type[BaseModel], name: str) -> dict[str, float]:
    """The numeric bounds (``gt``, ``ge``, ``lt``, ``le``) of a model's field."""
    out = {}
    for item in model.model_fields[name].metadata:
        for key in ("gt", "ge", "lt", "le"):
            if getattr(item, key, None) is not None:
                out[key] = getattr(item, key)
    return out


def test_plan_options_schema_is_the_planner_options_type() -> None:
    planner_fields = {f.name: f.default for f in dataclasses.fields(PlanningOptions)}
    assert list(PlanOptions.model_fields) == list(planner_fields)
    for name, default in planner_fields.items():
        assert PlanOptions.model_fields[name].default == default, name
    lo, hi = TILT_THRESHOLD_RANGE_DEG
    assert _bounds(PlanOptions, "tilt_threshold_deg") == {"gt": lo, "lt": hi}
    lip_rules = get_args(PlanOptions.model_fields["lip_rule"].annotation)
    assert lip_rules == tuple(r.value for r in LipRule)
    # Every request's options build the planner's type (the API has no option of its own).
    assert convert.planning_options(PlanOptions()) == PlanningOptions()


def test_passive_pose_schema_has_the_placement_bounds() -> None:
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    assert _bounds(PassivePose, "x") == {"ge": x0, "le": x1}
    assert _bounds(PassivePose, "y") == {"ge": y0, "le": y1}
    lo, hi = YAW_RANGE_RAD
    assert _bounds(PassivePose, "yaw") == {"ge": lo, "le": hi}
    placement = {f.name: f.default for f in dataclasses.fields(PassivePlacement)}
    assert list(placement) == ["x_m", "y_m", "yaw_rad"]  # PassivePose's x, y, yaw
    assert PassivePose.model_fields["yaw"].default == placement["yaw_rad"]
    # The corners the schema accepts are places the planner accepts.
    for x, y, yaw in [(x0, y0, lo), (x1, y1, hi)]:
        PassivePlacement(x, y, yaw)


def test_the_cli_lip_rules_are_the_planner_lip_rules() -> None:
    commands = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    plan = commands.choices["plan"]
    action = next(a for a in plan._actions if "--lip-rule" in a.option_strings)
    assert tuple(action.choices) == tuple(r.value for r in LipRule)
    tilt = next(a for a in plan._actions if "--tilt-threshold" in a.option_strings)
    lo, hi = TILT_THRESHOLD_RANGE_DEG
    assert f"between {lo:g} and {hi:g}" in (tilt.help or "")


def test_study_config_tilt_and_yaw_bounds_are_the_planner_ranges() -> None:
    lo, hi = TILT_THRESHOLD_RANGE_DEG
    assert _bounds(ExperimentConfig, "tilt_threshold_deg") == {"gt": lo, "lt": hi}
    yaw_lo, yaw_hi = (math.degrees(v) for v in YAW_RANGE_RAD)
    good = {"x_m": [0.8, 0.9], "y_m": [0.0, 0.1], "yaw_deg": [yaw_lo, yaw_hi]}
    TableArea.model_validate(good)
    with pytest.raises(ValidationError, match="yaw_deg"):
        TableArea.model_validate({**good, "yaw_deg": [yaw_lo - 1.0, 0.0]})
