"""The scene reads the typed plan document: planner → JSON → API → planner → scene, the
table verdict from the planner's swept check, and plans stored before version 2."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from helpers import assert_arrays_close

from app.api.convert import plan_out
from app.scene.plan_view import PlanView
from app.scene.plot import tilt_plot
from app.scene.verdict import verdict_markdown
from app.service import PlanningService, PlanRecord
from planner.document import DOCUMENT_VERSION, PlanDocument
from planner.presets import get_preset
from planner.robot import BaxterLeftArm
from planner.transfer import Method, TaskInstance


@pytest.fixture(scope="module")
def arm() -> BaxterLeftArm:
    return BaxterLeftArm()


@pytest.fixture(scope="module")
def record(service: PlanningService) -> PlanRecord:
    instance = TaskInstance.on_table(
        get_preset("tomato_soup_can").container, get_preset("bowl").container, 0.86, 0.28, 0.2
    )
    return service.plan(1, instance, Method.BASELINE)


def _hits_table(doc: PlanDocument, steps: tuple[int, ...]) -> PlanDocument:
    """The document with the planner's table check failing at ``steps`` (rows the held
    container's outline stays above the table at: only the swept check knows)."""
    report = dataclasses.replace(doc.report, table_collision_free=not steps)
    return dataclasses.replace(doc, table_steps=steps, report=report)


def _table_row(table: str) -> str:
    (row,) = [line for line in table.splitlines() if line.startswith("| Table clear |")]
    return row


def test_a_plan_reads_the_same_in_the_scene_after_the_api(
    record: PlanRecord, arm: BaxterLeftArm
) -> None:
    doc = record.document
    assert doc is not None and doc.path is not None and doc.version == DOCUMENT_VERSION
    answered = json.loads(plan_out(record, "/?plan=1").model_dump_json())
    back = PlanDocument.from_json_dict(answered)
    assert back == doc
    view, direct = PlanView.from_document(back, 1, arm), PlanView.from_document(doc, 1, arm)
    assert view.report == record.report and view.table_steps == doc.table_steps
    np.testing.assert_array_equal(view.q, doc.path.q)
    assert_arrays_close(view.T_world_gripper, direct.T_world_gripper)
    assert verdict_markdown([view]) == verdict_markdown([direct])


def test_the_table_verdict_and_shading_are_the_planners_table_steps(
    record: PlanRecord, arm: BaxterLeftArm
) -> None:
    assert record.document is not None
    clear = PlanView.from_document(record.document, 1, arm)
    assert clear.table_steps == () and "✓ yes" in _table_row(verdict_markdown([clear]))
    view = PlanView.from_document(_hits_table(record.document, (40, 41, 42)), 1, arm)
    assert view.table_steps == (40, 41, 42) and view.colliding_at(41) == ("table",)
    assert "✗ no (3 steps)" in _table_row(verdict_markdown([view]))
    plot = tilt_plot({"baseline": view})
    labels = [s["label"] for s in plot.series]
    shaded = plot.data[labels.index("Baseline colliding")] > 0.0
    rows = np.round(plot.data[0] / 100.0 * (view.steps - 1)).astype(int)
    assert set(rows[shaded]) == {40, 41, 42}


def test_a_plan_stored_before_version_2_still_opens(
    service: PlanningService, record: PlanRecord, arm: BaxterLeftArm
) -> None:
    assert record.document is not None
    old = record.document.to_json_dict()
    del old["version"], old["table_steps"]
    del old["path"]["in_contents"], old["path"]["carry_start_index"]
    row = (record.method, json.dumps(record.request), json.dumps(old["report"]), json.dumps(old))
    (stored,) = service.storage.insert_plans(1, [row])
    opened = service.get_plan(stored.id)
    assert opened.document is not None and opened.document.table_steps is None
    view = PlanView.from_record(opened, arm)
    assert view.table_steps == () and view.report == record.report
    assert "✓ yes" in _table_row(verdict_markdown([view]))
