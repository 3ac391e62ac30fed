"""ScLERP + resolved-rate joint-space planning (REFERENCE §1 Step 2, Sarker et al. 2020).

Between consecutive goal poses the tool follows the constant screw
``T(τ) = T_a · exp(τ · log(T_a⁻¹ T_b))``. Each iteration advances the reference point along
that screw by a bounded step and moves the joints with a damped least-squares
pseudo-inverse of the LOCAL_WORLD_ALIGNED Jacobian towards it. The arm is redundant
(7 joints for a 6-D task): the null space pushes joints away from their limits, and a joint
that would still cross a limit is saturated and dropped from the solve for that step.

When joint limits stop the screws from the start (typically: the arm configuration the first
screw ends in has no room left in the wrist for the pour), the approach to the first goal is
re-routed: other inverse-kinematics solutions of the first goal pose are sampled, the ones
from which the remaining screws can be followed are kept, and the arm moves to the nearest of
them along a joint-space line while the held object keeps its tilt with respect to gravity
(yaw about the vertical and the tool position are free in that move). The screws are then
followed from there.

A re-routed approach must stay sane: its tool path may be at most
``reroute_detour_factor`` × the straight distance from the start to the first goal +
``reroute_detour_extra_m`` long (2 × + 0.2 m by default), and the caller's ``approach_check``
(which knows the containers and the table, see :func:`planner.checks.approach_clearance`)
must accept it. A candidate that fails either is rejected and the next one is tried.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import NamedTuple

import numpy as np
import pinocchio as pin

import planner.resolved_rate as rr
from planner.errors import InvalidInputError, JointLimitError, UnreachableError
from planner.robot import JOINT_LOWER, JOINT_NAMES, JOINT_UPPER, BaxterLeftArm
from planner.se3 import as_pose, as_poses

__all__ = [
    "ApproachCheck",
    "JointPath",
    "MotionOptions",
    "StopReason",
    "plan_through_poses",
    "solve_ik_multistart",
    "track_pose_sequence",
]


class StopReason(StrEnum):
    CONVERGED = "converged"
    JOINT_LIMIT = "joint_limit"
    ITERATION_LIMIT = "iteration_limit"
    NO_PROGRESS = "no_progress"


# Re-routing of the approach to the first goal pose (see the module docstring).
_REROUTE_CANDIDATES = 6  # IK solutions of the first goal pose tried as destinations, nearest first
_REROUTE_STEP_RAD = 0.01  # advance of the joint-space reference per iteration, largest joint
_REROUTE_PULL_GAIN = 0.5  # pull of the joints towards the reference
_REROUTE_PULL_MAX_RAD = 0.03  # cap on that pull per iteration
_REROUTE_SETTLE_ITERATIONS = 300  # after the reference has arrived
_REROUTE_REACH_RAD = 0.01  # the destination counts as reached this close
_REROUTE_MAX_TILT_RAD = math.radians(5.0)  # tilt allowed away from the held direction
_REROUTE_COS_TILT = math.cos(_REROUTE_MAX_TILT_RAD)
# Why a re-routed approach, given as its tool poses (N, 4, 4), is unacceptable; None if it is fine.
ApproachCheck = Callable[[np.ndarray], str | None]
_IK_STEPS = 320  # resolved-rate steps of one IK attempt …
_IK_STALL_STEPS = 10  # … given up after this many steps without the error shrinking by 2 %


@dataclass(frozen=True)
class MotionOptions:
    """Parameters of the resolved-rate tracker.

    Attributes:
        step_m: Largest advance of the reference point along the screw per iteration [m].
        step_rad: Largest rotation of the reference point per iteration [rad].
        gain: Fraction of the tracking error corrected per iteration (β of the paper).
        damping: Damped least-squares λ [m or rad].
        position_tol_m: Goal reached when the position error is below this [m].
        rotation_tol_rad: … and the rotation error below this [rad].
        lag_m: The reference waits while the tool lags behind it by more than this [m].
        limit_margin_rad: Joints are kept this far inside their limits [rad].
        nullspace_gain: Weight of the joint-limit avoidance in the null space.
        iterations_per_step: Budget of iterations per nominal step of the segment
            (the cap adapts to the segment length instead of being fixed).
        stall_iterations: Iterations without error reduction at the goal before giving up.
        nullspace_max_rad: Cap on the null-space joint motion per iteration [rad].
        nullspace_power: Exponent p of the limit potential Σ |(q − mid)/half|^p.
        reroute_attempts: Random IK starts tried for the first goal pose when the direct
            plan fails (0 turns re-routing off).
        reroute_detour_factor: A re-routed approach's tool path may be at most this many
            times the straight distance from the start to the first goal …
        reroute_detour_extra_m: … plus this [m].
        waypoint_position_tol_m: A goal pose before the last (a waypoint: it shapes the
            motion, the checks judge the result) that the tracker stops short of counts as
            reached within this [m] …
        waypoint_rotation_tol_rad: … and this [rad]. The last goal pose needs
            ``position_tol_m`` and ``rotation_tol_rad``.
    """

    step_m: float = 0.015
    step_rad: float = 0.06
    gain: float = 1.0
    damping: float = 0.02
    position_tol_m: float = 5e-4
    rotation_tol_rad: float = 3e-3
    lag_m: float = 0.003
    limit_margin_rad: float = 0.01
    nullspace_gain: float = 0.05
    nullspace_max_rad: float = 0.01
    nullspace_power: float = 4.0
    iterations_per_step: float = 4.0
    stall_iterations: int = 30
    reroute_attempts: int = 40
    reroute_detour_factor: float = 2.0
    reroute_detour_extra_m: float = 0.2
    # The guiding poses stand for the recording only to the segmenter's 15 mm / 0.3 rad;
    # 5 mm / 3° keeps a waypoint well inside that, and the final pose of the task exact.
    waypoint_position_tol_m: float = 0.005
    waypoint_rotation_tol_rad: float = math.radians(3.0)

    def detour_bound_m(self, direct_m: float) -> float:
        """Longest tool path allowed for a re-routed approach of straight length ``direct_m``
        [m]."""
        return self.reroute_detour_factor * direct_m + self.reroute_detour_extra_m

    def __post_init__(self) -> None:
        names = ("step_m", "step_rad", "gain", "position_tol_m", "rotation_tol_rad", "lag_m")
        waypoint = ("waypoint_position_tol_m", "waypoint_rotation_tol_rad")
        for name in (*names, "reroute_detour_factor", "reroute_detour_extra_m", *waypoint):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"motion option {name} must be > 0, got {value}")
        if self.reroute_attempts < 0:
            raise InvalidInputError(
                f"motion option reroute_attempts must be >= 0, got {self.reroute_attempts}"
            )


@dataclass(frozen=True)
class JointPath:
    """The planned path.

    Attributes:
        q: Joint rows (M, 7) [rad], first row the start configuration.
        T_world_gripper: Tool poses (M, 4, 4) along it.
        segment: For each row, the index of the goal pose it was heading to (M,).
        goals_reached: Number of goal poses reached (all of them when converged).
        status: Why planning stopped.
        message: Details for a person.
        iterations: Resolved-rate iterations used.
        goal_rows: Row at which each reached goal pose was reached.
        rerouted: The approach to the first goal pose was re-routed through another arm
            configuration (rows up to the first goal row are then a joint-space move that
            keeps the tool's tilt, not a screw).
        near_goals: Goal poses reached only within the waypoint tolerance
            (:attr:`MotionOptions.waypoint_position_tol_m`), not the tight one.
    """

    q: np.ndarray
    T_world_gripper: np.ndarray
    segment: np.ndarray
    goals_reached: int
    status: StopReason
    message: str
    iterations: int
    goal_rows: tuple[int, ...] = field(default=())
    rerouted: bool = False
    near_goals: tuple[int, ...] = field(default=())

    @property
    def converged(self) -> bool:
        return self.status is StopReason.CONVERGED

    def raise_for_status(self) -> JointPath:
        """Return the path if it converged, else raise the matching :class:`PlannerError`.

        Raises:
            JointLimitError: A joint limit blocked the motion.
            UnreachableError: Out of reach, singular, or out of iterations.
        """
        if self.converged:
            return self
        if self.status is StopReason.JOINT_LIMIT:
            raise JointLimitError.at_limits(
                self.message, self.q[-1], JOINT_NAMES, JOINT_LOWER, JOINT_UPPER, self
            )
        raise UnreachableError(self.message, self)


def _pose_error(T_ref: np.ndarray, T: np.ndarray) -> np.ndarray:
    """World-aligned error (position, rotation vector) (6,) from the tool pose ``T`` (4, 4)
    to the reference ``T_ref`` (4, 4)."""
    e = np.empty(6)
    e[:3] = T_ref[:3, 3] - T[:3, 3]
    e[3:] = pin.log3(T_ref[:3, :3] @ T[:3, :3].T)
    return e


class _Constants(NamedTuple):
    """What a tracker derives from the arm and the options (shared, never written)."""

    lo: np.ndarray
    hi: np.ndarray
    mid: np.ndarray
    half: np.ndarray
    limits: np.ndarray
    params: np.ndarray
    ctx: np.ndarray  # a fresh context, copied by each tracker


@functools.lru_cache(maxsize=16)
def _constants(arm: BaxterLeftArm, options: MotionOptions) -> _Constants:
    margin = options.limit_margin_rad
    lo, hi = arm.lower + margin, arm.upper - margin
    mid, half = 0.5 * (arm.lower + arm.upper), 0.5 * (arm.upper - arm.lower)
    limits = rr.limits_table(lo, hi, mid, half)
    params = rr.parameters(
        damping=options.damping,
        gain=options.gain,
        nullspace_gain=options.nullspace_gain,
        nullspace_power=options.nullspace_power,
        nullspace_max_rad=options.nullspace_max_rad,
        lag_m=options.lag_m,
        stall_iterations=options.stall_iterations,
        position_tol_m=options.position_tol_m,
        rotation_tol_rad=options.rotation_tol_rad,
        step_m=options.step_m,
        step_rad=options.step_rad,
        iterations_per_step=options.iterations_per_step,
        waypoint_position_tol_m=options.waypoint_position_tol_m,
        waypoint_rotation_tol_rad=options.waypoint_rotation_tol_rad,
    )
    return _Constants(lo, hi, mid, half, limits, params, rr.new_context(limits, params))


class _RowBuffers(threading.local):
    """Scratch rows of :meth:`_Tracker.screws`, one pair per thread and shared by its
    trackers (the rows kept are copied out before the next run), so that a plan neither
    allocates nor faults in fresh pages (~10 µs a tracker)."""

    ROWS = 1024  # rows at first; doubled (at least) when a plan needs more

    def __init__(self) -> None:
        # The kernel writes the start row before any check of room: never empty.
        self.q, self.T = np.empty((self.ROWS, 7)), np.empty((self.ROWS, 4, 4))

    def grow(self, need: int) -> None:
        """Room for at least ``need`` rows (and twice the rows there were)."""
        need = max(2 * len(self.q), need)
        self.q, self.T = np.empty((need, 7)), np.empty((need, 4, 4))


_rows = _RowBuffers()


class _Tracker:
    """The inner resolved-rate loop, one instance per planning call.

    Each loop (the screws through the goal poses, an IK solve, the upright move) is one
    compiled call of :mod:`planner.resolved_rate`, its kinematics included (from the arm's
    :attr:`~planner.robot.BaxterLeftArm.chain`).
    """

    def __init__(self, arm: BaxterLeftArm, options: MotionOptions) -> None:
        self.arm = arm
        self.opt = options
        c = _constants(arm, options)
        self.lo, self.hi, self.mid, self.half = c.lo, c.hi, c.mid, c.half
        self.damp2 = options.damping**2
        self.limits, self.params = c.limits, c.params
        self.ctx = c.ctx.copy()
        self.iterations = 0

    def limit_gradient(self, q: np.ndarray) -> np.ndarray:
        """Gradient of the joint-limit potential Σ |(q − mid)/half|^p, bounded in size."""
        return rr.limit_gradient(q, self.limits, self.params)

    def step(
        self, q: np.ndarray, J: np.ndarray, e: np.ndarray, grad: np.ndarray | None = None
    ) -> tuple[np.ndarray, bool]:
        """One damped least-squares step with null-space descent and saturation.

        ``J`` (m, 7) and ``e`` (m,) are the task rows (the full 6-D pose or fewer); ``grad``
        is the null-space cost gradient, the joint-limit potential's by default. Returns the
        new joints and whether some joint had to be saturated.
        """
        if grad is None:
            grad = rr.limit_gradient(q, self.limits, self.params)
        return rr.dls_step(q, J, e, grad, self.limits, self.params)  # type: ignore[no-any-return]

    def screws(self, q: np.ndarray, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Follow the screws through ``goals`` (K, 4, 4) from ``q`` (7,)
        (:func:`planner.resolved_rate.track_screws`): the path's joints (M, 7) and tool
        poses (M, 4, 4), row 0 the start, and the record of each segment run (k ≤ K,
        SEGMENT_INFO): the kernel stops after the first goal pose not reached."""
        rows, info = self._run_screws(q, goals)
        return _rows.q[:rows].copy(), _rows.T[:rows].copy(), info

    def screws_reach(self, q: np.ndarray, goals: np.ndarray) -> bool:
        """Whether the screws through ``goals`` (K, 4, 4) from ``q`` (7,) reach every goal
        pose, as :func:`_plan_screws` would find (the rows are not kept)."""
        return _reached_all(self._run_screws(q, goals)[1])

    def _run_screws(self, q: np.ndarray, goals: np.ndarray) -> tuple[int, np.ndarray]:
        """:meth:`screws` into the thread's row buffers (:data:`_rows`): the rows written, the
        records."""
        chain = self.arm.chain
        goals = np.ascontiguousarray(goals)
        if not len(goals):
            raise InvalidInputError("no goal pose to plan through")
        info = np.zeros((len(goals), rr.SEGMENT_INFO))
        buffers = _rows
        while True:
            run, rows = rr.track_screws(
                q, goals, chain.placements, chain.axes, self.ctx, buffers.q, buffers.T, info
            )
            if info[run - 1, rr.I_CODE] != rr.NO_ROOM:
                break
            # Rare: start again with room for the segment's budget (a run from the start
            # repeats itself: every segment resets the context's state).
            buffers.grow(rows + int(info[run - 1, rr.I_BUDGET]))
        self.iterations += rows - 1
        return rows, info[:run]

    def stop_reason(self, code: int, budget: int) -> tuple[StopReason, str]:
        """Why the last segment of :meth:`screws` stopped with ``code`` (not CONVERGED) and
        the words for it, from the context's state."""
        if code == rr.CONTINUE:
            return StopReason.ITERATION_LIMIT, f"no convergence within {budget} iterations"
        state = rr.state_of(self.ctx)
        saturated = bool(state[rr.SATURATED])
        reason = StopReason.JOINT_LIMIT if saturated else StopReason.NO_PROGRESS
        limits_note = " with joints at their limits" if saturated else ""
        if code == rr.LAG_STALL:
            off_mm = math.sqrt(state[rr.LAG]) * 1000
            return reason, (
                f"cannot follow the screw {off_mm:.1f} mm off it, "
                f"{100 * state[rr.TAU]:.0f}% of the way{limits_note}"
            )
        where = f"{state[rr.POS_ERR] * 1000:.1f} mm / {math.degrees(state[rr.ROT_ERR]):.1f}°"
        return reason, f"stuck {where} from the goal{limits_note}"

    def solve_ik(self, q: np.ndarray, T_goal: np.ndarray, steps: int) -> np.ndarray:
        """Resolved-rate steps from ``q`` towards the fixed pose ``T_goal``; the last joints.

        Stops early at convergence or when the error has not shrunk for
        :data:`_IK_STALL_STEPS` steps (a start stuck against the limits).
        """
        rr.start_ik(self.ctx, T_goal)
        chain = self.arm.chain
        q_out = np.empty(7)
        self.iterations += rr.ik_solve(
            q, chain.placements, chain.axes, self.ctx, steps, _IK_STALL_STEPS, q_out
        )
        return q_out

    def solve_ik_from(
        self, starts: np.ndarray, T_goal: np.ndarray, steps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`solve_ik` from each row of ``starts`` (A, 7) in one compiled call: the last
        joints (A, 7) and the tool position there (A, 3) [m], pinocchio's FK to the bit."""
        Q, P = np.empty((len(starts), 7)), np.empty((len(starts), 3))
        chain = self.arm.chain
        self.iterations += rr.ik_starts(
            starts, T_goal, chain.placements, chain.axes, self.ctx, steps, _IK_STALL_STEPS, Q, P
        )
        return Q, P

    def upright_move(
        self, q: np.ndarray, q_goal: np.ndarray, T_from: np.ndarray | None = None
    ) -> tuple[bool, np.ndarray, np.ndarray]:
        """Move the joints to ``q_goal`` keeping the tool's tilt with respect to gravity.

        The joints are pulled (in the task's null space) towards a reference that advances
        along the joint-space line to ``q_goal`` (inside the limits, so the limit potential
        is left out; saturation still applies); the task is the two components of the
        tool's rotation that tilt it, so yaw about the vertical and position are free. The
        tool-frame direction held vertical blends from the start's to the goal's. Returns
        whether ``q_goal`` was reached without the tilt leaving the blend by more than
        :data:`_REROUTE_MAX_TILT_RAD`, and the rows after ``q`` (joints (n, 7), tool poses
        (n, 4, 4)). ``T_from``: the tool pose at ``q`` (4, 4), if the caller has it.
        """
        arm = self.arm
        q_from = q
        T_from = arm.fk(q_from) if T_from is None else T_from
        up0 = T_from[:3, :3].T[:, 2]  # world +Z in tool coordinates, start …
        up1 = arm.fk(q_goal)[:3, :3].T[:, 2]  # … and goal
        span = float(np.max(np.abs(q_goal - q_from)))
        ramp = max(1, math.ceil(span / _REROUTE_STEP_RAD))
        constants = (_REROUTE_PULL_GAIN, _REROUTE_PULL_MAX_RAD, _REROUTE_REACH_RAD)
        ctx = self.ctx
        rr.start_upright(ctx, q_from, q_goal, up0, up1, (*constants, _REROUTE_COS_TILT))
        rows = ramp + _REROUTE_SETTLE_ITERATIONS
        out_q, out_T = np.empty((rows, 7)), np.empty((rows, 4, 4))
        chain = arm.chain
        code, done = rr.upright_run(q, chain.placements, chain.axes, ctx, ramp, out_q, out_T)
        self.iterations += done
        return code == rr.CONVERGED, out_q[:done], out_T[:done]


def plan_through_poses(
    arm: BaxterLeftArm,
    q_start: np.ndarray,
    goals_T_world_gripper: np.ndarray,
    options: MotionOptions | None = None,
    approach_check: ApproachCheck | None = None,
) -> JointPath:
    """Plan a joint path from ``q_start`` (7,) through the goal tool poses (K, 4, 4).

    ``approach_check`` vets a re-routed approach (its tool poses) beyond the detour bound of
    ``options``; ``None`` checks the bound only. Never raises for a kinematic failure: the
    returned path says how far it got and why it stopped. Raises :class:`InvalidInputError`
    for malformed inputs.
    """
    opt = options or MotionOptions()
    q = arm.check_q(q_start)
    if not arm.within_limits(q, tol=1e-6):
        raise InvalidInputError("start configuration is outside the joint limits")
    goals = as_poses(goals_T_world_gripper, "goal pose")
    tracker = _Tracker(arm, opt)
    q = np.minimum(np.maximum(q, tracker.lo), tracker.hi)  # np.clip, without its overhead
    direct = _plan_screws(tracker, q, goals)
    # Only a limit (or the iteration cap) is worth re-routing around: over 300 uniform
    # placements of both shipped demonstrations, re-routing rescued 17 of 31 misses at joint
    # limits and none of 86 where the tool could not follow with every joint free.
    if direct.converged or direct.status is StopReason.NO_PROGRESS or opt.reroute_attempts == 0:
        return direct
    rerouted, rejected = _reroute(tracker, q, goals, approach_check)
    if rerouted is None:
        n = len(rejected)
        why = (
            f" ({n} re-routed approach{'es' if n > 1 else ''} rejected: {rejected[0]})" if n else ""
        )
        return replace(direct, message=f"{direct.message}; no other arm configuration helped{why}")
    return rerouted


def _approach_refusal(
    opt: MotionOptions, T_world_gripper: np.ndarray, check: ApproachCheck | None
) -> str | None:
    """Why a re-routed approach (tool poses (N, 4, 4)) is rejected, or ``None``."""
    P = T_world_gripper[:, :3, 3]
    length_m = float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)))
    bound_m = opt.detour_bound_m(float(np.linalg.norm(P[-1] - P[0])))
    if length_m > bound_m:
        return f"tool path {length_m:.2f} m longer than the bound {bound_m:.2f} m"
    return check(T_world_gripper) if check is not None else None


