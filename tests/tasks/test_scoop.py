"""Scoop C-frames, transfer and checks: the identity passes every check; each check can fail."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import assert_arrays_close

from planner.containers import Container
from planner.demonstration import Demonstration
from planner.document import report_from_dict
from planner.errors import NotAScoopError
from planner.explain import failure_reasons
from planner.export import export_refusal
from planner.robot import BaxterLeftArm
from planner.se3 import invert
from planner.tasks import TaskKind
from planner.tasks.scoop import TIP_FLOOR_CLEARANCE_M, check_scoop, estimate_tool
from planner.transfer import (
    Method,
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
    prepare_demonstration,
)
from tasks.scoop_fixture import make_scoop


def _identity(demo: Demonstration) -> TaskInstance:
    return TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.eye(4)
    R[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    return R


@pytest.mark.parametrize("method", list(Method))
def test_the_identity_transfer_of_a_scoop_passes_every_scoop_check(
    scoop: PreparedDemonstration, method: Method
) -> None:
    report = plan_transfer(scoop, _identity(scoop.demo), method).report
    assert report.task == "scoop" and not report.pours_in
    assert report.reached_goal and report.tip_enters and report.collision_free
    assert report.carried_level and report.table_collision_free
    assert report.passed and export_refusal(report) is None and failure_reasons(report) == ()
    assert report.tool.startswith("spoon") and not report.tool_estimated


def test_scoop_cframes_are_the_tip_and_the_cavity_floor(scoop: PreparedDemonstration) -> None:
    tool = scoop.tool
    assert tool is not None
    assert_arrays_close(scoop.cframes.T_primary_cframe, tool.T_tool_tip)
    floor = scoop.cframes.T_passive_cframe
    assert_arrays_close(floor[:3, 3], [0.0, 0.0, scoop.demo.task.passive.wall_m])
    assert_arrays_close(floor[:3, 2], [0.0, 0.0, 1.0])


def _recorded(scoop: PreparedDemonstration) -> np.ndarray:
    return np.asarray(scoop.T_world_gripper)


def test_the_recorded_scoop_passes_and_a_path_through_the_wall_fails_b(
    scoop: PreparedDemonstration,
) -> None:
    demo, tool = scoop.demo, scoop.tool
    assert tool is not None
    ok = check_scoop(_recorded(scoop), tool, demo.task.passive, demo.T_world_passive)
    assert ok.tip_enters and ok.collision_free and ok.carried_level and ok.table_collision_free
    moved = np.array(demo.T_world_passive, dtype=float)
    moved[1, 3] += demo.task.passive.b  # the dip now comes down onto the wall
    hit = check_scoop(_recorded(scoop), tool, demo.task.passive, moved)
    assert not hit.collision_free and len(hit.colliding_steps) > 0


def test_a_tilted_carry_fails_c(scoop: PreparedDemonstration) -> None:
    demo, tool = scoop.demo, scoop.tool
    assert tool is not None
    ok = check_scoop(_recorded(scoop), tool, demo.task.passive, demo.T_world_passive)
    assert ok.carry_start_index is not None
    T = _recorded(scoop).copy()
    # From the carry on, the bowl turned 50° tip-down about its tip (the tip stays put).
    tilt = tool.T_gripper_tip @ _rot_y(np.radians(50.0)) @ invert(tool.T_gripper_tip)
    T[ok.carry_start_index :] = T[ok.carry_start_index :] @ tilt
    spilled = check_scoop(T, tool, demo.task.passive, demo.T_world_passive)
    assert spilled.tip_enters and not spilled.carried_level
    assert spilled.max_carry_tilt_deg > spilled.level_tolerance_deg + 15.0


def test_a_path_that_never_enters_fails_a(scoop: PreparedDemonstration) -> None:
    demo, tool = scoop.demo, scoop.tool
    assert tool is not None
    T = _recorded(scoop).copy()
    T[:, 2, 3] += 0.1
    above = check_scoop(T, tool, demo.task.passive, demo.T_world_passive)
    assert not above.tip_enters and above.tip_enter_index is None and above.tip_depth_m == 0.0
    assert not above.carried_level and above.collision_free


def test_a_failed_scoop_says_why_and_is_not_exported(scoop: PreparedDemonstration) -> None:
    good = plan_transfer(scoop, _identity(scoop.demo)).report
    missed = dataclasses.replace(good, tip_enters=False, tip_depth_m=0.004)
    assert not missed.passed
    assert "its tip does not reach the contents" in (export_refusal(missed) or "")
    assert any("never reaches the contents" in r for r in failure_reasons(missed))
    tilted = dataclasses.replace(good, carried_level=False, max_carry_tilt_deg=55.0)
    assert "the bowl tilts 55°" in (export_refusal(tilted) or "")
    hit = dataclasses.replace(good, collision_free=False, colliding_steps=(4, 5))
    assert "wall or bottom at 2 steps from step 4" in (export_refusal(hit) or "")
    assert export_refusal(dataclasses.replace(good, table_collision_free=False)) is not None


def test_a_stored_pour_report_without_the_task_reads_as_a_pour() -> None:
    fields = {
        "status": "converged",
        "reached_goal": True,
        "message": "",
        "collision_free": True,
        "colliding_steps": [],
        "table_collision_free": True,
        "pours_in": True,
        "pour_start_index": 3,
        "max_tilt_outside_deg": 10.0,
        "tilt_threshold_deg": 40.0,
        "planning_time_s": 0.1,
        "iterations": 10,
        "path_steps": 20,
    }
    report = report_from_dict(fields)
    assert report.task == "pour" and report.passed and export_refusal(report) is None
    assert (
        isinstance(report, PlanReport)
        and not report_from_dict({**fields, "pours_in": False}).passed
    )


def test_an_undeclared_tool_is_estimated_with_its_tip_above_the_floor(
    arm: BaxterLeftArm,
) -> None:
    demo = make_scoop(arm, declare_tool=False)
    T = arm.fk_batch(demo.recording.q_left)
    tool = estimate_tool(demo, T)
    assert tool.estimated and "deepest point" in tool.note
    tip = (T @ np.r_[tool.tip_gripper_m, 1.0]) @ invert(demo.T_world_passive).T
    floor = demo.task.passive.wall_m + TIP_FLOOR_CLEARANCE_M
    assert float(tip[:, 2].min()) == pytest.approx(floor, abs=0.01)
    prepared = prepare_demonstration(demo, task="scoop")
    assert prepared.kind is TaskKind.SCOOP and prepared.tool is not None
    assert prepared.tool.estimated
    # the hand stays high: with no tool declared it looks like a pour, planned when forced
    assert "looks like a pour" in prepared.warnings[0]
    forced = TransferOptions(allow_non_pour=True)
    report = plan_transfer(prepared, _identity(demo), options=forced).report
    assert report.tool_estimated and "estimated" in report.tool and report.tip_enters


def test_a_declared_scoop_that_never_dips_is_refused(scoop_demo: Demonstration) -> None:
    away = np.array(scoop_demo.T_world_passive, dtype=float)
    away[0, 3] += 0.3
    demo = dataclasses.replace(scoop_demo, T_world_passive=away)
    prepared = prepare_demonstration(demo, task="scoop")
    assert (
        prepared.kind is TaskKind.SCOOP
        and "never reaches the passive's contents" in prepared.warnings[-1]
    )
    with pytest.raises(NotAScoopError, match="is not a scoop"):
        plan_transfer(prepared, _identity(demo))


def test_the_scoop_keeps_its_depth_over_the_floor_of_a_deeper_passive(
    scoop: PreparedDemonstration,
) -> None:
    """C-frames at the cavity floor: in a deeper bowl the tip goes as far above the floor
    as it did in the demonstration; the baseline (relative to the base) does too, but it
    cannot follow a passive moved elsewhere."""
    deeper = Container(0.08, 0.08, 2, 0.075)
    T = np.array(scoop.demo.T_world_passive, dtype=float)
    instance = TaskInstance(scoop.demo.task.primary, deeper, T)
    plan = plan_transfer(scoop, instance, "cframe")
    assert plan.report.reached_goal and plan.report.tip_enters
    demo_floor = float(scoop.recorded.tip_passive[:, 2].min())  # type: ignore[attr-defined]
    new_floor = float(plan.checks.tip_passive[:, 2].min())  # type: ignore[attr-defined]
    assert new_floor == pytest.approx(demo_floor, abs=0.01)


def test_a_tool_held_otherwise_is_offered_its_tip_turned_to_keep_the_grip(
    scoop: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    from planner.tasks.rules import rules_for
    from planner.tools import with_grip
    from planner.transfer import TransferOptions

    tool = scoop.tool
    assert tool is not None
    rules = rules_for("scoop")
    same = rules.held_cframes(scoop, _identity(scoop.demo), arm, TransferOptions())
    assert [c.label for c in same] == ["tip of the spoon"]
    # the same spoon rolled 60° about its bowl's axis in the hand
    roll = np.eye(4)
    roll[:2, :2] = [[np.cos(1.0), -np.sin(1.0)], [np.sin(1.0), np.cos(1.0)]]
    rolled = with_grip(tool, tool.T_gripper_tool @ roll, estimated=False, note="")
    instance = dataclasses.replace(_identity(scoop.demo), tool=rolled)
    options = rules.held_cframes(scoop, instance, arm, TransferOptions())
    assert len(options) == 2 and "turned" in options[1].label
    demo_R = (scoop.T_gripper_primary @ scoop.cframes.T_primary_cframe)[:3, :3]
    new_R = (rolled.T_gripper_tool @ options[1].T_primary_cframe)[:3, :3]
    assert_arrays_close(new_R, demo_R, atol=1e-9)


def test_a_tip_that_misses_shallow_contents_is_offered_a_lower_scoop(
    scoop: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    from types import SimpleNamespace

    from planner.cframes import PassiveHeading
    from planner.tasks.rules import rules_for
    from planner.transfer import TransferOptions, transfer_guiding_poses
    from planner.transfer.types import Candidate, CandidateFrames, Repair

    rules = rules_for("scoop")
    instance = dataclasses.replace(_identity(scoop.demo), passive=Container(0.09, 0.09, 2, 0.02))
    options = TransferOptions(candidate_search=False)
    lip = rules.held_cframes(scoop, instance, arm, options)[0]
    # the transferred scoop held 1 cm high, so that its tip stays above the contents
    lift = 0.01
    moved = transfer_guiding_poses(scoop, instance, Method.CFRAME, arm, lip=lip, lift_m=lift)
    assert scoop.tool is not None
    passive, T_world_passive = instance.passive, instance.T_world_passive
    checks = check_scoop(moved.T_world_gripper, scoop.tool, passive, T_world_passive)
    plan = SimpleNamespace(checks=checks)
    candidate = Candidate(
        CandidateFrames(lip, PassiveHeading.TOWARDS_PRIMARY),
        Repair(lift_m=lift),
        moved,
        None,  # type: ignore[arg-type]
    )
    repairs = rules.task_repairs(scoop, instance, candidate, plan, options)  # type: ignore[arg-type]
    tip_low = float(checks.tip_passive[:, 2].min())
    surface = instance.passive.wall_m + 0.5 * (instance.passive.h - instance.passive.wall_m)
    lowered = [r for r in repairs if np.min(r.lift_m) < lift]
    assert tip_low > 0.5 * (instance.passive.wall_m + TIP_FLOOR_CLEARANCE_M + surface)
    # lowered in the passive; the poses above it keep their lift
    assert len(lowered) == 1 and float(np.max(lowered[0].lift_m)) == lift
    # a candidate already repaired for its task is not repaired again
    again = dataclasses.replace(candidate, repair=Repair(lift_m=-0.01))
    assert rules.task_repairs(scoop, instance, again, plan, options) == []  # type: ignore[arg-type]


def test_the_dip_keeps_its_height_in_proportion_and_a_deeper_bowl_clears_the_floor(
    scoop: PreparedDemonstration,
) -> None:
    from planner.tasks.scoop import SCOOP
    from planner.tools import spoon_tool, with_grip

    demo = scoop.demo.task.passive
    identity = _identity(scoop.demo)
    assert SCOOP.dip_height(scoop, identity) == pytest.approx(0.0, abs=1e-12)
    shallow = dataclasses.replace(identity, passive=dataclasses.replace(demo, h=0.6 * demo.h))
    assert SCOOP.dip_height(scoop, shallow) < 0.0  # lower over the floor of a shallower cavity
    assert scoop.tool is not None
    ladle = with_grip(
        spoon_tool(Container(0.04, 0.04, 2, 0.035), handle_length_m=0.2),
        scoop.tool.T_gripper_tool,
        estimated=False,
        note="",
    )
    deeper_bowl = dataclasses.replace(identity, tool=ladle)
    assert SCOOP.dip_height(scoop, deeper_bowl) > 0.005  # raised: the ladle hangs below its tip


def test_a_tool_with_the_default_grip_is_held_as_the_demonstration_holds_its_own(
    scoop: PreparedDemonstration,
) -> None:
    """The default grip is the pours' start's; the demonstrated one says how this scoop
    holds a tool. A declared grip is kept."""
    from planner.tasks.scoop import SCOOP
    from planner.tools import spoon_tool, with_grip

    demo_tool = scoop.tool
    assert demo_tool is not None
    rolled = np.eye(4)
    rolled[:3, :3] = _rot_y(0.0)[:3, :3] @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    # the demonstration's spoon held a quarter turn about the approach axis from the default
    turned = with_grip(demo_tool, rolled @ demo_tool.T_gripper_tool, estimated=False, note="")
    demo = dataclasses.replace(scoop.demo, task=dataclasses.replace(scoop.demo.task, tool=turned))
    prepared = prepare_demonstration(demo)
    ladle = spoon_tool(Container(0.04, 0.04, 2, 0.035), handle_length_m=0.2)
    assert ladle.has_default_grip and not turned.has_default_grip
    held = SCOOP.instance_held(prepared, dataclasses.replace(_identity(demo), tool=ladle))
    assert_arrays_close(held.T_gripper_held[:3, :3], turned.T_gripper_tool[:3, :3], atol=1e-9)
    declared = with_grip(ladle, ladle.T_gripper_tool, estimated=False, note="declared")
    declared = dataclasses.replace(declared, grip_offset_m=(0.0, 0.0, 0.25))
    kept = SCOOP.instance_held(prepared, dataclasses.replace(_identity(demo), tool=declared))
    assert_arrays_close(kept.T_gripper_held, declared.T_gripper_tool, atol=1e-12)


def test_a_bigger_bowl_dips_with_its_centre_where_the_demonstrated_bowls_was(
    scoop: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    """The tip is the bowl's front rim: a ladle kept on the spoon's tip path reaches twice as
    far behind it, towards the wall; the dip moves so the bowls' centres coincide."""
    from planner.tasks.rules import rules_for
    from planner.tasks.scoop import SCOOP
    from planner.tools import held_like, spoon_tool
    from planner.transfer import TransferOptions, transfer_guiding_poses

    identity = _identity(scoop.demo)
    assert_arrays_close(SCOOP.bowl_shift(scoop, identity), np.zeros(3), atol=1e-12)
    assert scoop.tool is not None
    ladle = held_like(spoon_tool(Container(0.04, 0.04, 2, 0.035), 0.2), scoop.tool)
    instance = dataclasses.replace(identity, tool=ladle)
    shift = SCOOP.bowl_shift(scoop, instance)
    assert shift[2] == 0.0 and float(np.hypot(*shift[:2])) > 0.005

    def centre(T_world_gripper: np.ndarray, tool) -> np.ndarray:  # type: ignore[no-untyped-def]
        T = T_world_gripper @ tool.T_gripper_tool
        return np.asarray(T[:, :3, :3] @ [0.0, 0.0, 0.5 * tool.bowl.h] + T[:, :3, 3])

    lips = rules_for("scoop").held_cframes(scoop, instance, arm, TransferOptions())
    lip = next(c for c in lips if c.label == "tip of the spoon")
    moved = transfer_guiding_poses(scoop, instance, Method.CFRAME, arm, lip=lip)
    G = np.asarray(scoop.guiding.T_world_gripper)
    tip = (G @ scoop.tool.T_gripper_tip)[:, :3, 3]
    local = (np.c_[tip, np.ones(len(tip))] @ invert(scoop.demo.T_world_passive).T)[:, :3]
    deepest = int(np.argmin(np.where(local[:, 2] < scoop.demo.task.passive.h, local[:, 2], 9)))
    demo_centre = centre(G, scoop.tool)[deepest]
    new_centre = centre(moved.T_world_gripper, ladle)[deepest]
    # within a few mm, not exactly: the passive C-frame heads towards the new tip's start
    off = float(np.hypot(*(new_centre[:2] - demo_centre[:2])))
    assert off < 0.3 * float(np.hypot(*shift[:2])), (off, shift)


