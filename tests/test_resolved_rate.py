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
import planner.resolved_rate_context as rrc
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
        q_next = np.empty(7)
        code = rr.track_iteration(q, T, J, ctx, q_next)
        if code != rr.CONTINUE:
            break
        q = q_next
    assert code == rr.CONVERGED
    assert errors[-1] < MotionOptions().position_tol_m
    assert all(b < a for a, b in itertools.pairwise(errors))


def test_warm_up_compiles_every_kernel() -> None:
    assert rr.warm_up() >= 0.0
    for kernel in (rr.track_iteration, rr.ik_iteration, rr.upright_iteration, rr.dls_step):
        assert kernel.signatures  # compiled (or loaded from the cache) for the planner's types


def test_context_constants_follow_the_layout_table() -> None:
    offsets = rrc.context_offsets(rrc.CONTEXT_LAYOUT)
    names = [name for name, _ in rrc.CONTEXT_LAYOUT]
    constants = [rrc.C_REF, rrc.C_START, rrc.C_GOAL, rrc.C_XI, rrc.C_STATE, rrc.C_LIMITS]
    constants += [rrc.C_PARAMS, rrc.C_UPRIGHT, rrc.C_WORK]
    assert constants == [offsets[name] for name in names]
    # neighbouring slots touch: the kernels slice ctx[C_A:C_B] between them
    sizes = dict(rrc.CONTEXT_LAYOUT)
    for (name, size), nxt in zip(rrc.CONTEXT_LAYOUT, [*names[1:], "end"], strict=True):
        assert offsets[nxt] - offsets[name] == size, name
    assert sum(sizes.values()) == rrc.CONTEXT_SIZE
    assert (sizes["state"], sizes["params"]) == (rrc.STATE_SIZE, rrc.PARAM_SIZE)


UPRIGHT_CONSTANTS = [rrc.U_GAIN, rrc.U_CAP, rrc.U_REACH, rrc.U_COS_MAX]


def test_the_nested_scratch_tables_fill_their_slots_and_give_the_constants() -> None:
    # (table, the slot of the parent table it fills, constants the kernels slice with)
    nested = (
        (
            rrc.WORK_LAYOUT,
            dict(rrc.CONTEXT_LAYOUT)["work"],
            [rrc.W_ERROR, rrc.W_GRADIENT, rrc.W_STEP],
        ),
        (
            rrc.DLS_LAYOUT,
            dict(rrc.WORK_LAYOUT)["step"],
            [rrc.D_SOLVE, rrc.D_TASK_ERROR, rrc.D_FREE, rrc.D_DQ, rrc.D_OVER, rrc.D_PINNED],
        ),
        (rrc.SOLVE_LAYOUT, dict(rrc.DLS_LAYOUT)["solve"], [rrc.S_A, rrc.S_L, rrc.S_RHS]),
        (
            rrc.UPRIGHT_LAYOUT,
            dict(rrc.CONTEXT_LAYOUT)["upright"],
            [rrc.U_Q_FROM, rrc.U_Q_GOAL, rrc.U_UP0, rrc.U_UP1, *UPRIGHT_CONSTANTS],
        ),
    )
    for layout, slot_size, constants in nested:
        offsets = rrc.context_offsets(layout)
        assert constants == [offsets[name] for name, _ in layout]
        assert offsets["end"] == sum(size for _, size in layout) == slot_size
    # the sizes the kernels' comments state: e (6) + gradient (7) + the step's 118
    assert (rrc.WORK_SIZE, rrc.DLS_SIZE, rrc.SOLVE_SIZE, rrc.UPRIGHT_SIZE) == (131, 118, 84, 24)


def test_start_upright_writes_the_upright_slots() -> None:
    ctx = rrc.new_context(np.zeros((4, 7)), np.zeros(rrc.PARAM_SIZE))
    q_from, q_goal = np.arange(7.0), np.arange(7.0) + 10
    up0, up1 = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0])
    rrc.start_upright(ctx, q_from, q_goal, up0, up1, (0.1, 0.2, 0.3, 0.4))
    u = ctx[rrc.C_UPRIGHT : rrc.C_WORK]
    assert_arrays_close(u, np.r_[q_from, q_goal, up0, up1, 0.1, 0.2, 0.3, 0.4], atol=0)


def test_context_offsets_refuse_a_repeated_name_or_a_bad_size() -> None:
    with pytest.raises(ValueError, match="named twice"):
        rrc.context_offsets((("a", 2), ("a", 3)))
    with pytest.raises(ValueError, match="positive int"):
        rrc.context_offsets((("a", 2), ("b", 0)))


def test_new_context_puts_limits_and_parameters_in_their_slots() -> None:
    limits = np.arange(28, dtype=float).reshape(4, 7)
    params = np.linspace(1.0, 2.0, rrc.PARAM_SIZE)
    ctx = rrc.new_context(limits, params)
    assert ctx.shape == (rrc.CONTEXT_SIZE,)
    assert_arrays_close(ctx[rrc.C_LIMITS : rrc.C_LIMITS + 28].reshape(4, 7), limits, atol=0)
    assert_arrays_close(ctx[rrc.C_PARAMS : rrc.C_PARAMS + rrc.PARAM_SIZE], params, atol=0)
    rest = np.delete(ctx, np.r_[rrc.C_LIMITS : rrc.C_LIMITS + 28, rrc.C_PARAMS : rrc.C_UPRIGHT])
    assert not rest.any()


def test_the_context_digest_follows_every_constant_the_kernels_freeze(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # numba's cache is keyed by resolved_rate.py; a context change must show in its digest.
    assert rr.context_digest() == rr.CONTEXT_DIGEST
    monkeypatch.setattr(rrc, "W_STEP", rrc.W_STEP + 1)
    assert rr.context_digest() != rr.CONTEXT_DIGEST
    monkeypatch.setattr(rrc, "W_STEP", rrc.W_STEP - 1)
    monkeypatch.setattr(rrc, "UPRIGHT_LAYOUT", (*rrc.UPRIGHT_LAYOUT, ("extra", 1)))
    assert rr.context_digest() != rr.CONTEXT_DIGEST