def _reroute(
    tracker: _Tracker, q_start: np.ndarray, goals: np.ndarray, check: ApproachCheck | None
) -> tuple[JointPath | None, list[str]]:
    """Reach the first goal in another arm configuration, then follow the screws from there.

    Deterministic: the IK starts come from a fixed seed. Returns the path, or ``None`` when
    no sampled IK solution of the first goal both admits the remaining screws and can be
    reached by an approach that passes :func:`_approach_refusal`; and the reasons of the
    approaches rejected on the way.
    """
    arm, opt = tracker.arm, tracker.opt
    destinations = _destinations(tracker, goals)
    destinations.sort(key=lambda d: float(np.max(np.abs(d - q_start))))
    rejected: list[str] = []
    tried = 0  # candidates whose approach was not rejected (those do not use up the budget)
    T_start = arm.fk(q_start)  # the tool at the start, for every destination's move
    for q_goal in destinations:
        if tried >= _REROUTE_CANDIDATES:
            break
        tried += 1
        moved, Q, Ts = tracker.upright_move(q_start, q_goal, T_start)
        if not moved:
            continue
        rest = _plan_screws(tracker, Q[-1], goals)
        if not rest.converged:
            continue
        # The approach's rows but its last (the screws' first row), from the start on.
        Q_approach = np.concatenate([q_start[None], Q[:-1]])
        T_approach = np.concatenate([T_start[None], Ts[:-1]])
        approach = len(Q_approach)
        # The approach as it will be driven: up to the first goal pose, screw included.
        first = rest.goal_rows[0]
        refusal = _approach_refusal(
            opt, np.concatenate([T_approach, rest.T_world_gripper[: first + 1]]), check
        )
        if refusal is not None:
            rejected.append(refusal)
            tried -= 1
            continue
        return JointPath(
            q=np.concatenate([Q_approach, rest.q]),
            T_world_gripper=np.concatenate([T_approach, rest.T_world_gripper]),
            segment=np.concatenate([np.zeros(approach, dtype=int), rest.segment]),
            goals_reached=rest.goals_reached,
            status=rest.status,
            message=(
                "reached every goal pose after re-routing the approach to the first one "
                "through another arm configuration"
            ),
            iterations=tracker.iterations,
            goal_rows=tuple(r + approach for r in rest.goal_rows),
            rerouted=True,
            near_goals=rest.near_goals,
        ), rejected
    return None, rejected


