"""The compiled resolved-rate kernels against independent references (pinocchio, numpy)."""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys
from collections.abc import Iterator

import numpy as np
import pinocchio as pin
import pytest
from helpers import ATOL, assert_arrays_close
from scipy.spatial.transform import Rotation

import planner.resolved_rate as rr
import planner.resolved_rate_context as rrc
from planner.errors import InvalidInputError
from planner.motion import _IK_STALL_STEPS, MotionOptions, _rows, _Tracker
from planner.robot import START_CONFIGURATION, BaxterLeftArm, SerialChain, serial_chain
from planner.transfer import PreparedDemonstration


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
    kernels = (rr.track_iteration, rr.ik_iteration, rr.upright_iteration, rr.dls_step)
    loops = (rr.fk_jacobian_into, rr.screw_twist_into, rr.track_screws, rr.ik_solve)
    loops += (rr.upright_run, rr.ik_starts)
    for kernel in (*kernels, *loops):
        assert kernel.signatures  # compiled (or loaded from the cache) for the planner's types


def _compiled_kinematics(
    q: np.ndarray, chain: SerialChain, joints: int = 7
) -> tuple[np.ndarray, np.ndarray]:
    T, J = np.empty((4, 4)), np.empty((6, joints))
    rr.fk_jacobian_into(q, chain.placements, chain.axes, T, J)
    return T, J


# The compiled kinematics repeat pinocchio's operations in its order (bitwise equal on
# Baxter with today's wheels); the tolerance leaves room for a build that fuses them.
KINEMATICS_ATOL = 1e-12


def test_compiled_kinematics_match_pinocchio_within_the_limits(arm: BaxterLeftArm) -> None:
    rng = np.random.default_rng(24)
    for _ in range(1000):
        q = rng.uniform(arm.lower, arm.upper)
        T, J = _compiled_kinematics(q, arm.chain)
        T_pin, J_pin = arm.fk_matrix_and_jacobian(q)
        assert_arrays_close(T, T_pin, atol=KINEMATICS_ATOL)
        assert_arrays_close(J, J_pin, atol=KINEMATICS_ATOL)


def _random_chain_model(seed: int) -> tuple[pin.Model, int]:
    """A serial pinocchio model of revolute joints about x, y and z at random placements,
    with a tool frame on its last joint."""
    rng = np.random.default_rng(seed)
    model = pin.Model()
    parent = 0
    for k, joint in enumerate([pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ] * 2):
        placement = pin.SE3(
            Rotation.random(random_state=seed + k).as_matrix(), rng.normal(0, 0.2, 3)
        )
        parent = model.addJoint(parent, joint(), placement, f"j{k}")
    tool = pin.SE3(Rotation.random(random_state=seed + 99).as_matrix(), rng.normal(0, 0.1, 3))
    frame = model.addFrame(pin.Frame("tool", parent, 0, tool, pin.FrameType.OP_FRAME))
    return model, frame


def test_compiled_kinematics_follow_the_chain_they_are_given(arm: BaxterLeftArm) -> None:
    # Any chain of x/y/z revolute joints, then Baxter's again: nothing of one model is
    # frozen into the compiled function.
    rng = np.random.default_rng(25)
    for seed in range(3):
        model, frame = _random_chain_model(seed)
        data = model.createData()
        chain = serial_chain(model, frame)
        assert chain.axes.tolist() == [0, 1, 2, 0, 1, 2]
        for _ in range(50):
            q = rng.uniform(-math.pi, math.pi, model.nq)
            T, J = _compiled_kinematics(q, chain, joints=model.nv)
            pin.computeJointJacobians(model, data, q)
            T_pin = pin.updateFramePlacement(model, data, frame).homogeneous
            J_pin = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            assert_arrays_close(T, T_pin, atol=KINEMATICS_ATOL)
            assert_arrays_close(J, J_pin, atol=KINEMATICS_ATOL)
    T, J = _compiled_kinematics(START_CONFIGURATION, arm.chain)
    assert_arrays_close(T, arm.fk(START_CONFIGURATION), atol=KINEMATICS_ATOL)


