"""The ScLERP + resolved-rate planner: tracking, convergence, limits, failures, robustness."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import REPLAY_ATOL_M, TRACK_ATOL_M

from planner.checks import approach_clearance, lowest_point_z
from planner.errors import InvalidInputError, JointLimitError, UnreachableError
from planner.motion import (
    MotionOptions,
    StopReason,
    plan_through_poses,
    solve_ik_multistart,
    track_pose_sequence,
)
from planner.robot import (
    JOINT_LOWER,
    JOINT_NAMES,
    JOINT_UPPER,
    START_CONFIGURATION,
    TABLE_Z_M,
    BaxterLeftArm,
)
from planner.se3 import exp6, invert, log6, screw_curve
from planner.transfer import Method, TaskInstance, transfer_guiding_poses


def _demo_goals(prepared) -> np.ndarray:  # type: ignore[no-untyped-def]
    return prepared.guiding.T_world_gripper


def test_tool_stays_on_each_screw_and_ends_at_the_goal(arm: BaxterLeftArm, prepared1) -> None:  # type: ignore[no-untyped-def]
    goals = _demo_goals(prepared1)
    opt = MotionOptions()
    path = plan_through_poses(arm, prepared1.q_start, goals, opt)
    assert path.status is StopReason.CONVERGED
    assert len(path.goal_rows) == len(goals)
    start_row = 0
    for k, end_row in enumerate(path.goal_rows):
        T_a = path.T_world_gripper[start_row]
        xi = log6(invert(T_a) @ goals[k])
        curve = screw_curve(T_a, xi, np.linspace(0.0, 1.0, 4001))[:, :3, 3]
        for T in path.T_world_gripper[start_row : end_row + 1]:
            assert np.min(np.linalg.norm(curve - T[:3, 3], axis=1)) <= TRACK_ATOL_M
        T_end = path.T_world_gripper[end_row]
        assert np.linalg.norm(T_end[:3, 3] - goals[k][:3, 3]) <= opt.position_tol_m
        assert np.linalg.norm(log6(invert(T_end) @ goals[k])[3:]) <= opt.rotation_tol_rad
        start_row = end_row


def test_path_never_leaves_joint_limits_and_has_no_nan(arm: BaxterLeftArm, prepared1) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(4)
    for _ in range(5):
        instance = TaskInstance.on_table(
            prepared1.demo.task.primary,
            prepared1.demo.task.passive,
            rng.uniform(0.706, 1.08),
            rng.uniform(-0.237, 0.783),
            rng.uniform(-np.pi, np.pi),
        )
        goals = transfer_guiding_poses(prepared1, instance, Method.BASELINE).T_world_gripper
        path = plan_through_poses(arm, prepared1.q_start, goals)
        assert np.all(np.isfinite(path.q))
        assert np.all(path.q >= arm.lower - 1e-12) and np.all(path.q <= arm.upper + 1e-12)


NO_REROUTE = MotionOptions(reroute_attempts=0)


def test_goal_beyond_the_wrist_roll_limit_is_a_joint_limit_failure(arm: BaxterLeftArm) -> None:
    q = START_CONFIGURATION.copy()
    q[6] = 2.9  # w2 0.16 rad below its limit, then ask for a 100° roll about the tool axis
    goal = arm.fk(q) @ exp6(np.r_[0, 0, 0, 0, 0, np.radians(100)])
    path = plan_through_poses(arm, q, goal[None], NO_REROUTE)
    assert path.status is StopReason.JOINT_LIMIT and not path.rerouted
    assert not path.converged and path.goals_reached == 0
    assert "limit" in path.message
    with pytest.raises(JointLimitError, match="limit") as caught:
        path.raise_for_status()
    error = caught.value
    assert error.path is path
    # The wrist roll ends at its limit (w0 with it): the error names it, its angle, its limits.
    assert "left_w2" in error.joints
    w2 = path.q[-1, 6]
    assert w2 > 2.9 and JOINT_UPPER[6] - w2 < 0.05
    assert f"left_w2 = {w2:.3f} rad is at its limit" in str(error)
    assert f"[{JOINT_LOWER[6]:.3f}, {JOINT_UPPER[6]:.3f}] rad" in str(error)
    first = JOINT_NAMES.index(error.joint)  # type: ignore[arg-type]
    assert error.value == path.q[-1, first]
    assert error.limits == (JOINT_LOWER[first], JOINT_UPPER[first])


def test_out_of_reach_goal_stops_without_progress(arm: BaxterLeftArm) -> None:
    goal = arm.fk(START_CONFIGURATION).copy()
    goal[:3, 3] += (1.0, 0.0, 0.0)  # a metre further than the arm can stretch
    path = plan_through_poses(arm, START_CONFIGURATION, goal[None])
    assert path.status is StopReason.NO_PROGRESS and not path.rerouted
    # Out of reach with every joint free: re-routing is not even tried.
    direct = plan_through_poses(arm, START_CONFIGURATION, goal[None], NO_REROUTE)
    assert path.iterations == direct.iterations and path.message == direct.message
    assert np.all(np.isfinite(path.q))
    with pytest.raises(UnreachableError):
        path.raise_for_status()


@pytest.mark.parametrize("which", ["prepared1", "prepared2"])
def test_replay_through_own_guiding_poses_follows_the_recording(
    arm: BaxterLeftArm, which: str, request: pytest.FixtureRequest
) -> None:
    prepared = request.getfixturevalue(which)
    path = plan_through_poses(arm, prepared.q_start, prepared.guiding.T_world_gripper)
    assert path.converged
    recorded = prepared.T_world_gripper[prepared.guiding.rows[0] : prepared.guiding.rows[-1] + 1]
    planned = path.T_world_gripper[:, :3, 3]
    gaps = [np.min(np.linalg.norm(planned - T[:3, 3], axis=1)) for T in recorded[::5]]
    assert max(gaps) <= REPLAY_ATOL_M


@pytest.mark.slow
def test_replays_relative_to_moved_passive_reach_the_goal(
    arm: BaxterLeftArm,
    prepared1,
    prepared2,  # type: ignore[no-untyped-def]
) -> None:
    """Baseline replays of both shipped demonstrations over a fixed 5 × 6 grid of passive
    poses covering the workspace (REFERENCE §3).

    Instances where some transferred guiding pose is out of the arm's reach altogether (no
    IK solution from 40 random starts) cannot be planned by any planner and are counted
    apart. The issue's target is 95 % of the others. Without re-routing this grid gives
    38/40 (the misses: demonstration #1 with the passive in front and to the right, where
    the wrist runs out of range during the pour); with it, 40/40, and 114/115 on the 8 × 10
    grid of ``bench/replay_grid.py`` (the one left has only approaches beyond the detour
    bound).
    """
    rng = np.random.default_rng(0)
    reached = feasible = 0
    for prepared in (prepared1, prepared2):
        for x in np.linspace(0.706, 1.08, 5):
            for y in np.linspace(-0.237, 0.783, 6):
                instance = TaskInstance.on_table(
                    prepared.demo.task.primary, prepared.demo.task.passive, x, y, 0.0
                )
                moved = transfer_guiding_poses(prepared, instance, Method.BASELINE)
                goals = moved.T_world_gripper
                path = plan_through_poses(arm, prepared.q_start, goals)
                if path.converged:
                    reached += 1
                    feasible += 1
                elif all(solve_ik_multistart(arm, T, rng) is not None for T in goals):
                    feasible += 1
    assert feasible >= 30  # most of the grid is inside the arm's reach
    assert reached / feasible >= 0.95, f"{reached}/{feasible} feasible replays reached the goal"


def _container_tilt_deg(T_world_gripper: np.ndarray) -> np.ndarray:
    """Tilt from vertical of the side-grasped container's axis (tool −x, REFERENCE §3)."""
    return np.degrees(np.arccos(np.clip(-T_world_gripper[:, 2, 0], -1.0, 1.0)))


