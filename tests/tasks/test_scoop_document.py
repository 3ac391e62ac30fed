"""A scoop's plan document carries its per-row checks (planner.tasks.scoop.ScoopChecks)."""

from __future__ import annotations

import json

import numpy as np

from planner.document import PlanDocument, plan_document
from planner.tasks.scoop import ScoopChecks
from planner.transfer import Method, PreparedDemonstration, TaskInstance, plan_transfer


def test_a_scoop_document_carries_the_tip_rows_and_the_carry(
    scoop: PreparedDemonstration,
) -> None:
    demo = scoop.demo
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    plan = plan_transfer(scoop, instance, Method.CFRAME)
    checks = plan.checks
    assert isinstance(checks, ScoopChecks) and checks.carry_start_index is not None
    doc = PlanDocument.from_json_dict(json.loads(json.dumps(plan_document(plan).to_json_dict())))
    assert doc.path is not None and doc.path.in_contents is not None
    np.testing.assert_array_equal(doc.path.in_contents, checks.in_contents)
    assert doc.path.in_contents.any()
    assert doc.path.carry_start_index == checks.carry_start_index
    assert doc.table_steps == checks.table_steps
    assert doc.report.task == "scoop" and doc.report.tip_enters
    assert doc.report.tip_depth_m == plan.report.tip_depth_m > 0.0
