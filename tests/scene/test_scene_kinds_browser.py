"""Scoops and libraries in a real browser: the shipped scoop planned with its own verdict,
"any recording" naming the recording it used, the library's coverage map on the table."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from helpers import assert_arrays_close

from app.scene.coverage import coverage_rgb
from app.scene.panel import ANY_RECORDING
from app.service import PlanningService

from .conftest import CONNECT_TIMEOUT_S, ScenePage, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.slow]

OpenTab = Callable[..., ScenePage]
SCOOP_NAME = "demo5_spoon_bowl_scoop"


@pytest.mark.usefixtures("no_errors_logged")
def test_pick_the_shipped_scoop_plan_and_see_its_verdict(
    open_tab: OpenTab, service: PlanningService
) -> None:
    tab = open_tab()
    tab.choose("Demonstration", SCOOP_NAME)
    state = tab.wait_state(lambda s: s.task == "scoop", "the scoop to load")
    tab.page.get_by_text("Task: scoop (declared", exact=False).wait_for()
    tool = service.prepared(state.demonstration_id).tool
    assert tool is not None and state.tool == tool
    # The held object drawn is the tool (its collision mesh), not the primary container.
    mesh = tab.session.drawing.held.mesh
    assert mesh is not None
    assert_arrays_close(np.asarray(mesh.vertices), tool.mesh_arrays()[0], atol=1e-6)
    assert tab.session.drawing.primary_cframe_label.text == "Cr tip"
    tab.page.get_by_text("A scoop: the gripper holds its tool, spoon", exact=False).wait_for()

    tab.button("Plan").click()
    for label in ("Tip enters the contents", "Walls and bottom clear", "Carried level"):
        tab.page.get_by_role("cell", name=label, exact=True).wait_for()
    view = tab.wait_state(lambda s: "cframe" in s.plans, "the scoop's plan").plans["cframe"]
    assert view.task == "scoop"
    assert "/path/cframe_tip" in tab.session.drawing.paths.names
    r = view.report
    if r["carried_level"]:
        cell = f"✓ {r['max_carry_tilt_deg']:.1f}° ≤ {r['level_tolerance_deg']:.0f}°"
        tab.verdict_cell(cell).wait_for()
    tab.page.get_by_text("Plotted: the tool bowl's tilt", exact=False).wait_for()
    assert tab.page.get_by_role("cell", name="Pours in", exact=True).count() == 0
    tab.page.wait_for_timeout(1500)
    tab.screenshot("scoop.png")


@pytest.mark.usefixtures("no_errors_logged")
def test_any_recording_plans_from_the_library_and_names_the_one_used(
    open_tab: OpenTab,
) -> None:
    tab = open_tab()
    tab.choose("Demonstration", ANY_RECORDING)
    tab.wait_state(lambda s: s.library, "any recording")
    tab.page.get_by_text("Any recording: plans from the", exact=False).wait_for()
    tab.button("Plan").click()
    tab.page.get_by_role("cell", name="Recording used", exact=True).wait_for()
    view = tab.wait_state(lambda s: "cframe" in s.plans, "the library plan").plans["cframe"]
    assert view.used_demonstration is not None and view.library is not None
    assert view.task == "pour"
    tab.wait_state(lambda s: f"from {view.used_demonstration}" in s.status, "its status")


@pytest.mark.usefixtures("no_errors_logged")
def test_the_shipped_library_coverage_is_a_map_on_the_table(open_tab: OpenTab) -> None:
    tab = open_tab()
    tab.open_folder("Library coverage")
    tab.button("Shipped library's coverage").click()
    tab.wait_state(lambda s: s.coverage_shown, "the coverage map")
    tab.page.get_by_text("Click a region for its figures.", exact=True).wait_for()
    drawing = tab.session.coverage
    assert drawing.shown and drawing.coverage is not None
    expected = [coverage_rgb(r.p_lower) for r in drawing.coverage.regions]
    assert [tuple(c) for c in drawing.colors] == expected
    # A region's figures, as a click on it shows them.
    region = drawing.pick(0)
    tab.page.get_by_text(f"Region {region.label}", exact=False).wait_for()
    tab.page.wait_for_timeout(1500)
    tab.screenshot("coverage.png")
    tab.button("Hide coverage").click()
    tab.wait_state(lambda s: not s.coverage_shown, "the map taken away")
    assert not drawing.shown


@pytest.mark.usefixtures("no_errors_logged")
def test_evaluate_the_library_and_watch_its_map_fill_in(open_tab: OpenTab) -> None:
    tab = open_tab()
    tab.open_folder("Library coverage")
    tab.set_number("Regions per side", 2)
    tab.set_number("Instances per region", 1)
    tab.button("Evaluate the library").click()
    job = wait_until(lambda: tab.session._coverage.job, what="the evaluation job")
    assert job.request.regions == (2, 2) and job.request.instances_per_region == 1
    wait_until(lambda: job.done, CONNECT_TIMEOUT_S * 4, "the evaluation to finish")
    tab.wait_state(lambda s: s.coverage_shown, "the coverage map")
    drawing = tab.session.coverage
    wait_until(
        lambda: drawing.coverage is not None and drawing.coverage.instances_done == 4,
        what="the map of every instance",
    )
    assert drawing.coverage is not None and len(drawing.coverage.regions) == 4
    expected = [coverage_rgb(r.p_lower) for r in drawing.coverage.regions]
    assert [tuple(c) for c in drawing.colors] == expected
    tab.page.get_by_text("Record the next demonstration in region", exact=False).wait_for()