def _screw_goal(arm: BaxterLeftArm, q: np.ndarray) -> np.ndarray:
    """A goal 8 cm away and turned 0.3 rad from the tool pose at ``q``."""
    T0 = arm.fk(q)
    return T0 @ pin.exp6(np.array([0.05, -0.04, 0.05, 0.2, -0.1, 0.2])).homogeneous


def test_screw_twist_matches_pinocchio_s_log6(arm: BaxterLeftArm) -> None:
    rng = np.random.default_rng(27)
    xi = np.empty(6)
    # segment-sized screws, tiny ones (the series) and turns up to ~3 rad
    scales = [(0.05, 0.3)] * 300 + [(1e-7, 1e-7)] * 50 + [(0.2, 1.8)] * 100
    for position_m, angle_rad in scales:
        T_a = arm.fk(rng.uniform(arm.lower, arm.upper))
        twist = np.r_[rng.normal(0, position_m, 3), rng.normal(0, angle_rad, 3)]
        T_b = T_a @ pin.exp6(twist).homogeneous
        rr.screw_twist_into(xi, T_a, T_b)
        expected = pin.log6(pin.SE3(T_a).actInv(pin.SE3(T_b))).vector
        assert_arrays_close(xi, expected, atol=1e-14, err_msg=f"twist {twist}")


def test_the_compiled_norm_is_python_s(arm: BaxterLeftArm) -> None:
    # A segment's nominal steps come from math.dist and math.hypot in the Python set-up
    # this replaced; CPython 3.10–3.11's algorithm is ported, later ones round a rare last
    # bit otherwise.
    rng = np.random.default_rng(28)
    exact = sys.version_info < (3, 12)
    for scale in (1e-300, 1e-9, 1e-3, 0.3, 1.0, 1e3):
        for v in rng.normal(0, scale, (300, 3)):
            expected = math.hypot(*v.tolist())
            got = rr._norm3(*v.tolist())
            assert got == expected if exact else abs(got - expected) <= np.spacing(expected)
    assert rr._norm3(0.0, 0.0, 0.0) == 0.0


def _screw_step_by_step(
    arm: BaxterLeftArm, tracker: _Tracker, q: np.ndarray, T_goal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int]:
    """One screw as the Python loop before the compiled one: pinocchio's kinematics and
    log6, Python's norms, :func:`track_iteration` per step; its rows and last code."""
    opt = tracker.opt
    ctx = rr.new_context(tracker.limits, tracker.params)
    T, J = arm.fk_matrix_and_jacobian(q)
    xi = pin.log6(pin.SE3(T).actInv(pin.SE3(T_goal))).vector
    length_m = math.dist(T_goal[:3, 3].tolist(), T[:3, 3].tolist())
    steps = max(length_m / opt.step_m, math.hypot(*xi[3:].tolist()) / opt.step_rad, 1.0)
    rr.start_screw(ctx, T, T_goal, xi, 1.0 / steps)
    rows_q, rows_T = [q], [T]
    for _ in range(int(opt.iterations_per_step * steps) + 10 * opt.stall_iterations):
        q_next = np.empty(7)
        code = rr.track_iteration(q, T, J, ctx, q_next)
        if code != rr.CONTINUE:
            break
        q = q_next
        T, J = arm.fk_matrix_and_jacobian(q)
        rows_q.append(q)
        rows_T.append(T)
    return np.array(rows_q), np.array(rows_T), code


def test_the_compiled_screws_equal_the_step_by_step_loop(
    arm: BaxterLeftArm, tracker: _Tracker
) -> None:
    q0 = START_CONFIGURATION.copy()
    T_goal = _screw_goal(arm, q0)
    Q, Ts, info = tracker.screws(q0, T_goal[None])
    assert info[0, rrc.I_CODE] == rr.CONVERGED and len(Q) > 4
    Q_ref, T_ref, code = _screw_step_by_step(arm, tracker, q0, T_goal)
    assert code == rr.CONVERGED
    assert info[0, rrc.I_STEPS] == len(Q) - 1 == len(Q_ref) - 1
    assert_arrays_close(Q, Q_ref, atol=KINEMATICS_ATOL)
    assert_arrays_close(Ts, T_ref, atol=KINEMATICS_ATOL)


