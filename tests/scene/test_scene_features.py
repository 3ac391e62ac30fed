"""What the scene shows in a real browser: collisions in red, two arms for two methods, the
feasibility map, uploads through the page, and the faults that used to come and go (the
tilt plot of ``/scene?plan=ID``, a second tab of the same browser)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import assert_arrays_close
from playwright.sync_api import expect

from app.scene import SceneHandle
from app.scene.style import COLLISION_RGB, MAP_RGB, PASSIVE_RGB
from app.service import PlanningService
from planner.data import DEMONSTRATIONS_DIR
from planner.presets import get_preset
from planner.transfer import TaskInstance

from .conftest import ARTIFACTS, ScenePage, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.slow]

OpenTab = Callable[..., ScenePage]
CAN = get_preset("tomato_soup_can")
TALL = get_preset("master_chef_can")


def _can_into_coffee_can(tab: ScenePage) -> None:
    """The soup can poured into the tall coffee can: the baseline's path hits it."""
    tab.choose("Primary preset", CAN.display_name)
    tab.choose("Passive preset", TALL.display_name)
    tab.wait_state(lambda s: s.passive == TALL.container and s.primary == CAN.container, "cans")
    tab.set_number("Passive x [m]", 0.85)
    tab.wait_state(lambda s: s.passive_xy_yaw[0] == pytest.approx(0.85), "x")
    tab.set_number("Passive y [m]", 0.30)
    tab.wait_state(lambda s: s.passive_xy_yaw[1] == pytest.approx(0.30), "y")


def _colliding_baseline(tab: ScenePage) -> Any:
    """Plan :func:`_can_into_coffee_can` with the baseline."""
    _can_into_coffee_can(tab)
    tab.choose("Method", "Baseline")
    tab.wait_state(lambda s: s.method == "baseline", "the baseline")
    tab.button("Plan").click()
    state = tab.wait_state(
        lambda s: "baseline" in s.plans and "does not pass" in s.status, "the baseline plan"
    )
    return state.plans["baseline"]