def test_blocked_pour_is_rerouted_through_another_arm_configuration(
    arm: BaxterLeftArm,
    prepared1,  # type: ignore[no-untyped-def]
) -> None:
    """Demonstration #1 replayed with the bowl in front and to the right: the screw from the
    start ends with w1 and w2 at their limits, so the pour cannot be followed. Re-routed,
    the arm reaches the first guiding pose in another configuration, the container stays as
    upright as at the start and at the first guiding pose, and the screws are then followed.
    """
    instance = TaskInstance.on_table(
        prepared1.demo.task.primary, prepared1.demo.task.passive, 0.759, -0.124, 0.0
    )
    goals = transfer_guiding_poses(prepared1, instance, Method.BASELINE).T_world_gripper
    direct = plan_through_poses(arm, prepared1.q_start, goals, NO_REROUTE)
    assert direct.status is StopReason.JOINT_LIMIT and direct.goals_reached < len(goals)

    path = plan_through_poses(arm, prepared1.q_start, goals)
    assert path.converged and path.rerouted and "re-routing" in path.message
    assert len(path.goal_rows) == len(goals) and np.all(path.segment[: path.goal_rows[0]] == 0)
    assert np.all(path.q >= arm.lower) and np.all(path.q <= arm.upper)
    assert np.max(np.abs(np.diff(path.q, axis=0))) < 0.1  # a continuous path, no jumps
    np.testing.assert_allclose(path.q[0], prepared1.q_start)
    # The approach rows: the container's tilt never exceeds its tilt at either end by > 5°.
    approach = path.T_world_gripper[: path.goal_rows[0] + 1]
    tilt = _container_tilt_deg(approach)
    assert tilt.max() <= max(tilt[0], tilt[-1]) + 5.0
    # From the first guiding pose on, the tool is on the screws again.
    for k in range(1, len(goals)):
        a, b = path.goal_rows[k - 1], path.goal_rows[k]
        xi = log6(invert(path.T_world_gripper[a]) @ goals[k])
        curve = screw_curve(path.T_world_gripper[a], xi, np.linspace(0.0, 1.0, 2001))[:, :3, 3]
        for T in path.T_world_gripper[a : b + 1]:
            assert np.min(np.linalg.norm(curve - T[:3, 3], axis=1)) <= TRACK_ATOL_M
    # Deterministic: the same request gives the same path.
    again = plan_through_poses(arm, prepared1.q_start, goals)
    np.testing.assert_array_equal(again.q, path.q)