def test_a_plan_longer_than_the_row_buffers_is_the_same_plan(
    arm: BaxterLeftArm, monkeypatch: pytest.MonkeyPatch
) -> None:
    q0 = START_CONFIGURATION.copy()
    goals = np.stack([_screw_goal(arm, q0), arm.fk(q0)])  # there and back
    roomy = _Tracker(arm, MotionOptions()).screws(q0, goals)
    # the thread's buffers too few rows for any segment's budget
    monkeypatch.setattr(_rows, "q", np.empty((2, 7)))
    monkeypatch.setattr(_rows, "T", np.empty((2, 4, 4)))
    Q, Ts, info = _Tracker(arm, MotionOptions()).screws(q0, goals)
    assert len(_rows.q) == len(_rows.T) > 2  # grown
    assert list(info[:, rrc.I_CODE]) == [rr.CONVERGED] * 2
    for a, b in zip((Q, Ts, info), roomy, strict=True):
        assert_arrays_close(a, b, atol=0.0)


def test_the_compiled_ik_loop_equals_the_step_by_step_loop(
    arm: BaxterLeftArm, tracker: _Tracker
) -> None:
    rng = np.random.default_rng(26)
    T_goal = _screw_goal(arm, START_CONFIGURATION)
    for _ in range(5):
        q0 = rng.uniform(tracker.lo, tracker.hi)
        before = tracker.iterations
        q_end = tracker.solve_ik(q0, T_goal, 320)
        ctx = rr.new_context(tracker.limits, tracker.params)
        rr.start_ik(ctx, T_goal)
        q, steps = q0, 0
        for _ in range(320):
            T, J = arm.fk_matrix_and_jacobian(q)
            q_next = np.empty(7)
            if rr.ik_iteration(q, T, J, ctx, _IK_STALL_STEPS, q_next) != rr.CONTINUE:
                break
            q, steps = q_next, steps + 1
        assert tracker.iterations - before == steps
        assert_arrays_close(q_end, q, atol=KINEMATICS_ATOL)


def test_the_multistart_ik_equals_one_solve_per_start_and_pinocchios_fk(
    arm: BaxterLeftArm, tracker: _Tracker
) -> None:
    rng = np.random.default_rng(27)
    T_goal = _screw_goal(arm, START_CONFIGURATION)
    starts = rng.uniform(tracker.lo, tracker.hi, (8, 7))
    before = tracker.iterations
    Q, P = tracker.solve_ik_from(starts, T_goal, 320)
    together = tracker.iterations - before
    one_by_one = [tracker.solve_ik(q0, T_goal, 320) for q0 in starts]
    assert tracker.iterations - before == 2 * together > 0
    assert_arrays_close(Q, np.array(one_by_one), atol=0.0)
    assert_arrays_close(P, arm.fk_batch(Q)[:, :3, 3], atol=KINEMATICS_ATOL)


def test_the_compiled_upright_move_keeps_the_tilt_and_reaches_the_goal(
    arm: BaxterLeftArm, tracker: _Tracker
) -> None:
    q0 = START_CONFIGURATION.copy()
    q_goal = q0 + np.array([0.15, -0.1, 0.1, 0.1, -0.15, 0.1, 0.2])
    reached, Q, Ts = tracker.upright_move(q0, q_goal)
    assert reached
    assert np.max(np.abs(Q[-1] - q_goal)) < 0.01
    # Every row's pose is the arm's at its joints, and each row but the last (judged by the
    # next step, at the next blend) holds the blended up direction within the 5° cone.
    up0, up1 = arm.fk(q0)[:3, :3].T[:, 2], arm.fk(q_goal)[:3, :3].T[:, 2]
    ramp = math.ceil(np.max(np.abs(q_goal - q0)) / 0.01)
    for i, (q, T) in enumerate(zip(Q, Ts, strict=True)):
        assert_arrays_close(T, arm.fk(q), atol=KINEMATICS_ATOL)
        if i + 1 < len(Q):
            s = min(1.0, (i + 1) / ramp)
            up = (1 - s) * up0 + s * up1
            up_world = T[:3, :3] @ (up / np.linalg.norm(up))
            assert math.degrees(math.acos(min(1.0, up_world[2]))) <= 5.0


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


