"""What a new user met in the page (issue 26), each checked in a real browser: the words of a
failed plan, the map after it, a map's grid changed while shown, the replay box's bounds, the
collision badge beside the slider, both tilt curves visible when equal, the camera presets'
framing, and an upload without ``task.json``."""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from playwright.sync_api import expect

from app import feasibility
from app.scene.camera import FOLLOW_DISTANCE_M
from app.scene.held import held_centre
from app.service import PlanningService
from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import DEFAULT_TASK
from planner.presets import get_preset
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M

from .conftest import STEP_TIMEOUT_S, ScenePage, plain, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.slow]

OpenTab = Callable[..., ScenePage]
CAN = get_preset("tomato_soup_can")
TALL = get_preset("master_chef_can")
# Out of the arm's reach with the first demonstration (its cell of a map is red).
UNREACHABLE_XY = (1.08, 0.783)


def _place_passive(tab: ScenePage, x: float, y: float) -> None:
    tab.set_number("Passive x [m]", x)
    tab.wait_state(lambda s: s.passive_xy_yaw[0] == pytest.approx(x), "x")
    tab.set_number("Passive y [m]", y)
    tab.wait_state(lambda s: s.passive_xy_yaw[1] == pytest.approx(y), "y")


def _plan_and_wait(tab: ScenePage, methods: set[str]) -> Any:
    tab.button("Plan").click()
    return tab.wait_state(
        lambda s: set(s.plans) == methods and s.status != "Planning…", "the plan(s), drawn"
    )


def _verdict_row(tab: ScenePage, label: str) -> str:
    row = tab.page.get_by_role("row").filter(has=tab.page.get_by_role("cell", name=label))
    return plain(row.first.inner_text())


@pytest.mark.usefixtures("no_errors_logged")
def test_a_failed_plan_says_so_and_the_map_names_the_nearest_passing_cell(
    open_tab: OpenTab,
) -> None:
    tab = open_tab()
    _place_passive(tab, *UNREACHABLE_XY)
    state = _plan_and_wait(tab, {"cframe"})
    view = state.plans["cframe"]
    assert not view.report.reached_goal
    status = state.status
    assert not status.startswith("Planned"), status
    assert "does not pass" in status and "cannot reach" in status
    assert "Save" not in status and "no robot CSV" in status
    assert "Tick **Show feasibility map**" in status
    # Steps · duration: a path that stops short has no robot playback to time.
    tab.verdict_cell("Steps · duration").wait_for()
    steps_line = _verdict_row(tab, "Steps · duration")
    assert "stops short" in steps_line and f"{view.steps}" in steps_line
    assert not re.search(r"\d+\.\d s", steps_line), steps_line
    # The CSV note in the verdict's words, not the report's status codes.
    note = tab.page.get_by_text("No CSV for C-frame", exact=False)
    note.wait_for()
    assert "cannot reach the first pose" in note.inner_text()
    assert view.report.status not in note.inner_text()  # e.g. "no_progress"

    tab.open_folder("Feasibility map")
    tab.set_number("Map cells x", 3)
    tab.set_number("Map cells y", 3)
    tab.page.get_by_label("Show feasibility map").check()
    state = tab.wait_state(
        lambda s: s.map_done and s.map_total == 9 and "Nearest placement" in s.status,
        "the finished map to name the nearest passing cell in the status",
    )
    assert "Tick **Show feasibility map**" not in state.status
    assert tab.session.drawing.nearest_label.visible
    tab.page.get_by_text("Nearest placement where every check passes", exact=False).wait_for()

    # Changing the grid of the shown map recomputes it.
    tab.set_number("Map cells x", 4)
    state = tab.wait_state(lambda s: s.map_total == 12, "the map recomputed on the 4 × 3 grid")
    state = tab.wait_state(lambda s: s.map_done and len(s.map_cells) == 12, "the 4 × 3 map")
    assert len(tab.session.map.positions) == 12
    tab.page.get_by_text("C-frame map: 12 cells.", exact=False).wait_for()
    # And so does its method.
    tab.choose("Map method", "Baseline")
    tab.wait_state(lambda s: s.map_method == "baseline" and s.map_done, "the baseline's map")
    tab.page.get_by_text("Baseline map: 12 cells.", exact=False).wait_for()