def test_a_long_handle_that_would_hit_a_tall_rim_is_raised_over_it(
    scoop: PreparedDemonstration, arm: BaxterLeftArm, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At the demonstrated tilt a 15 cm handle in a narrow passive 10 cm tall crosses the
    rim; the first C-frame offered turns the tool about its tip to lift the handle over it
    (here by what the carry's level tolerance leaves: fewer steps hit the wall)."""
    from planner.tasks.rules import rules_for
    from planner.tasks.scoop import ScoopRules
    from planner.tools import spoon_tool

    rules = rules_for("scoop")
    identity = _identity(scoop.demo)
    same = rules.held_cframes(scoop, identity, arm, TransferOptions())
    assert not any("raised" in c.label for c in same)
    spoon = spoon_tool(Container(0.022, 0.016, 2, 0.01), handle_length_m=0.15)
    instance = dataclasses.replace(identity, passive=Container(0.045, 0.045, 2, 0.10), tool=spoon)
    lips = rules.held_cframes(scoop, instance, arm, TransferOptions())
    assert "handle raised" in lips[0].label and lips[1].label == "tip of the spoon"
    assert_arrays_close(lips[0].T_primary_cframe[:3, 3], lips[1].T_primary_cframe[:3, 3])
    paper = rules.held_cframes(scoop, instance, arm, TransferOptions(candidate_search=False))
    assert paper[0].label == "tip of the spoon"  # the paper's planner plans the tip
    first = TransferOptions(max_candidates=1)
    raised = plan_transfer(scoop, instance, options=first).report
    monkeypatch.setattr(ScoopRules, "_raised_tip", lambda *args: [])
    kept = plan_transfer(scoop, instance, options=first).report
    assert "handle raised" in raised.lip_label and kept.lip_label == "tip of the spoon"
    assert len(raised.colliding_steps) < len(kept.colliding_steps)
    assert raised.carried_level and raised.tip_enters


def test_a_deep_tool_held_upright_going_in_is_raised_there_not_over_the_whole_dip(
    scoop: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    """A mug's body hangs below its tip when held more upright going in: that pose is raised
    so the body keeps the floor clearance the dip gives it, and the dip keeps its depth."""
    from planner.tasks.scoop import SCOOP
    from planner.tools import cup_tool
    from planner.transfer import transfer_guiding_poses

    assert scoop.tool is not None
    demo_tool, passive = scoop.tool, scoop.demo.task.passive
    mug = cup_tool(Container(0.04, 0.04, 2, 0.08))
    instance = dataclasses.replace(_identity(scoop.demo), tool=mug)
    G = np.asarray(scoop.guiding.T_world_gripper)
    T_B_W = invert(scoop.demo.T_world_passive)
    over_floor = (T_B_W @ G @ demo_tool.T_gripper_tip)[:, 2, 3] - passive.wall_m
    inside = np.asarray(passive.inside_opening((T_B_W @ G @ demo_tool.T_gripper_tip)[:, :2, 3]))
    k = int(np.argmin(np.where(inside, over_floor, np.inf)))
    surface = 0.5 * (passive.h - passive.wall_m)  # CONTENTS_FRACTION
    # going in: the tip above the contents, the gripper turned about the tip so that the
    # mug hangs lowest below it
    tip = (G[k] @ demo_tool.T_gripper_tip)[:3, 3]

    def going_in(angle: float) -> np.ndarray:
        R = np.eye(4)
        R[:3, :3] = _rot_y(angle)[:3, :3]
        T = R @ G[k]
        T[:3, 3] = R[:3, :3] @ (G[k][:3, 3] - tip) + tip
        T[2, 3] += surface - over_floor[k] + 0.005
        return T

    def hang(T: np.ndarray) -> float:
        T_tool = T @ SCOOP.instance_held(scoop, instance).T_gripper_held
        return float(((T_tool[:3, :3] @ mug.mesh_arrays()[0].T)[2] + T_tool[2, 3]).min())

    angles = np.linspace(-0.8, 0.8, 17)
    pose = going_in(float(angles[np.argmin([hang(going_in(a)) for a in angles])]))
    guiding = dataclasses.replace(
        scoop.guiding,
        rows=np.insert(scoop.guiding.rows, k, scoop.guiding.rows[k]),
        T_world_gripper=np.insert(G, k, pose, axis=0),
        T_passive_gripper=np.insert(scoop.guiding.T_passive_gripper, k, T_B_W @ pose, axis=0),
    )
    going = dataclasses.replace(scoop, guiding=guiding)
    assert SCOOP.dip_height(going, instance) == pytest.approx(SCOOP.dip_height(scoop, instance))
    lifts = SCOOP.pose_lifts(going, instance)
    assert lifts[k] > 0.005 and np.all(np.delete(lifts, k) == 0.0)
    assert np.all(SCOOP.pose_lifts(scoop, _identity(scoop.demo)) == 0.0)
    moved = transfer_guiding_poses(going, instance, Method.CFRAME, arm, lip=None)
    T_B_W_new = invert(instance.T_world_passive)
    lows = [hang(T_B_W_new @ T) for T in moved.T_world_gripper[[k, k + 1]]]
    # the lifted pose keeps the clearance the deepest pose has (within the heading's turn)
    assert lows[0] == pytest.approx(lows[1], abs=0.002) and lows[1] > passive.wall_m


def test_a_tool_with_the_default_grip_is_also_tried_in_it_frame_by_frame(
    scoop: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    from planner.tasks.rules import rules_for
    from planner.tasks.scoop import SCOOP
    from planner.tools import spoon_tool, with_grip
    from planner.transfer.search import SEARCH_HEADINGS, _frames

    ladle = spoon_tool(Container(0.04, 0.04, 2, 0.035), handle_length_m=0.2)
    instance = dataclasses.replace(_identity(scoop.demo), tool=ladle)
    # the fixture's spoon is held in the default grip: one grip to try
    assert SCOOP.instance_variants(scoop, instance) == [instance]
    demo_tool = scoop.tool
    assert demo_tool is not None
    rolled = np.eye(4)
    rolled[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # a quarter turn about the approach
    turned = with_grip(demo_tool, rolled @ demo_tool.T_gripper_tool, estimated=False, note="")
    demo = dataclasses.replace(scoop.demo, task=dataclasses.replace(scoop.demo.task, tool=turned))
    scoop = prepare_demonstration(demo)
    instance = dataclasses.replace(_identity(demo), tool=ladle)
    variants = SCOOP.instance_variants(scoop, instance)
    assert variants[0] is instance
    assert [v.tool.has_default_grip for v in variants] == [True, False]  # type: ignore[union-attr]
    demo_like, own = (SCOOP.instance_held(scoop, v).T_gripper_held for v in variants)
    assert_arrays_close(own, ladle.T_gripper_tool, atol=1e-12)
    assert_arrays_close(demo_like[:3, :3], turned.T_gripper_tool[:3, :3], atol=1e-9)
    declared = variants[1]
    assert SCOOP.instance_variants(scoop, declared) == [declared]
    assert rules_for("pour").instance_variants(scoop, instance) == [instance]
    frames = _frames(scoop, instance, arm, TransferOptions(), SCOOP, list(SEARCH_HEADINGS), True)
    # grouped by C-frame and heading: each group's first grip, then the other
    assert [[f[0].tool.grip_declared for f in g] for g in frames] == [[False, True]] * len(frames)  # type: ignore[union-attr]
    assert [g[0][1].heading for g in frames[:3]] == list(SEARCH_HEADINGS)
    assert all(g[0][1].heading == g[1][1].heading for g in frames)
    paper = [SEARCH_HEADINGS[1]]  # the paper's heading, the only one without the search
    alone = _frames(scoop, instance, arm, TransferOptions(), SCOOP, paper, False)
    assert len(alone) == 1 and len(alone[0]) == 1 and alone[0][0][0] is instance


def test_a_frame_the_demonstrations_grip_cannot_reach_is_tried_in_the_tools_own_grip(
    scoop: PreparedDemonstration, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Joint limits meet one grip or the other: a miss in the first is planned in the other
    with the same C-frame and heading, and the plan that passes is the other grip's."""
    import planner.transfer.search as search
    from planner.motion import StopReason
    from planner.tools import spoon_tool, with_grip

    assert scoop.tool is not None
    rolled = np.eye(4)
    rolled[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    turned = with_grip(scoop.tool, rolled @ scoop.tool.T_gripper_tool, estimated=False, note="")
    demo = dataclasses.replace(scoop.demo, task=dataclasses.replace(scoop.demo.task, tool=turned))
    prepared = prepare_demonstration(demo)
    spoon = spoon_tool(scoop.tool.bowl, scoop.tool.handle_length_m, scoop.tool.handle_width_m)
    real = search._plan_candidate
    tried: list[tuple[bool, str]] = []

    def first_grip_misses(*args, **kwargs):  # type: ignore[no-untyped-def]
        candidate = real(*args, **kwargs)
        grip_declared = args[1].tool.grip_declared
        tried.append((grip_declared, args[6].heading.value))
        if grip_declared:
            return candidate
        missed = dataclasses.replace(candidate.path, status=StopReason.JOINT_LIMIT)
        return dataclasses.replace(candidate, path=missed)

    monkeypatch.setattr(search, "_plan_candidate", first_grip_misses)
    instance = dataclasses.replace(_identity(demo), tool=spoon)
    plan = plan_transfer(prepared, instance, Method.CFRAME, TransferOptions())
    assert tried[0][0] is False and tried[1] == (True, tried[0][1])
    assert plan.report.reached_goal and plan.instance.tool.grip_declared  # type: ignore[union-attr]
    assert "held as the demonstration" not in plan.report.tool