@pytest.fixture
def kernels_restored() -> Iterator[None]:
    """The compiled kernels again after a test that chose others (the session's default)."""
    yield
    rr.use_kernels("compiled")


def _plan_bytes(value: object) -> bytes:
    """Every field of a plan (arrays as their bytes) but its planning time, a wall time."""
    if isinstance(value, np.ndarray):
        return f"{value.dtype}{value.shape}".encode() + np.ascontiguousarray(value).tobytes()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return b"".join(
            f.name.encode() + _plan_bytes(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.name != "planning_time_s"
        )
    if isinstance(value, list | tuple):
        return b"[" + b",".join(_plan_bytes(v) for v in value) + b"]"
    return repr(value).encode()


def test_interpreted_kernels_plan_to_the_bit_as_the_compiled_ones(
    prepared1: PreparedDemonstration, kernels_restored: None
) -> None:
    """The kernels interpreted (no numba) and compiled give the same plans, bit for bit: a
    shipped demonstration's own instance, and one whose approach is re-routed (the IK starts
    of the re-routing run interpreted too)."""
    from plan_fixture import fixture_instances

    from planner.transfer import Method, plan_transfer

    instances = fixture_instances(0)  # demo1's in tests/data/plans_before.npz
    cases = [(instances[0], Method.CFRAME), (instances[2], Method.BASELINE)]  # the 2nd re-routed
    plans = {}
    for mode in ("compiled", "python"):
        rr.use_kernels(mode)
        assert rr.kernels_in_use() == mode
        plans[mode] = [plan_transfer(prepared1, inst, method) for inst, method in cases]
    assert plans["python"][1].report.rerouted
    for compiled, interpreted in zip(plans["compiled"], plans["python"], strict=True):
        assert _plan_bytes(interpreted) == _plan_bytes(compiled)


def test_auto_kernels_switch_to_compiled_once_over_their_budget(
    monkeypatch: pytest.MonkeyPatch, kernels_restored: None
) -> None:
    """``auto``: interpreted (the same values) until the budget of CPU time is used, then the
    compiled kernels for the rest of the process, the command's hook run once just before."""
    R = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    expected = rr.log3(R)
    monkeypatch.setattr(rr, "_mode", None)  # as in a new process, before any kernel call
    monkeypatch.setattr(rr, "_dispatchers", {})  # numba's not made yet
    monkeypatch.delenv(rr.KERNELS_ENV, raising=False)
    hooked: list[str] = []
    rr.prefer_kernels("auto", before_compiling=lambda: hooked.append(rr.kernels_in_use()))
    assert rr.kernels_in_use() == "auto" and not hasattr(rr.log3, "py_func")
    np.testing.assert_array_equal(rr.log3(R), expected)
    assert rr.kernels_in_use() == "auto" and hooked == []  # far under the budget
    monkeypatch.setattr(rr, "INTERPRETED_BUDGET_S", 0.0)
    np.testing.assert_array_equal(rr.log3(R), expected)
    assert rr.kernels_in_use() == "compiled" and hasattr(rr.log3, "py_func")
    np.testing.assert_array_equal(rr.log3(R), expected)
    rr.use_kernels("python")
    rr.use_kernels("compiled")
    assert hooked == ["auto"]


def test_the_environment_chooses_the_kernels_over_a_commands_preference(
    monkeypatch: pytest.MonkeyPatch, kernels_restored: None
) -> None:
    monkeypatch.setattr(rr, "_mode", None)  # as in a new process, before any kernel call
    monkeypatch.setenv(rr.KERNELS_ENV, "python")
    rr.prefer_kernels("auto")
    assert rr.kernels_in_use() == "python"
    rr.prefer_kernels("compiled")  # chosen already: kept
    assert rr.kernels_in_use() == "python"
    monkeypatch.setenv(rr.KERNELS_ENV, "numba")
    with pytest.raises(InvalidInputError, match="MOTION_TRANSFER_KERNELS must be one of"):
        rr.prefer_kernels("auto")
    with pytest.raises(InvalidInputError, match="kernel mode"):
        rr.use_kernels("fast")
