"""The 3D scene in a real browser: Debian chromium, software WebGL, driven by Playwright.

Each test opens its own tab(s) on one scene server per module and checks that what the user
does in the page changes the tab's state on the server, and that plans go through the same
service as the REST API.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
import pytest
from helpers import assert_arrays_close
from playwright.sync_api import expect

from app.scene import SceneHandle
from app.service import PlanningService
from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import RECORDER_HEADER
from planner.presets import get_preset
from planner.robot import load_left_arm
from planner.transfer import TaskInstance

from .conftest import ScenePage, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.slow]

OpenTab = Callable[..., ScenePage]


def _replay_threads(client_id: int) -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == f"scene-replay-{client_id}"]


@pytest.mark.usefixtures("no_errors_logged")
def test_edit_plan_scrub_in_the_page(open_tab: OpenTab, service: PlanningService) -> None:
    tab = open_tab()
    assert tab.state.passive.a == pytest.approx(0.08)  # the demonstration's bowl

    tab.set_number("Passive a [cm]", 10.0)
    tab.wait_state(lambda s: abs(s.passive.a - 0.10) < 1e-9, "the passive's a to become 10 cm")
    assert tab.state.passive.b == pytest.approx(0.08)  # only a changed

    tab.button("Plan").click()
    tab.page.get_by_text("Collision-free", exact=True).wait_for()
    view = tab.wait_state(lambda s: "cframe" in s.plans, "a C-frame plan").plans["cframe"]
    tab.verdict_cell("not saved").wait_for()
    before = service.count_plans()
    tab.button("Save").click()
    view = tab.wait_state(
        lambda s: s.plans["cframe"].plan_id is not None, "the plan to be saved"
    ).plans["cframe"]
    assert view.plan_id is not None
    tab.verdict_cell(str(view.plan_id)).wait_for()
    assert service.count_plans() == before + 1
    # Planned through the service's pool, stored on Save: the stored plan is the edited instance.
    stored = service.get_plan(view.plan_id)
    assert stored.document is not None
    assert stored.document.instance.passive.a == pytest.approx(0.10)
    assert stored.report.collision_free == view.report.collision_free

    mid = view.steps // 2
    tab.set_number("Replay step", mid)
    state = tab.wait_state(lambda s: s.replay_step == mid, f"the robot at step {mid}")
    assert_arrays_close(state.q_shown, view.q[mid])
    tab.set_number("Replay step", 0)
    state = tab.wait_state(lambda s: s.replay_step == 0, "the robot back at step 0")
    assert_arrays_close(state.q_shown, view.q[0])

    tab.set_number("Replay step", mid)
    tab.wait_state(lambda s: s.replay_step == mid, "the robot mid-path")
    tab.page.wait_for_timeout(2000)  # let SwiftShader draw the pose
    assert tab.screenshot("scene.png").stat().st_size > 10_000


@pytest.mark.usefixtures("no_errors_logged")
# A replay frame may race the tab's disconnect; viser then notes the dropped message.
@pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")
def test_two_tabs_and_one_closes_mid_replay(open_tab: OpenTab, scene: SceneHandle) -> None:
    first, second = open_tab(), open_tab()
    assert first.client_id != second.client_id

    first.button("Plan").click()
    first.wait_state(lambda s: s.plans, "a plan in the first tab")
    first.button("Play").click()
    first.wait_state(lambda s: s.playing and s.replay_step > 0, "the first tab replaying")
    assert _replay_threads(first.client_id)

    first.page.close()
    wait_until(lambda: first.client_id not in scene.clients, what="the closed tab to be dropped")
    wait_until(lambda: not _replay_threads(first.client_id), what="its replay thread to end")

    # The other tab still edits, plans and replays.
    second.set_number("Primary h [cm]", 12.0)
    second.wait_state(lambda s: abs(s.primary.h - 0.12) < 1e-9, "the primary's h in tab 2")
    second.button("Plan").click()
    second.page.get_by_text("Collision-free", exact=True).wait_for()
    view = second.wait_state(lambda s: "cframe" in s.plans, "a plan in the second tab").plans[
        "cframe"
    ]
    assert view.primary.h == pytest.approx(0.12)
    second.button("Play").click()
    second.wait_state(lambda s: s.replay_step > 0, "the second tab replaying")
    second.button("Pause").click()
    second.wait_state(lambda s: not s.playing, "the replay to pause")


@pytest.mark.usefixtures("no_errors_logged")
def test_both_methods_side_by_side_and_csv_download(open_tab: OpenTab) -> None:
    tab = open_tab()
    tab.choose("Method", "Both side by side")
    tab.wait_state(lambda s: s.method == "both", "the method to switch")
    tab.button("Plan").click()
    tab.wait_state(lambda s: set(s.plans) == {"cframe", "baseline"}, "both plans")
    for title in ("C-frame", "Baseline"):
        tab.verdict_column(title).wait_for()

    with tab.page.expect_download() as download_info:
        tab.button("Download plan CSV").click()
    download = download_info.value
    assert download.suggested_filename.endswith(".csv")
    text = download.path().read_text(encoding="utf-8")
    assert text.splitlines()[0] == ",".join(RECORDER_HEADER)


@pytest.mark.usefixtures("no_errors_logged")
def test_open_a_plan_made_through_the_service(open_tab: OpenTab, service: PlanningService) -> None:
    plate = get_preset("plate").container
    can = get_preset("tomato_soup_can").container
    instance = TaskInstance.on_table(can, plate, 0.90, 0.40, 0.3)
    record = service.plan(1, instance, "baseline")

    tab = open_tab()
    tab.open_folder("Open a plan")
    tab.set_text("Plan id", str(record.id))
    tab.button("Open plan").click()
    view = tab.wait_state(lambda s: "baseline" in s.plans, "the opened plan").plans["baseline"]
    assert view.plan_id == record.id
    state = tab.state
    assert state.passive == plate and state.primary == can
    assert state.passive_xy_yaw == pytest.approx((0.90, 0.40, 0.3))
    expect(tab.number_input("Passive a [cm]")).to_have_value("12.9")
    tab.verdict_column("Baseline").wait_for()

    # The link of the API (`/scene?plan=<id>` redirects to the scene with ?plan=<id>).
    linked = open_tab(f"?plan={record.id}")
    view = linked.wait_state(lambda s: "baseline" in s.plans, "the plan from the link").plans[
        "baseline"
    ]
    assert view.plan_id == record.id


def test_start_and_passive_moves_follow_the_limits(
    open_tab: OpenTab, service: PlanningService
) -> None:
    """The gizmos' server side: the held container's move is solved by IK within the limits,
    an unreachable one is refused, and the passive stays inside the table workspace."""
    tab = open_tab()
    session = tab.session
    arm = load_left_arm()
    state = tab.state
    grasp = service.get_demonstration(state.demonstration_id).demonstration.task.grasp
    T_gripper_primary = grasp.T_gripper_base(state.primary)
    T_primary = arm.fk(state.q_start) @ T_gripper_primary
    centre = T_primary[:3, 3] + T_primary[:3, 2] * state.primary.h / 2

    target = centre + np.array([0.0, -0.05, 0.04])
    solution = session.move_start(target)
    assert solution.reached
    moved = tab.state
    assert arm.within_limits(moved.q_start)
    T_new = arm.fk(moved.q_start) @ T_gripper_primary
    assert_arrays_close(T_new[:3, 3] + T_new[:3, 2] * state.primary.h / 2, target, atol=1e-3)
    assert_arrays_close(moved.q_shown, moved.q_start)

    far = session.move_start(centre + np.array([1.5, 0.0, 0.0]))
    assert not far.reached
    assert_arrays_close(tab.state.q_start, moved.q_start)  # kept the last reachable start
    assert "out of reach" in tab.state.status

    session.move_passive(5.0, -5.0, 0.5)
    x, y, yaw = tab.state.passive_xy_yaw
    assert (x, y) == pytest.approx((1.080, -0.237))  # clamped into the workspace
    assert yaw == pytest.approx(0.5)
    expect(tab.number_input("Passive x [m]")).to_have_value("1.08")


@pytest.mark.usefixtures("no_errors_logged")
def test_demonstration_picker_and_auto_replan(open_tab: OpenTab, service: PlanningService) -> None:
    demo2 = next(r for r in service.list_demonstrations() if r.name == "demo2_cracker_box_plate")
    tab = open_tab()
    tab.choose("Demonstration", demo2.name)
    state = tab.wait_state(lambda s: s.demonstration_id == demo2.id, "the second demonstration")
    assert state.primary == demo2.demonstration.task.primary
    assert state.passive == demo2.demonstration.task.passive
    assert not state.plans

    tab.page.get_by_label("Auto-replan").check()
    tab.set_number("Passive y [m]", 0.35)
    state = tab.wait_state(
        lambda s: "cframe" in s.plans and s.status.startswith("Planned"),
        "a plan made (and drawn) without pressing Plan",
    )
    assert state.passive_xy_yaw[1] == pytest.approx(0.35)
    assert state.plans["cframe"].demonstration_id == demo2.id
    assert np.asarray(state.plans["cframe"].T_world_passive)[1, 3] == pytest.approx(0.35)


@pytest.mark.usefixtures("no_errors_logged")
def test_demonstration_uploaded_while_the_tab_is_open_can_be_picked(
    open_tab: OpenTab, service: PlanningService
) -> None:
    tab = open_tab()
    source = DEMONSTRATIONS_DIR / "demo1_soup_can_bowl"
    uploaded = service.add_demonstration(
        (source / "joint_angles.csv").read_text(),
        (source / "object_poses.csv").read_text(),
        (source / "task.json").read_text(),
        "uploaded_while_open",
    )
    tab.button("Plan").click()  # the list is refreshed after every plan
    tab.wait_state(lambda s: s.status.startswith("Planned"), "a plan")
    tab.choose("Demonstration", "uploaded_while_open")
    tab.wait_state(lambda s: s.demonstration_id == uploaded.id, "the uploaded demonstration")


@pytest.mark.usefixtures("no_errors_logged")
def test_csv_button_is_withheld_for_a_failed_plan_with_the_reason(
    open_tab: OpenTab, service: PlanningService
) -> None:
    """A baseline plan whose held soup can runs into a tall can: the page says why there is
    no CSV and the button cannot be pressed; a plan that passed enables it again."""
    can = get_preset("tomato_soup_can").container
    tall = get_preset("master_chef_can").container
    record = service.plan(1, TaskInstance.on_table(can, tall, 0.85, 0.30, 0.0), "baseline")
    assert record.export_refusal is not None

    tab = open_tab(f"?plan={record.id}")
    tab.wait_state(lambda s: "baseline" in s.plans, "the failed plan")
    note = tab.page.get_by_text("No CSV for Baseline", exact=False)
    note.wait_for()
    # In the verdict's words for people (the "Why not" row's).
    reasons = tab.state.plans["baseline"].reasons()
    assert reasons and all(r in note.inner_text() for r in reasons)
    expect(tab.button("Download plan CSV")).to_be_disabled()
    tab.verdict_cell("✗ withheld").wait_for()
    tab.screenshot("csv_withheld.png")

    # The bowl in the can's place, planned with C-frames: a plan that passes.
    tab.choose("Passive preset", get_preset("bowl").display_name)
    tab.wait_state(lambda s: s.passive == get_preset("bowl").container, "the bowl")
    tab.choose("Method", "C-frame")
    tab.wait_state(lambda s: s.method == "cframe", "the method to switch")
    tab.button("Plan").click()
    tab.wait_state(lambda s: "cframe" in s.plans, "a passing plan")
    expect(tab.button("Download plan CSV")).to_be_enabled()
    expect(tab.page.get_by_text("No CSV for", exact=False)).to_have_count(0)
