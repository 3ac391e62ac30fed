"""The approach to the pour (issue 22): upright until over the opening, waypoints reached
within their tolerance, the shoulder heading and the side lips of box-like primaries."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from helpers import assert_arrays_close

from planner.cframes import PassiveHeading, heading_rad
from planner.checks import lowest_point_z
from planner.containers import Container
from planner.demonstration import Demonstration
from planner.demonstration.recording import JointRecording
from planner.explain import failure_reasons
from planner.motion import MotionOptions, StopReason, plan_through_poses
from planner.robot import BaxterLeftArm
from planner.se3 import axis_tilt_rad, rot_z
from planner.tasks.pour import PRE_POUR_CLEARANCE_M, lip_options, pre_pour_pose
from planner.transfer import (
    Method,
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    prepare_demonstration,
    transfer_guiding_poses,
)
from planner.transfer import plan_transfer as plan_transfer_

TILT_THRESHOLD_DEG = 40.0


def _cut(demo: Demonstration, first_row: int) -> Demonstration:
    """The recording's start, then straight on from ``first_row``: the arm jumps from the
    upright start to a pose already tilted over the bowl, as when the recorder started late
    (the first guiding pose is then tilted; real Demo22's is)."""
    r = demo.recording
    rows = np.r_[0, first_row : r.n_rows]
    recording = JointRecording(
        r.time_s[rows], r.q_left[rows], r.q_right[rows], r.gripper_left[rows], r.gripper_right[rows]
    )
    return dataclasses.replace(demo, recording=recording, name=f"{demo.name}-from-{first_row}")


@pytest.fixture(scope="module")
def tilted_start(demo1: Demonstration) -> PreparedDemonstration:
    """demo1 from row 720 (tilted 66° over the bowl) after its start row."""
    return prepare_demonstration(_cut(demo1, 720))


def _tilt_deg(T_world_gripper: np.ndarray, T_gripper_primary: np.ndarray) -> np.ndarray:
    return np.degrees(axis_tilt_rad(T_world_gripper @ T_gripper_primary))


@pytest.mark.parametrize("method", list(Method))
def test_identity_of_a_tilted_first_pose_pours_in(
    tilted_start: PreparedDemonstration, method: Method
) -> None:
    """The recorded path pours in; the screw from the start straight to the tilted first
    guiding pose would tilt the can 56° outside the rim; the pre-pour pose keeps it upright
    until it is over the bowl, with both methods."""
    prepared = tilted_start
    demo = prepared.demo
    assert prepared.recorded.pours_in
    first_tilt = _tilt_deg(prepared.guiding.T_world_gripper, prepared.T_gripper_primary)[0]
    assert first_tilt > TILT_THRESHOLD_DEG  # the case the approach is for
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    plan = plan_transfer_(prepared, instance, method)
    r = plan.report
    assert r.passed, r
    assert r.max_tilt_outside_deg < 0.5 * TILT_THRESHOLD_DEG
    # The plan went through one more pose than the transferred ones: the pre-pour pose,
    # upright.
    assert len(plan.guiding_T_world_gripper) == len(prepared.guiding) + 1
    pre = _tilt_deg(plan.guiding_T_world_gripper[:1], plan.T_gripper_primary)[0]
    assert pre < 1e-3  # [deg]; arccos near 1 keeps ~1e-6


def test_pre_pour_pose_is_upright_about_the_lip_and_clears_the_rim(
    tilted_start: PreparedDemonstration,
) -> None:
    prepared = tilted_start
    demo = prepared.demo
    T_E_Br = prepared.T_gripper_primary
    T_Br_Cr = prepared.cframes.T_primary_cframe
    T_W_Bs = np.asarray(demo.T_world_passive)
    first = prepared.guiding.T_world_gripper[0]
    args = (T_E_Br, T_Br_Cr, demo.task.primary, demo.task.passive, T_W_Bs, TILT_THRESHOLD_DEG)
    pre = pre_pour_pose(first, *args)
    assert pre is not None
    T_pre = pre @ T_E_Br
    assert float(axis_tilt_rad(T_pre)) < 1e-6
    # The lip stays above where the pour begins (only raised) …
    lip_first = (first @ T_E_Br @ T_Br_Cr)[:3, 3]
    lip_pre = (T_pre @ T_Br_Cr)[:3, 3]
    assert_arrays_close(lip_pre[:2], lip_first[:2], atol=1e-9)
    assert lip_pre[2] >= lip_first[2] - 1e-9
    # … and the upright primary's lowest point is at least the clearance above the rim.
    rim_z = T_W_Bs[2, 3] + demo.task.passive.h
    assert float(lowest_point_z(demo.task.primary, T_pre)[0]) >= rim_z + PRE_POUR_CLEARANCE_M - 1e-9
    # An upright first pose needs none.
    upright = pre_pour_pose(pre, *args)
    assert upright is None


def test_waypoints_count_as_reached_within_their_tolerance(
    arm: BaxterLeftArm, prepared1: PreparedDemonstration
) -> None:
    """A goal pose before the last that the tracker stops short of (here: a pose it cannot
    get within the tight tolerance of, because the tight tolerance is stricter than the
    stall allows) passes within the waypoint tolerance; the last pose never does."""
    goals = prepared1.guiding.T_world_gripper[1:4]
    q0 = prepared1.q_start
    # Tight tolerances no tracker step meets: only the waypoint tolerance lets it on.
    strict = MotionOptions(position_tol_m=1e-9, rotation_tol_rad=1e-9, stall_iterations=5)
    path = plan_through_poses(arm, q0, goals, strict)
    assert not path.converged
    assert path.goals_reached == len(goals) - 1  # every waypoint, not the last
    assert path.near_goals == tuple(range(len(goals) - 1))
    no_slack = dataclasses.replace(
        strict, waypoint_position_tol_m=1e-9, waypoint_rotation_tol_rad=1e-9
    )
    assert plan_through_poses(arm, q0, goals, no_slack).goals_reached == 0
    default = plan_through_poses(arm, q0, goals)
    assert default.converged and default.near_goals == ()
    assert "waypoint tolerance" not in default.message


def test_shoulder_heading_turns_the_pour_with_the_passive_around_the_shoulder(
    arm: BaxterLeftArm, prepared3: PreparedDemonstration
) -> None:
    """``from_shoulder``: the passive C-frame turns with the bearing from the shoulder axis,
    so a passive moved on a circle about the shoulder gets the demonstration turned by the
    same angle; on the demonstration's own instance it is the demonstrated frame."""
    demo = prepared3.demo
    T_W_Bs = np.asarray(demo.T_world_passive)
    shoulder = arm.model.jointPlacements[1].translation
    own = TaskInstance(demo.task.primary, demo.task.passive, T_W_Bs)
    moved = transfer_guiding_poses(
        prepared3, own, Method.CFRAME, arm, passive_heading="from_shoulder"
    )
    T_demo_cs = T_W_Bs @ prepared3.cframes.T_passive_cframe
    assert_arrays_close(moved.T_world_passive_cframe, T_demo_cs, atol=1e-9)
    turn = math.radians(25.0)
    R = rot_z(turn)[:2, :2]
    xy = R @ (T_W_Bs[:2, 3] - shoulder[:2]) + shoulder[:2]
    turned = TaskInstance.on_table(
        demo.task.primary, demo.task.passive, float(xy[0]), float(xy[1]), 0.0
    )
    moved = transfer_guiding_poses(
        prepared3, turned, Method.CFRAME, arm, passive_heading=PassiveHeading.FROM_SHOULDER
    )
    # The turn is the change of the C-frames' bearings from the shoulder (the passive
    # C-frame sits off the passive's axis by the demonstrated offset, so nearly 25°).
    bearing = [
        math.atan2(*(T[:2, 3] - shoulder[:2])[::-1])
        for T in (moved.T_world_passive_cframe, T_demo_cs)
    ]
    assert abs(math.degrees(bearing[0] - bearing[1]) - 25.0) < 3.0
    assert_arrays_close(
        moved.T_world_passive_cframe[:3, :3],
        rot_z(bearing[0] - bearing[1]) @ T_demo_cs[:3, :3],
        atol=1e-9,
    )


def test_box_like_primary_offers_the_side_at_the_demonstrated_turn(
    arm: BaxterLeftArm, prepared4: PreparedDemonstration
) -> None:
    """demo4 pours a quarter turn from the fingers: a box's corners are 45° from it, the
    middle of its side none; the demonstration rule tries that side first."""
    box = Container(0.04, 0.035, 6.0, 0.12)
    instance = TaskInstance.on_table(box, prepared4.demo.task.passive, 0.85, 0.2, 0.0)
    lips = lip_options(prepared4, instance, "demonstration", arm)
    assert lips[0].label.startswith("side")
    demo_heading = heading_rad(prepared4.cframes.T_primary_cframe)
    turn = math.remainder(heading_rad(lips[0].T_primary_cframe) - demo_heading, math.tau)
    assert abs(math.degrees(turn) - lips[0].turn_deg) < 1e-6
    assert abs(lips[0].turn_deg) < 5.0  # demo4's lip is within a few degrees of −90°
    corners = [lip for lip in lips if lip.label.startswith("corner")]
    assert corners and min(abs(c.turn_deg) for c in corners) > 30.0
    assert [abs(lip.turn_deg) for lip in lips] == sorted(abs(lip.turn_deg) for lip in lips)
    paper = lip_options(prepared4, instance, "paper", arm)
    assert not any(lip.label.startswith("side") for lip in paper)


def test_a_miss_that_goes_into_the_table_says_so_first() -> None:
    """The fallback plan of a failed search that goes into the table: the explanation says
    it (and the report's message starts with it, see :func:`planner.transfer.plan_transfer`)."""
    report = PlanReport(
        status="no_progress",
        reached_goal=False,
        message="the held object goes into the table on this unfinished path; goal pose 2: …",
        collision_free=True,
        colliding_steps=(),
        table_collision_free=False,
        pours_in=False,
        pour_start_index=None,
        max_tilt_outside_deg=0.0,
        tilt_threshold_deg=TILT_THRESHOLD_DEG,
        planning_time_s=0.0,
        iterations=1,
        path_steps=2,
    )
    reasons = failure_reasons(report)
    assert any("table" in r for r in reasons)
    clear = dataclasses.replace(report, table_collision_free=True)
    assert not any("table" in r for r in failure_reasons(clear))


def test_the_last_goal_keeps_its_tight_tolerance_and_iteration_budget(
    arm: BaxterLeftArm, prepared1: PreparedDemonstration
) -> None:
    """Out of iterations on the last goal pose: the plan says so, however near it got."""
    goals = prepared1.guiding.T_world_gripper[1:3]
    starved = MotionOptions(iterations_per_step=0.05, stall_iterations=1, reroute_attempts=0)
    path = plan_through_poses(arm, prepared1.q_start, goals, starved)
    assert path.status is StopReason.ITERATION_LIMIT
    assert path.goals_reached < len(goals)
    assert "no convergence within" in path.message