@functools.lru_cache(maxsize=16)
def _ik_starts(arm: BaxterLeftArm, options: MotionOptions) -> np.ndarray:
    """The re-route's IK starts (reroute_attempts, 7): uniform in the margin-shrunk limits,
    from a fixed seed, so the same for every plan (drawn once; never written)."""
    c = _constants(arm, options)
    rng = np.random.default_rng(0)
    starts = [rng.uniform(c.lo, c.hi) for _ in range(options.reroute_attempts)]
    return np.array(starts).reshape(-1, 7)


def _destinations(tracker: _Tracker, goals: np.ndarray) -> list[np.ndarray]:
    """IK solutions (7,) of the first goal pose from :func:`_ik_starts` that reach it within
    ``position_tol_m``, each 0.05 rad (largest joint) from those before it, from which the
    remaining screws reach every goal pose; in the order of their starts."""
    opt = tracker.opt
    T_first = np.ascontiguousarray(goals[0])
    Q, P = tracker.solve_ik_from(_ik_starts(tracker.arm, opt), T_first, _IK_STEPS)
    # The test as np.linalg.norm(fk(q)[:3, 3] − p) < tol, which sums in BLAS's order: the
    # vectorised norm decides every row but those within a hair of the tolerance.
    off = P - T_first[:3, 3]
    norm = np.sqrt(np.sum(off * off, axis=1))
    tol = opt.position_tol_m
    destinations: list[np.ndarray] = []
    for i in np.flatnonzero(norm < tol + 1e-12).tolist():
        if abs(norm[i] - tol) <= 1e-12 and not np.linalg.norm(off[i]) < tol:
            continue
        q = Q[i]
        if any(np.max(np.abs(q - d)) < 0.05 for d in destinations):
            continue
        if len(goals) > 1 and not tracker.screws_reach(q, goals[1:]):
            continue
        destinations.append(q)
    return destinations