@pytest.mark.usefixtures("no_errors_logged")
def test_a_map_being_computed_cancels_and_unticked_leaves_no_map_words(
    open_tab: OpenTab, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Slow cells (the tests plan in threads of this process): the map is still computing
    # when Cancel is pressed or the box unticked.
    plan_cells = feasibility._plan_cells

    def slow(*args: Any) -> Any:
        time.sleep(0.05 * len(args[2]))
        return plan_cells(*args)

    monkeypatch.setattr(feasibility, "_plan_cells", slow)
    tab = open_tab()
    tab.open_folder("Feasibility map")
    tab.set_number("Map cells x", 20)
    tab.set_number("Map cells y", 20)
    box = tab.page.get_by_label("Show feasibility map")
    box.check()
    tab.page.get_by_text("of 400 cells…", exact=False).wait_for()
    tab.button("Cancel map").click()
    tab.page.get_by_text("C-frame map cancelled after", exact=False).wait_for()
    state = tab.wait_state(lambda s: s.map_done, "the cancelled map ended")
    assert len(state.map_cells) < 400
    expect(tab.button("Cancel map")).to_be_disabled()

    box.uncheck()
    box.check()
    tab.page.get_by_text("of 400 cells…", exact=False).wait_for()
    box.uncheck()
    tab.wait_state(lambda s: s.map_total == 0, "the map taken away")
    # The map's watcher ends after one last look at its cancelled job: that look must not
    # write the cancelled map's words (and "Click a cell") under a box that is unticked.
    for watcher in [t for t in threading.enumerate() if t.name == "scene-map"]:
        watcher.join(STEP_TIMEOUT_S)
    tab.page.wait_for_timeout(500)  # anything the watcher sent has reached the page
    assert not tab.session.map.shown
    expect(tab.page.get_by_text("map cancelled", exact=False)).to_have_count(0)
    expect(tab.page.get_by_text("of 400 cells", exact=False)).to_have_count(0)


@pytest.mark.usefixtures("no_errors_logged")
def test_replay_box_stops_at_the_last_step_and_the_badge_is_beside_the_slider(
    open_tab: OpenTab,
) -> None:
    tab = open_tab()
    tab.choose("Primary preset", CAN.display_name)
    tab.choose("Passive preset", TALL.display_name)
    tab.wait_state(lambda s: s.passive == TALL.container, "the tall can")
    _place_passive(tab, 0.85, 0.30)
    tab.choose("Method", "Baseline")
    tab.wait_state(lambda s: s.method == "baseline", "the baseline")
    view = _plan_and_wait(tab, {"baseline"}).plans["baseline"]
    assert view.colliding_steps, "the baseline should hit the tall can"
    last = view.steps - 1

    tab.set_number("Replay step", last + 200)
    tab.wait_state(lambda s: s.replay_step == last, "the last step shown")
    expect(tab.number_input("Replay step")).to_have_value(str(last))

    hit = view.colliding_steps[len(view.colliding_steps) // 2]
    tab.set_number("Replay step", hit)
    tab.wait_state(lambda s: s.replay_step == hit and "passive" in s.colliding, "a hit")
    badge = tab.page.get_by_text("● colliding", exact=False)
    badge.wait_for()
    slider = tab.number_input("Replay step").bounding_box()
    box = badge.bounding_box()
    assert slider is not None and box is not None
    # Right under the slider, not at the top of the panel.
    assert 0 < box["y"] - slider["y"] < 120, (box, slider)


def _chart_series(tab: ScenePage) -> list[dict[str, Any]]:
    series: list[dict[str, Any]] = tab.page.evaluate(
        """() => {
          const plots = window.__viserTestpoints && window.__viserTestpoints.uplots;
          const chart = Object.values(plots)[0].chart;
          return chart.series.map((s) => ({label: s.label, width: s.width,
                                           dash: s.dash || null, show: s.show}));
        }"""
    )
    return series


@pytest.mark.usefixtures("no_errors_logged")
def test_equal_tilt_curves_of_both_methods_both_show(open_tab: OpenTab) -> None:
    tab = open_tab()
    tab.choose("Method", "Both side by side")
    tab.wait_state(lambda s: s.method == "both", "both methods")
    _plan_and_wait(tab, {"cframe", "baseline"})

    def drawn() -> list[dict[str, Any]] | None:
        series = _chart_series(tab)
        return series if series[1]["show"] and series[2]["show"] else None

    series = wait_until(drawn, what="both tilt lines in the chart")
    cframe, baseline = series[1], series[2]
    assert cframe["label"].startswith("C-frame") and baseline["label"].startswith("Baseline")
    # The baseline is drawn over the C-frame line: thinner and dashed, so the wider C-frame
    # line shows at its sides and in its gaps.
    assert cframe["width"] >= 2 * baseline["width"]
    assert baseline["dash"] and not cframe["dash"]


@pytest.mark.usefixtures("no_errors_logged")
def test_top_view_keeps_the_table_left_of_the_panel_and_follow_frames_the_container(
    open_tab: OpenTab,
) -> None:
    tab = open_tab()
    tab.open_folder("View")
    tab.button("Top").click()
    wait_until(
        lambda: tab.scene.server.get_clients()[tab.client_id].camera.position[2] > 1.5,
        what="the top view",
    )
    tab.page.wait_for_timeout(1000)
    panel_x = tab.panel_left_px()
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    corners = [(x, y, TABLE_Z_M) for x in (x0, x1) for y in (y0, y1)]
    pixels = [tab.pixel(np.array(c)) for c in corners]
    _, height = tab.canvas_size()
    for c, (px, py) in zip(corners, pixels, strict=True):
        assert 0 < px < panel_x and 0 < py < height, (c, px, py, panel_x)

    tab.button("Follow").click()
    state = tab.state
    session = tab.session
    centre = held_centre(session.T_world_primary(state.q_shown), state.held)

    def framed() -> tuple[float, float] | None:
        cam = tab.scene.server.get_clients()[tab.client_id].camera
        close = np.linalg.norm(np.asarray(cam.position) - centre) <= FOLLOW_DISTANCE_M + 0.01
        return tab.pixel(centre) if close else None

    px, py = wait_until(framed, what="the camera close to the held container")
    w, h = tab.canvas_size()
    # In the middle of the canvas (neither at its top nor bottom edge), clear of the panel.
    assert abs(py - h / 2) < 0.15 * h and abs(px - w / 2) < 0.15 * w, (px, py, w, h)
    assert px < tab.panel_left_px()


@pytest.mark.usefixtures("no_errors_logged")
def test_an_upload_without_task_json_says_the_sizes_assumed_and_takes_others(
    open_tab: OpenTab, service: PlanningService, tmp_path: Path
) -> None:
    tab = open_tab()
    source = DEMONSTRATIONS_DIR / "demo1_soup_can_bowl"
    tab.open_folder("Upload a demonstration")
    upload = tab.page.locator("input[type=file]").last
    for name in ("joint_angles.csv", "object_poses.csv"):
        (tmp_path / name).write_bytes((source / name).read_bytes())
        upload.set_input_files(str(tmp_path / name))
        wait_until(lambda n=name: n in tab.session.upload.pending.files, what=f"{name} received")
    note = tab.page.get_by_text("sizes are assumed", exact=False)
    note.wait_for()
    primary = DEFAULT_TASK.primary
    assert f"held {200 * primary.a:.1f} × {200 * primary.b:.1f} cm" in note.inner_text()

    tab.choose("Held object", TALL.display_name)
    expect(note).to_contain_text(f"held {200 * TALL.container.a:.1f} ×")
    tab.set_text("Name", "folder without task.json")
    tab.button("Add demonstration").click()
    record = wait_until(
        lambda: next(
            (r for r in service.list_demonstrations() if r.name == "folder without task.json"),
            None,
        ),
        what="the uploaded demonstration",
    )
    task = record.demonstration.task
    assert task.primary == TALL.container
    assert task.passive == DEFAULT_TASK.passive
    state = tab.wait_state(lambda s: "Sizes assumed" in s.status, "the status naming them")
    assert TALL.display_name in state.status
