"""The compiled resolved-rate kernels against independent references (pinocchio, numpy)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import ATOL, assert_arrays_close
from scipy.spatial.transform import Rotation

import planner.resolved_rate as rr
from planner.motion import MotionOptions, _Tracker
from planner.robot import START_CONFIGURATION, BaxterLeftArm


@pytest.fixture(scope="module")
def tracker(arm: BaxterLeftArm) -> _Tracker:
    return _Tracker(arm, MotionOptions())


def test_log3_matches_pinocchio_from_zero_to_pi() -> None:
    rng = np.random.default_rng(14)
    axes = Rotation.random(300, random_state=15).as_rotvec()
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    # small angles (series), the bulk, and angles within 1e-3 of π (the symmetric branch)
    angles = np.r_[
        rng.uniform(0, 1e-4, 100), rng.uniform(1e-4, 3.1, 100), math.pi - rng.uniform(0, 1e-3, 100)
    ]
    for axis, angle in zip(axes, angles, strict=True):
        R = Rotation.from_rotvec(axis * angle).as_matrix()
        assert_arrays_close(rr.log3(R), pin.log3(R), atol=1e-9, err_msg=f"angle {angle}")


def test_exp6_matches_pinocchio() -> None:
    rng = np.random.default_rng(16)
    twists = np.r_[rng.normal(0, 1, (100, 6)), rng.normal(0, 1e-6, (20, 6))]
    for xi in twists:
        assert_arrays_close(rr.exp6(xi), pin.exp6(xi).homogeneous, atol=ATOL)


def test_limit_gradient_is_the_capped_potential_gradient(tracker: _Tracker) -> None:
    rng = np.random.default_rng(17)
    opt = tracker.opt
    for _ in range(50):
        q = rng.uniform(tracker.lo, tracker.hi)
        u = (q - tracker.mid) / tracker.half
        p = opt.nullspace_power
        expected = p * opt.nullspace_gain * np.sign(u) * np.abs(u) ** (p - 1) / tracker.half
        peak = np.max(np.abs(expected))
        if peak > opt.nullspace_max_rad:
            expected *= opt.nullspace_max_rad / peak
        assert_arrays_close(tracker.limit_gradient(q), expected, atol=1e-15)


def test_unsaturated_step_is_the_damped_least_squares_solution(
    arm: BaxterLeftArm, tracker: _Tracker
) -> None:
    rng = np.random.default_rng(18)
    for rows in (slice(0, 6), slice(3, 5)):
        J = np.ascontiguousarray(arm.jacobian(START_CONFIGURATION)[rows])
        e = rng.normal(0, 1e-3, J.shape[0])
        grad = rng.normal(0, 1e-3, 7)
        q, saturated = tracker.step(START_CONFIGURATION, J, e, grad)
        A = J @ J.T + tracker.damp2 * np.eye(len(e))
        J_pinv = J.T @ np.linalg.inv(A)
        expected = J_pinv @ e - (np.eye(7) - J_pinv @ J) @ grad
        assert not saturated
        assert_arrays_close(q - START_CONFIGURATION, expected, atol=1e-12)


def test_saturated_step_pins_joints_at_their_limits_and_keeps_the_rest_free(
    arm: BaxterLeftArm, tracker: _Tracker
) -> None:
    q0 = START_CONFIGURATION.copy()
    q0[3] = tracker.hi[3] - 1e-4  # elbow just inside its (margin-shrunk) upper limit
    J = arm.jacobian(q0)
    e = J[:, 3] * 0.05  # a task asking the elbow to move 5 cm·rad further up
    q, saturated = tracker.step(q0, J, e, np.zeros(7))
    assert saturated
    assert np.all(q >= tracker.lo) and np.all(q <= tracker.hi)
    assert q[3] == pytest.approx(tracker.hi[3], abs=ATOL)
    # the free joints solve the task that is left once the pinned joint's motion is taken off
    pinned = np.isclose(q, tracker.lo, atol=ATOL) | np.isclose(q, tracker.hi, atol=ATOL)
    Jf = J[:, ~pinned]
    residual = e - J[:, pinned] @ (q - q0)[pinned]
    A = Jf @ Jf.T + tracker.damp2 * np.eye(6)
    assert_arrays_close((q - q0)[~pinned], Jf.T @ np.linalg.solve(A, residual), atol=1e-10)


def test_track_iteration_reaches_a_nearby_goal_with_the_error_shrinking(
    arm: BaxterLeftArm, tracker: _Tracker
) -> None:
    q = START_CONFIGURATION.copy()
    T0 = arm.fk(q)
    T_goal = T0.copy()
    T_goal[:3, 3] += (0.0, 0.0, 0.004)  # within one step of the screw: τ reaches 1 at once
    ctx = tracker.ctx
    rr.start_screw(ctx, T0, T_goal, pin.log6(pin.SE3(T0).actInv(pin.SE3(T_goal))).vector, 1.0)
    errors = []
    for _ in range(50):
        T, J = arm.fk_matrix_and_jacobian(q)
        errors.append(float(np.linalg.norm(T_goal[:3, 3] - T[:3, 3])))
        code, q = rr.track_iteration(q, T, J, ctx)
        if code != rr.CONTINUE:
            break
    assert code == rr.CONVERGED
    assert errors[-1] < MotionOptions().position_tol_m
    assert all(b < a for a, b in itertools.pairwise(errors))


def test_warm_up_compiles_every_kernel() -> None:
    assert rr.warm_up() >= 0.0
    for kernel in (rr.track_iteration, rr.ik_iteration, rr.upright_iteration, rr.dls_step):
        assert kernel.signatures  # compiled (or loaded from the cache) for the planner's types


def test_context_constants_follow_the_layout_table() -> None:
    offsets = rr.context_offsets(rr.CONTEXT_LAYOUT)
    names = [name for name, _ in rr.CONTEXT_LAYOUT]
    constants = [rr.C_REF, rr.C_START, rr.C_GOAL, rr.C_XI, rr.C_STATE, rr.C_LIMITS]
    constants += [rr.C_PARAMS, rr.C_UPRIGHT, rr.C_WORK]
    assert constants == [offsets[name] for name in names]
    # neighbouring slots touch: the kernels slice ctx[C_A:C_B] between them
    sizes = dict(rr.CONTEXT_LAYOUT)
    for (name, size), nxt in zip(rr.CONTEXT_LAYOUT, [*names[1:], "end"], strict=True):
        assert offsets[nxt] - offsets[name] == size, name
    assert sum(sizes.values()) == rr.CONTEXT_SIZE
    assert (sizes["state"], sizes["params"]) == (rr.STATE_SIZE, rr.PARAM_SIZE)


UPRIGHT_CONSTANTS = [rr.U_GAIN, rr.U_CAP, rr.U_REACH, rr.U_COS_MAX]


def test_the_nested_scratch_tables_fill_their_slots_and_give_the_constants() -> None:
    # (table, the slot of the parent table it fills, constants the kernels slice with)
    nested = (
        (rr.WORK_LAYOUT, dict(rr.CONTEXT_LAYOUT)["work"], [rr.W_ERROR, rr.W_GRADIENT, rr.W_STEP]),
        (
            rr.DLS_LAYOUT,
            dict(rr.WORK_LAYOUT)["step"],
            [rr.D_SOLVE, rr.D_TASK_ERROR, rr.D_FREE, rr.D_DQ, rr.D_OVER, rr.D_PINNED],
        ),
        (rr.SOLVE_LAYOUT, dict(rr.DLS_LAYOUT)["solve"], [rr.S_A, rr.S_L, rr.S_RHS]),
        (
            rr.UPRIGHT_LAYOUT,
            dict(rr.CONTEXT_LAYOUT)["upright"],
            [rr.U_Q_FROM, rr.U_Q_GOAL, rr.U_UP0, rr.U_UP1, *UPRIGHT_CONSTANTS],
        ),
    )
    for layout, slot_size, constants in nested:
        offsets = rr.context_offsets(layout)
        assert constants == [offsets[name] for name, _ in layout]
        assert offsets["end"] == sum(size for _, size in layout) == slot_size
    # the sizes the kernels' comments state: e (6) + gradient (7) + the step's 118
    assert (rr.WORK_SIZE, rr.DLS_SIZE, rr.SOLVE_SIZE, rr.UPRIGHT_SIZE) == (131, 118, 84, 24)


def test_start_upright_writes_the_upright_slots() -> None:
    ctx = rr.new_context(np.zeros((4, 7)), np.zeros(rr.PARAM_SIZE))
    q_from, q_goal = np.arange(7.0), np.arange(7.0) + 10
    up0, up1 = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0])
    rr.start_upright(ctx, q_from, q_goal, up0, up1, (0.1, 0.2, 0.3, 0.4))
    u = ctx[rr.C_UPRIGHT : rr.C_WORK]
    assert_arrays_close(u, np.r_[q_from, q_goal, up0, up1, 0.1, 0.2, 0.3, 0.4], atol=0)


def test_context_offsets_refuse_a_repeated_name_or_a_bad_size() -> None:
    with pytest.raises(ValueError, match="named twice"):
        rr.context_offsets((("a", 2), ("a", 3)))
    with pytest.raises(ValueError, match="positive int"):
        rr.context_offsets((("a", 2), ("b", 0)))


def test_new_context_puts_limits_and_parameters_in_their_slots() -> None:
    limits = np.arange(28, dtype=float).reshape(4, 7)
    params = np.linspace(1.0, 2.0, rr.PARAM_SIZE)
    ctx = rr.new_context(limits, params)
    assert ctx.shape == (rr.CONTEXT_SIZE,)
    assert_arrays_close(ctx[rr.C_LIMITS : rr.C_LIMITS + 28].reshape(4, 7), limits, atol=0)
    assert_arrays_close(ctx[rr.C_PARAMS : rr.C_PARAMS + rr.PARAM_SIZE], params, atol=0)
    rest = np.delete(ctx, np.r_[rr.C_LIMITS : rr.C_LIMITS + 28, rr.C_PARAMS : rr.C_UPRIGHT])
    assert not rest.any()