def _reached_all(info: np.ndarray) -> bool:
    """Whether the segment records of :meth:`_Tracker.screws` (k, SEGMENT_INFO) reached
    every goal pose: the last one run converged or stopped within the waypoint tolerance."""
    return bool(info[-1, rr.I_CODE] == rr.CONVERGED or info[-1, rr.I_NEAR])


def _plan_screws(tracker: _Tracker, q: np.ndarray, goals: np.ndarray) -> JointPath:
    """Follow the screws through ``goals`` from ``q``."""
    Q, Ts, info = tracker.screws(q, goals)
    steps = info[:, rr.I_STEPS].astype(np.int64)
    ends = np.cumsum(steps)  # each segment's last row
    last = len(info) - 1
    code = int(info[last, rr.I_CODE])
    failed = not _reached_all(info)
    reached = last if failed else len(info)
    near_goals = np.flatnonzero(info[:reached, rr.I_NEAR]).tolist()
    if failed:
        status, why = tracker.stop_reason(code, int(info[last, rr.I_BUDGET]))
        message = f"goal pose {last}: {why}"
    else:
        status, message = StopReason.CONVERGED, "reached every goal pose"
        if near_goals:
            near = ", ".join(
                f"{k} at {info[k, rr.I_OFF_M] * 1000:.1f} mm / "
                f"{math.degrees(info[k, rr.I_OFF_RAD]):.1f}°"
                for k in near_goals
            )
            message += f" (waypoint tolerance: goal pose {near})"
    return JointPath(
        q=Q,
        T_world_gripper=Ts,
        segment=np.concatenate([[0], np.repeat(np.arange(len(info)), steps)]),
        goals_reached=reached,
        status=status,
        message=message,
        iterations=tracker.iterations,
        goal_rows=tuple(ends[:reached].tolist()),
        near_goals=tuple(near_goals),
    )