def _blocked_instance(prepared):  # type: ignore[no-untyped-def]
    """Demonstration #1 with the bowl in front and to the right: the direct screws run the
    wrist into its limits, so the approach is re-routed."""
    task = prepared.demo.task
    return TaskInstance.on_table(task.primary, task.passive, 0.759, -0.124, 0.0)


def _blocked_goals(prepared) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The baseline's guiding poses for :func:`_blocked_instance`."""
    moved = transfer_guiding_poses(prepared, _blocked_instance(prepared), Method.BASELINE)
    return moved.T_world_gripper


def _approach(path) -> np.ndarray:  # type: ignore[no-untyped-def]
    return path.T_world_gripper[: path.goal_rows[0] + 1]


def test_rerouted_approach_stays_within_the_detour_bound_and_above_the_table(
    arm: BaxterLeftArm,
    prepared1,  # type: ignore[no-untyped-def]
) -> None:
    instance = _blocked_instance(prepared1)
    moved = transfer_guiding_poses(prepared1, instance, Method.BASELINE)
    T_W_Bs = np.asarray(instance.T_world_passive)
    check = approach_clearance(instance.primary, instance.passive, T_W_Bs, moved.T_gripper_primary)
    path = plan_through_poses(arm, prepared1.q_start, moved.T_world_gripper, approach_check=check)
    assert path.converged and path.rerouted
    T = _approach(path)
    P = T[:, :3, 3]
    length = np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))
    assert length <= 2.0 * np.linalg.norm(P[-1] - P[0]) + 0.2
    lowest = lowest_point_z(instance.primary, T @ moved.T_gripper_primary)
    assert lowest.min() > TABLE_Z_M
    assert check(T) is None


