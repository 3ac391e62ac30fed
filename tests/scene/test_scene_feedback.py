"""A click's first answer comes before its work (issue 26: something visible within 0.3 s of
every click): the map says it is computing before its job is started, the CSV says it is
being prepared before the plan is stored and its rows timed; and a map's cells are one
scene node for every map of the tab (hidden, not removed: the page keeps its shader).

Each click's work is held back here until the page shows the first answer, so the order is
checked, not the time."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from playwright.sync_api import expect

from app import feasibility
from app.scene.controllers import feasibility_map
from app.scene.controllers.replay import PREPARING_CSV
from app.scene.feasibility_map import CELL_FILL
from app.service import PlanningService
from planner.robot import PASSIVE_WORKSPACE_X_M

from .conftest import STEP_TIMEOUT_S, ScenePage, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.slow]

OpenTab = Callable[..., ScenePage]


def _set_grid(tab: ScenePage, nx: int, ny: int) -> None:
    """Set the map's grid and wait until the server has it: viser runs a tab's callbacks in
    a pool, so a value typed just before the map is ticked may otherwise arrive after it (the
    map then computed for the old grid and recomputed, racing what a test clicks next)."""
    tab.set_number("Map cells x", nx)
    tab.set_number("Map cells y", ny)
    folder = tab.session._map._folder
    wait_until(lambda: (int(folder.nx.value), int(folder.ny.value)) == (nx, ny), what="the grid")


def _held_until(release: threading.Event, fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn``, called once ``release`` is set (or after the step timeout, failing the test
    through what the page then does not show)."""

    def held(*args: Any, **kwargs: Any) -> Any:
        release.wait(STEP_TIMEOUT_S)
        return fn(*args, **kwargs)

    return held


@pytest.mark.usefixtures("no_errors_logged")
def test_the_map_says_it_is_computing_before_its_job_starts_and_keeps_one_node(
    open_tab: OpenTab, monkeypatch: pytest.MonkeyPatch
) -> None:
    release = threading.Event()
    monkeypatch.setattr(
        feasibility_map,
        "start_feasibility",
        _held_until(release, feasibility_map.start_feasibility),
    )
    tab = open_tab()
    tab.open_folder("Feasibility map")
    _set_grid(tab, 3, 3)
    box = tab.page.get_by_label("Show feasibility map")
    box.check()
    # Shown while the job is not even started.
    tab.page.get_by_text("Computing the C-frame map: 0 of 9 cells…", exact=False).wait_for()
    assert tab.session.map.node is None  # no cells drawn before there is a result
    release.set()
    tab.page.get_by_text("C-frame map: 9 cells.", exact=False).wait_for()
    node = tab.session.map.node
    assert node is not None and node.visible
    assert len(node.batched_positions) == 9

    box.uncheck()
    tab.wait_state(lambda s: s.map_total == 0, "the map taken away")
    assert tab.session.map.node is node and not node.visible  # hidden, kept
    tab.set_number("Map cells x", 4)
    box.check()
    tab.page.get_by_text("C-frame map: 12 cells.", exact=False).wait_for()
    assert tab.session.map.node is node and node.visible  # the same node, laid out again
    assert len(node.batched_positions) == len(node.batched_colors) == 12
    assert np.allclose(np.asarray(node.batched_positions)[:, :2], tab.session.map.positions)
    # The cells' sizes are per-instance scales of one unit box: 4 cells across now.
    (x0, x1) = PASSIVE_WORKSPACE_X_M
    scales = np.asarray(node.batched_scales)
    assert np.allclose(scales[:, 0], CELL_FILL * (x1 - x0) / 4)


@pytest.mark.usefixtures("no_errors_logged")
def test_the_csv_says_it_is_being_prepared_then_what_was_sent(
    open_tab: OpenTab, service: PlanningService, monkeypatch: pytest.MonkeyPatch
) -> None:
    tab = open_tab()
    tab.button("Plan").click()
    tab.wait_state(lambda s: "cframe" in s.plans and s.status != "Planning…", "the plan")
    expect(tab.button("Download plan CSV")).to_be_enabled()
    release = threading.Event()
    monkeypatch.setattr(service, "plan_csv", _held_until(release, service.plan_csv))
    with tab.page.expect_download() as download_info:
        tab.button("Download plan CSV").click()
        tab.page.get_by_text(PREPARING_CSV, exact=False).wait_for()  # before the CSV exists
        release.set()
    name = download_info.value.suggested_filename
    assert name.startswith("plan-") and name.endswith("-cframe.csv")
    tab.page.get_by_text(f"CSV sent: {name}.", exact=False).wait_for()
    expect(tab.page.get_by_text(PREPARING_CSV, exact=False)).to_have_count(0)


@pytest.mark.usefixtures("no_errors_logged")
def test_cancel_says_so_at_once_and_the_end_once_the_running_cells_finish(
    open_tab: OpenTab, monkeypatch: pytest.MonkeyPatch
) -> None:
    release = threading.Event()
    monkeypatch.setattr(feasibility, "_plan_cells", _held_until(release, feasibility._plan_cells))
    tab = open_tab()
    tab.open_folder("Feasibility map")
    _set_grid(tab, 5, 5)
    tab.page.get_by_label("Show feasibility map").check()
    tab.page.get_by_text("0 of 25 cells…", exact=False).wait_for()
    tab.button("Cancel map").click()
    # Its running cells are held: only the click can have written this.
    tab.page.get_by_text("Cancelling the C-frame map after 0 of 25 cells…").wait_for()
    expect(tab.button("Cancel map")).to_be_disabled()
    release.set()
    tab.page.get_by_text("C-frame map cancelled after", exact=False).wait_for()
    state = tab.wait_state(lambda s: s.map_done, "the cancelled map ended")
    assert len(state.map_cells) < 25
    expect(tab.page.get_by_text("Cancelling the", exact=False)).to_have_count(0)