def track_pose_sequence(
    arm: BaxterLeftArm,
    q_start: np.ndarray,
    T_world_gripper: np.ndarray,
    options: MotionOptions | None = None,
    iterations: int = 4,
) -> tuple[np.ndarray, np.ndarray]:
    """Follow a dense pose sequence (N, 4, 4) with a few resolved-rate steps per pose.

    Used to turn a densely sampled tool trajectory into joints (inverse kinematics along a
    path). Returns the joint rows (N, 7) [rad] and the residual position error per row [m].
    """
    opt = options or MotionOptions()
    tracker = _Tracker(arm, opt)
    q = np.clip(arm.check_q(q_start), tracker.lo, tracker.hi)
    Q = np.empty((len(T_world_gripper), 7))
    residual = np.empty(len(T_world_gripper))
    for i, T in enumerate(T_world_gripper):
        for _ in range(iterations):
            T_now, J = arm.fk_matrix_and_jacobian(q)
            e = _pose_error(T, T_now)
            if e[:3] @ e[:3] < 1e-10 and e[3:] @ e[3:] < 1e-8:
                break
            q, _ = tracker.step(q, J, e)
        Q[i] = q
        residual[i] = float(np.linalg.norm(T[:3, 3] - arm.fk(q)[:3, 3]))
    return Q, residual


def solve_ik_multistart(
    arm: BaxterLeftArm,
    T_world_gripper: np.ndarray,
    rng: np.random.Generator,
    attempts: int = 40,
    steps: int = _IK_STEPS,
    position_tol_m: float = 5e-4,
) -> np.ndarray | None:
    """An in-limit joint vector (7,) that puts the tool at a pose (4, 4), or ``None``.

    Runs resolved-rate steps towards the fixed pose from ``attempts`` random starts drawn
    from ``rng``; ``None`` means no start got within ``position_tol_m``, which is how the
    benchmarks and tests class a pose as out of the arm's reach.
    """
    T = as_pose(T_world_gripper, "IK target pose")
    tracker = _Tracker(arm, MotionOptions())
    for _ in range(attempts):
        q = tracker.solve_ik(rng.uniform(tracker.lo, tracker.hi), T, steps)
        if np.linalg.norm(arm.fk(q)[:3, 3] - T[:3, 3]) < position_tol_m:
            return q
    return None