def test_a_rejected_reroute_candidate_gives_way_to_the_next(
    arm: BaxterLeftArm,
    prepared1,  # type: ignore[no-untyped-def]
) -> None:
    goals = _blocked_goals(prepared1)
    first = plan_through_poses(arm, prepared1.q_start, goals)
    assert first.rerouted
    seen: list[np.ndarray] = []

    def reject_the_first(T_world_gripper: np.ndarray) -> str | None:
        seen.append(T_world_gripper)
        return "rejected for the test" if len(seen) == 1 else None

    second = plan_through_poses(arm, prepared1.q_start, goals, approach_check=reject_the_first)
    assert len(seen) >= 2 and second.converged and second.rerouted
    np.testing.assert_array_equal(seen[0], _approach(first))  # the first candidate was refused
    assert not np.array_equal(_approach(second), _approach(first))

    def reject_all(T_world_gripper: np.ndarray) -> str | None:
        return "below the table for the test"

    none = plan_through_poses(arm, prepared1.q_start, goals, approach_check=reject_all)
    assert not none.converged and not none.rerouted
    assert "re-routed approaches rejected: below the table for the test" in none.message


def test_detour_bound_rejects_long_approaches(
    arm: BaxterLeftArm,
    prepared1,  # type: ignore[no-untyped-def]
) -> None:
    goals = _blocked_goals(prepared1)
    tight = MotionOptions(reroute_detour_factor=1.0, reroute_detour_extra_m=1e-6)
    path = plan_through_poses(arm, prepared1.q_start, goals, tight)
    assert not path.rerouted  # no approach is a straight line
    assert "longer than the bound" in path.message
    assert MotionOptions().detour_bound_m(0.5) == pytest.approx(1.2)
    with pytest.raises(InvalidInputError, match="reroute_detour_factor"):
        MotionOptions(reroute_detour_factor=0.0)


def test_rerouting_is_not_tried_when_the_direct_plan_converges(
    arm: BaxterLeftArm,
    prepared1,  # type: ignore[no-untyped-def]
) -> None:
    goals = _demo_goals(prepared1)
    path = plan_through_poses(arm, prepared1.q_start, goals)
    direct = plan_through_poses(arm, prepared1.q_start, goals, NO_REROUTE)
    assert path.converged and not path.rerouted
    np.testing.assert_array_equal(path.q, direct.q)


def test_track_pose_sequence_follows_a_dense_path(arm: BaxterLeftArm) -> None:
    T0 = arm.fk(START_CONFIGURATION).copy()
    path = screw_curve(T0, np.array([0.1, 0.0, -0.05, 0.0, 0.0, 0.8]), np.linspace(0, 1, 200))
    _, residual = track_pose_sequence(arm, START_CONFIGURATION, path)
    assert residual.max() < 1e-3


def test_bad_inputs_are_rejected(arm: BaxterLeftArm) -> None:
    with pytest.raises(InvalidInputError):
        plan_through_poses(arm, START_CONFIGURATION, np.eye(4))
    with pytest.raises(InvalidInputError):
        plan_through_poses(arm, START_CONFIGURATION + 10.0, np.eye(4)[None])
    with pytest.raises(InvalidInputError):
        MotionOptions(step_m=0.0)
    with pytest.raises(InvalidInputError, match="reroute_attempts"):
        MotionOptions(reroute_attempts=-1)


def test_multistart_ik_finds_reachable_poses_and_refuses_far_ones(arm: BaxterLeftArm) -> None:
    rng = np.random.default_rng(3)
    T = arm.fk(START_CONFIGURATION).copy()
    q = solve_ik_multistart(arm, T, rng)
    assert q is not None and arm.within_limits(q)
    assert np.linalg.norm(arm.fk(q)[:3, 3] - T[:3, 3]) < 5e-4
    far = T.copy()
    far[:3, 3] += (1.5, 0.0, 0.0)
    assert solve_ik_multistart(arm, far, rng, attempts=5) is None