@pytest.mark.usefixtures("no_errors_logged")
def test_a_colliding_baseline_step_turns_the_passive_red(open_tab: OpenTab) -> None:
    tab = open_tab()
    expect(tab.number_input("Primary a [cm]")).to_have_value("3.25")  # the paper's can
    view = _colliding_baseline(tab)
    assert view.colliding_steps, "the baseline should hit the tall can"
    hit = view.colliding_steps[len(view.colliding_steps) // 2]
    clear = next(s for s in range(view.steps) if s not in view.colliding_steps and s > 0)

    tab.set_number("Replay step", hit)
    state = tab.wait_state(lambda s: s.replay_step == hit, "the colliding step")
    assert "passive" in state.colliding
    assert state.body_rgb["passive"] == COLLISION_RGB
    assert state.body_rgb["primary"] == COLLISION_RGB
    # The scene's own node carries the colour the browser draws.
    assert tuple(tab.session.drawing.passive_mesh.color) == COLLISION_RGB
    tab.page.get_by_text("colliding", exact=False).first.wait_for()
    tab.page.wait_for_timeout(2500)
    tab.screenshot("colliding.png")

    tab.set_number("Replay step", clear)
    state = tab.wait_state(lambda s: s.replay_step == clear, "a step clear of the can")
    assert "passive" not in state.colliding
    assert state.body_rgb["passive"] == PASSIVE_RGB
    assert tuple(tab.session.drawing.passive_mesh.color) == PASSIVE_RGB

    # The plot shades the colliding stretch and its playhead sits at the replayed row.
    expected_head = round(clear / (view.steps - 1) * 300)

    def at_row() -> dict[str, Any] | None:
        c = _chart(tab)
        return c if int(np.argmax(c["data"][-1])) == expected_head else None

    chart = wait_until(at_row, what="the playhead at the replayed row")
    shade = np.asarray(chart["data"][3])  # the C-frame band is empty, the baseline's is [4]
    baseline_shade = np.asarray(chart["data"][4])
    assert not shade.any() and baseline_shade.any()
    rows = np.round(np.linspace(0, view.steps - 1, 301)).astype(int)
    assert_arrays_close(baseline_shade > 0, np.isin(rows, view.colliding_steps))


def _chart(tab: ScenePage) -> dict[str, Any]:
    """The tilt chart as the browser's uPlot holds it (viser's test point)."""
    result: dict[str, Any] = tab.page.evaluate(
        """() => {
          const plots = window.__viserTestpoints && window.__viserTestpoints.uplots;
          if (!plots) return null;
          const chart = Object.values(plots)[0].chart;
          return {data: chart.data.map((a) => Array.from(a)),
                  y: [chart.scales.y.min, chart.scales.y.max]};
        }"""
    )
    assert result is not None, "viser's uPlot test point is missing"
    return result


@pytest.mark.usefixtures("no_errors_logged")
def test_both_replays_two_arms_in_lockstep(open_tab: OpenTab) -> None:
    tab = open_tab()
    _can_into_coffee_can(tab)
    tab.choose("Method", "Both side by side")
    tab.wait_state(lambda s: s.method == "both", "both methods")
    tab.button("Plan").click()
    state = tab.wait_state(
        lambda s: set(s.plans) == {"cframe", "baseline"} and "does not pass" in s.status,
        "both plans, drawn",
    )
    cframe, baseline = state.plans["cframe"], state.plans["baseline"]
    for step in (cframe.steps // 3, (2 * cframe.steps) // 3):
        tab.set_number("Replay step", step)
        state = tab.wait_state(lambda s, k=step: s.replay_step == k, f"step {step}")
        assert_arrays_close(state.q_shown, cframe.q[step])
        j = baseline.step_at(float(cframe.time_s[step]))
        assert state.q_second is not None
        assert_arrays_close(state.q_second, baseline.q[j])
        second = tab.session.drawing.second_arm
        assert second is not None and second.root.visible
        assert_arrays_close(second.q_left, baseline.q[j])
    assert not np.allclose(cframe.q[step], baseline.q[j])  # two arms, two poses
    tab.button("Play").click()
    tab.wait_state(lambda s: s.playing, "the replay")
    tab.wait_state(lambda s: not s.playing, "the replay to end")
    assert_arrays_close(tab.state.q_second, baseline.q[baseline.step_at(float(cframe.time_s[-1]))])


@pytest.mark.usefixtures("no_errors_logged")
def test_feasibility_map_fills_in_and_a_click_moves_the_passive(open_tab: OpenTab) -> None:
    tab = open_tab()
    tab.open_folder("Feasibility map")
    tab.set_number("Map cells x", 5)
    tab.set_number("Map cells y", 4)
    tab.page.get_by_label("Show feasibility map").check()
    state = tab.wait_state(lambda s: s.map_done and s.map_total == 20, "the map")
    cells = state.map_cells
    assert len(cells) == 20
    tab.page.get_by_text("C-frame map: 20 cells.", exact=False).wait_for()
    # Every cell painted in its outcome's colour, in the grid's order.
    drawing = tab.session.map
    colors = drawing.colors
    for cell in cells:
        i = int(np.argmin(np.sum((drawing.positions - [cell.x, cell.y]) ** 2, axis=1)))
        assert tuple(colors[i]) == MAP_RGB[cell.outcome.value]

    tab.open_folder("View")
    tab.button("Top").click()
    wait_until(
        lambda: tab.scene.server.get_clients()[tab.client_id].camera.position[2] > 1.5,
        what="the top view",
    )
    tab.page.wait_for_timeout(1500)
    x0, y0, _ = tab.state.passive_xy_yaw
    canvas = tab.page.locator("canvas").first.bounding_box()
    panel = tab.page.get_by_text("motion-transfer", exact=True).first.bounding_box()
    assert canvas is not None and panel is not None

    def on_page(c: Any) -> bool:
        px, py = tab.pixel(np.array([c.x, c.y, -0.06]))
        return 60 < px < panel["x"] - 40 and 60 < py < canvas["height"] - 60

    target = max((c for c in cells if on_page(c)), key=lambda c: (c.x - x0) ** 2 + (c.y - y0) ** 2)
    px, py = tab.pixel(np.array([target.x, target.y, -0.06]))
    tab.page.mouse.click(canvas["x"] + px, canvas["y"] + py)
    # The move is published before the status line that names it: wait for both.
    state = tab.wait_state(
        lambda s: (
            s.passive_xy_yaw[:2] == pytest.approx((target.x, target.y)) and "map cell" in s.status
        ),
        "the passive at the clicked cell, and the status saying so",
    )
    assert state.passive_xy_yaw[:2] == pytest.approx((target.x, target.y))
    tab.screenshot("feasibility_map.png")


def _write_folder(tmp: Path) -> dict[str, Path]:
    source = DEMONSTRATIONS_DIR / "demo1_soup_can_bowl"
    out = {}
    for name in ("joint_angles.csv", "object_poses.csv"):
        out[name] = tmp / name
        out[name].write_bytes((source / name).read_bytes())
    out["geometry.txt"] = tmp / "geometry.txt"
    out["geometry.txt"].write_text(
        '{"source": {"a": 0.0325, "b": 0.0325, "n": 2, "height": 0.105},\n'
        ' "destination": {"a": 0.085, "b": 0.075, "n": 2.5, "height": 0.06}}\n'
    )
    return out


@pytest.mark.usefixtures("no_errors_logged")
def test_upload_in_the_page_with_geometry_txt_reaches_every_tab(
    open_tab: OpenTab, service: PlanningService, tmp_path: Path
) -> None:
    first, second = open_tab(), open_tab()
    files = _write_folder(tmp_path)
    first.open_folder("Upload a demonstration")
    # The upload folder's file input (the coverage folder's "Open coverage.json" comes first).
    upload = first.page.locator("input[type=file]").last
    for name in ("joint_angles.csv", "geometry.txt", "object_poses.csv"):
        upload.set_input_files(str(files[name]))
        wait_until(lambda n=name: n in first.session.upload.pending.files, what=f"{name} received")
        first.page.get_by_text(f"✓ {name}", exact=False).wait_for()
    first.set_text("Name", "lab folder from the page")
    first.button("Add demonstration").click()
    record = wait_until(
        lambda: next(
            (r for r in service.list_demonstrations() if r.name == "lab folder from the page"),
            None,
        ),
        what="the uploaded demonstration",
    )
    # geometry.txt set the containers, heights included.
    task = record.demonstration.task
    assert (task.primary.a, task.primary.h) == (0.0325, 0.105)
    assert (task.passive.a, task.passive.b, task.passive.n, task.passive.h) == (
        0.085,
        0.075,
        2.5,
        0.06,
    )
    state = first.wait_state(lambda s: s.demonstration_id == record.id, "the new demonstration")
    assert state.passive == task.passive and state.primary == task.primary

    # The other tab, open all along, lists it without a reload.
    second.choose("Demonstration", "lab folder from the page")
    state = second.wait_state(lambda s: s.demonstration_id == record.id, "it in the second tab")
    assert state.passive == task.passive


@pytest.mark.usefixtures("no_errors_logged")
def test_opening_a_plan_link_draws_its_tilt_every_time(
    open_tab: OpenTab, service: PlanningService, context: Any, scene: SceneHandle
) -> None:
    record = service.plan(
        1, TaskInstance.on_table(CAN.container, get_preset("bowl").container, 0.86, 0.28, 0.2)
    )
    assert record.document is not None and record.document.path is not None
    tilt = record.document.path.tilt_deg
    assert tilt.max() > 80.0
    for attempt in range(10):
        tab = open_tab(f"?plan={record.id}")
        tab.wait_state(lambda s: "cframe" in s.plans, "the linked plan")

        def drawn(tab: ScenePage = tab) -> dict[str, Any] | None:
            chart = _chart(tab)
            top = max(chart["data"][1])
            return chart if abs(top - tilt.max()) < 1.0 else None

        chart = wait_until(drawn, what=f"the plan's tilt in the chart (open {attempt + 1})")
        curve = np.asarray(chart["data"][1])
        expected = np.interp(np.linspace(0, 100, len(curve)), np.linspace(0, 100, len(tilt)), tilt)
        # The chart's data goes to the page as float32: ~1e-5° at 180°.
        assert_arrays_close(curve, expected, atol=1e-4)
        # The y axis spans the pour, not the empty plot's range.
        assert chart["y"][0] == 0 and chart["y"][1] >= tilt.max()
        tab.page.close()


@pytest.mark.usefixtures("no_errors_logged")
def test_two_tabs_of_one_browser_both_get_a_full_scene(context: Any, scene: SceneHandle) -> None:
    before = set(scene.clients)
    pages = [context.new_page(), context.new_page()]
    for page in pages:  # both load at once, as a browser restoring two tabs does
        page.goto(scene.url, wait_until="commit")
    for page in pages:
        page.get_by_role("button", name="Plan", exact=True).wait_for(timeout=120_000)
        page.get_by_text("Demonstration", exact=True).wait_for()
    new = wait_until(lambda: len(set(scene.clients) - before) == 2 and set(scene.clients) - before)
    for cid in new:
        session = scene.session(cid)
        assert session.state.q_shown.shape == (7,)
        assert session.drawing.robot.q_left.shape == (7,)
    for page in pages:
        page.close()
    ARTIFACTS.mkdir(exist_ok=True)


@pytest.mark.usefixtures("no_errors_logged")
def test_dragging_the_replay_slider_with_the_mouse_during_replay(open_tab: OpenTab) -> None:
    """A drag of the slider's thumb pauses the replay and the robot follows the thumb (the
    server no longer writes the slider back while the user holds it)."""
    tab = open_tab()
    tab.button("Plan").click()
    view = tab.wait_state(
        lambda s: "cframe" in s.plans and s.status.startswith("Planned"), "a plan"
    ).plans["cframe"]
    tab.set_number("Speed [×]", 0.25)
    tab.button("Play").click()
    tab.wait_state(lambda s: s.playing and s.replay_step > 0, "the replay")
    track = tab._row("Replay step").locator(".mantine-Slider-root").bounding_box()
    assert track is not None
    y = track["y"] + track["height"] / 2
    tab.page.mouse.move(track["x"] + 4, y)
    tab.page.mouse.down()
    for f in np.linspace(0.05, 0.75, 8):
        tab.page.mouse.move(track["x"] + f * track["width"], y, steps=3)
    tab.page.mouse.up()
    state = tab.wait_state(
        lambda s: not s.playing and abs(s.replay_step - 0.75 * (view.steps - 1)) < 0.1 * view.steps,
        "the robot at the thumb",
    )
    assert_arrays_close(state.q_shown, view.q[state.replay_step])


@pytest.mark.usefixtures("no_errors_logged")
def test_a_click_on_the_tilt_plot_seeks_the_replay(open_tab: OpenTab) -> None:
    tab = open_tab()
    tab.button("Plan").click()
    view = tab.wait_state(
        lambda s: "cframe" in s.plans and s.status.startswith("Planned"), "a plan"
    ).plans["cframe"]
    thumb = tab._row("Replay step").locator("[role=slider]")
    expect(thumb).to_have_attribute("aria-valuemax", str(view.steps - 1))
    over = tab.page.locator(".u-over").first
    over.scroll_into_view_if_needed()  # the panel may be taller than the window
    box = over.bounding_box()
    assert box is not None
    tab.page.mouse.click(box["x"] + 0.6 * box["width"], box["y"] + box["height"] / 2)
    target = round(0.6 * (view.steps - 1))
    state = tab.wait_state(lambda s: abs(s.replay_step - target) <= 1, "the replay at the click")
    assert_arrays_close(state.q_shown, view.q[state.replay_step])
