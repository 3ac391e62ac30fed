"""The plan document: one typed value, exact through JSON, older layouts still read."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import numpy as np
import pytest
from helpers import assert_arrays_close

from planner.document import (
    DOCUMENT_VERSION,
    PlanDocument,
    PoseWxyz,
    plan_document,
    report_to_dict,
)
from planner.errors import InvalidInputError
from planner.export import export_refusal
from planner.transfer import Method, Plan, PreparedDemonstration, TaskInstance, plan_transfer


@pytest.fixture(scope="module")
def plan(prepared1: PreparedDemonstration) -> Plan:
    demo = prepared1.demo
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    return plan_transfer(prepared1, instance, Method.CFRAME)


def _through_json(doc: PlanDocument) -> PlanDocument:
    text = json.dumps(doc.to_json_dict(), allow_nan=False)
    return PlanDocument.from_json_dict(json.loads(text))


def version_1(doc: PlanDocument) -> dict[str, Any]:
    """The layout ``planner.export.plan_to_dict`` wrote before version 2 (no ``version``, no
    ``table_steps``, no scoop rows), as stored in existing databases."""
    old = doc.to_json_dict()
    del old["version"], old["table_steps"]
    if "path" in old:
        del old["path"]["in_contents"], old["path"]["carry_start_index"]
    return old


def test_a_document_is_the_same_after_json(plan: Plan) -> None:
    doc = plan_document(plan)
    back = _through_json(doc)
    assert back == doc and back.to_json_dict() == doc.to_json_dict()
    assert back.version == DOCUMENT_VERSION and back.report == plan.report
    assert back.path is not None
    np.testing.assert_array_equal(back.path.q, plan.q)
    np.testing.assert_array_equal(back.path.segment, plan.segment)
    assert_arrays_close(back.guiding_T_world_gripper, plan.guiding_T_world_gripper)
    assert back != dataclasses.replace(doc, table_steps=(1,))


def test_the_table_steps_are_the_planners_swept_ones(plan: Plan) -> None:
    assert plan_document(plan).table_steps == plan.checks.table_steps == ()
    hit = dataclasses.replace(plan, checks=dataclasses.replace(plan.checks, table_steps=(4, 5)))
    assert _through_json(plan_document(hit)).table_steps == (4, 5)


def test_a_pour_has_no_scoop_rows(plan: Plan) -> None:
    path = plan_document(plan).path
    assert path is not None and path.in_contents is None and path.carry_start_index is None


def test_a_version_1_document_reads_with_what_it_did_not_record_left_unknown(plan: Plan) -> None:
    doc = plan_document(plan)
    old = version_1(doc)
    del old["path"]["time_s"]  # the first stored plans had no row times either
    read = PlanDocument.from_json_dict(json.loads(json.dumps(old)))
    assert read.table_steps is None and read.version == DOCUMENT_VERSION
    assert read.path is not None and read.path.time_s is None
    assert read.report == doc.report and read.export_refusal == export_refusal(plan.report)
    assert read == dataclasses.replace(
        doc, table_steps=None, path=dataclasses.replace(doc.path, time_s=None)
    )


def test_a_document_read_without_its_path_keeps_the_rest(plan: Plan) -> None:
    doc = plan_document(plan)
    read = PlanDocument.from_json_dict(doc.to_json_dict(), include_path=False)
    assert read.path is None and read == doc.without_path()
    assert "path" not in read.to_json_dict()
    assert plan_document(plan, include_path=False) == doc.without_path()


def test_a_newer_or_broken_document_is_refused_with_a_message(plan: Plan) -> None:
    obj = plan_document(plan, include_path=False).to_json_dict()
    with pytest.raises(InvalidInputError, match="version 3"):
        PlanDocument.from_json_dict({**obj, "version": DOCUMENT_VERSION + 1})
    with pytest.raises(InvalidInputError, match="not a plan document"):
        PlanDocument.from_json_dict({k: v for k, v in obj.items() if k != "instance"})


def test_the_report_section_says_why_it_may_not_leave(plan: Plan) -> None:
    bad = dataclasses.replace(plan.report, pours_in=False)
    obj = plan_document(dataclasses.replace(plan, report=bad)).to_json_dict()
    assert obj["report"] == report_to_dict(bad)
    assert obj["report"]["export_refusal"] == export_refusal(bad) is not None


def test_a_pose_is_exact_through_json_and_its_matrix_is_the_pose(plan: Plan) -> None:
    for T in plan.guiding_T_world_gripper:
        pose = PoseWxyz.of_matrix(T)
        assert PoseWxyz.from_json_dict(json.loads(json.dumps(pose.to_json_dict()))) == pose
        assert_arrays_close(pose.matrix, T)
