"""The context array of the resolved-rate kernels (:mod:`planner.resolved_rate`): its slots
as ordered (name, size) tables, their offsets (plain ints, as numba needs them), the tracker
state's and the parameters' slots, the kernels' return codes, and how Python fills a context
before a screw, an IK solve or an upright move.

One float64 context array per tracker carries everything but the joints, the pose and the
Jacobian: a compiled call costs ~0.15 µs per array argument, more than the work it does. No
numba here: the tables are read by the kernels as globals when they are compiled.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "CONTEXT_LAYOUT",
    "CONTEXT_SIZE",
    "CONTINUE",
    "CONVERGED",
    "DLS_LAYOUT",
    "GOAL_STALL",
    "LAG_STALL",
    "NO_ROOM",
    "SEGMENT_INFO",
    "SOLVE_LAYOUT",
    "UPRIGHT_LAYOUT",
    "WORK_LAYOUT",
    "context_offsets",
    "limits_table",
    "new_context",
    "parameters",
    "start_ik",
    "start_screw",
    "start_upright",
    "state_of",
]

# Codes returned by track_iteration and ik_iteration (and per segment by track_screws).
CONTINUE = 0  # stepped; the new joints are returned
CONVERGED = 1  # the goal is reached
LAG_STALL = 2  # the tool cannot catch up with the reference
GOAL_STALL = 3  # the error at the goal stopped shrinking
NO_ROOM = 4  # track_screws: the row arrays cannot hold the segment's budget

# Columns of track_screws' per-segment record: its code, the steps it took, its budget of
# iterations, whether it counts as reached within the waypoint tolerance (0 or 1) and, for
# a segment stopped short, its position and rotation error at the end [m, rad].
I_CODE, I_STEPS, I_BUDGET, I_NEAR, I_OFF_M, I_OFF_RAD = range(6)
SEGMENT_INFO = 6

# Slots of the tracker state, read and written by the kernels.
TAU, BEST, STALL, BEST_LAG, LAG_STALL_COUNT, SATURATED, DTAU, LAG, POS_ERR, ROT_ERR = range(10)
STATE_SIZE = 10

# Slots of the parameter array.
P_DAMP2, P_GAIN, P_GRAD_SCALE, P_POWER, P_NULL_MAX, P_LAG2, P_STALL, P_POS_TOL, P_ROT_TOL = range(9)
# … and of a segment's set-up and end (track_screws): the nominal steps along the screw
# [m, rad], iterations per nominal step, the waypoint tolerances [m, rad].
P_STEP_M, P_STEP_RAD, P_PER_STEP, P_WAYPOINT_POS, P_WAYPOINT_ROT = range(9, 14)
PARAM_SIZE = 14


def context_offsets(layout: tuple[tuple[str, int], ...]) -> dict[str, int]:
    """Start offset of every slot of ``layout``, plus ``"end"`` (the array's size).

    Raises:
        ValueError: A name repeats or a size is not a positive integer.
    """
    offsets: dict[str, int] = {}
    start = 0
    for name, size in layout:
        if name in offsets or name == "end":
            raise ValueError(f"context slot {name!r} is named twice")
        if not isinstance(size, int) or size < 1:
            raise ValueError(f"context slot {name!r} has size {size!r}; need a positive int")
        offsets[name] = start
        start += size
    offsets["end"] = start
    return offsets


# The context's nested slots, innermost first; each table as (name, size) in order, its
# offsets derived by :func:`context_offsets` and checked at import (:func:`_check_layouts`).
# The damped least-squares solve's scratch: JJᵀ + λ²I, its Cholesky factor (6, 6 each) and
# the right-hand sides / solutions (6, 2).
SOLVE_LAYOUT: tuple[tuple[str, int], ...] = (("A", 36), ("L", 36), ("rhs", 12))
# One limited step's scratch (_dls_step): the solve's (also the reference's exp (4, 4) before
# the step), the gained task error (6), free-joint flags, the step, the flags of joints over
# a limit and the pinned joints' step (7 each).
DLS_LAYOUT: tuple[tuple[str, int], ...] = (
    ("solve", context_offsets(SOLVE_LAYOUT)["end"]),
    ("task_error", 6),
    ("free", 7),
    ("dq", 7),
    ("over", 7),
    ("pinned", 7),
)
# The kernels' scratch (no allocation per iteration): the task error e (6; the upright move
# uses 2), the null-space gradient or pull (7), then the step's.
WORK_LAYOUT: tuple[tuple[str, int], ...] = (
    ("error", 6),
    ("gradient", 7),
    ("step", context_offsets(DLS_LAYOUT)["end"]),
)
# Upright move: q_from, q_goal (7 each), up0, up1 (3 each), then its constants in the order
# start_upright takes them: pull gain, pull cap [rad], reach [rad], cos of the largest tilt.
UPRIGHT_LAYOUT: tuple[tuple[str, int], ...] = (
    ("q_from", 7),
    ("q_goal", 7),
    ("up0", 3),
    ("up1", 3),
    ("gain", 1),
    ("cap", 1),
    ("reach", 1),
    ("cos_max", 1),
)
_SOLVE = context_offsets(SOLVE_LAYOUT)
_DLS = context_offsets(DLS_LAYOUT)
_WORK = context_offsets(WORK_LAYOUT)
_UPRIGHT = context_offsets(UPRIGHT_LAYOUT)
# numba needs plain int globals: slices ``work[W_A:W_B]`` between neighbouring slots.
S_A, S_L, S_RHS, SOLVE_SIZE = _SOLVE["A"], _SOLVE["L"], _SOLVE["rhs"], _SOLVE["end"]
D_SOLVE, D_TASK_ERROR, D_FREE = _DLS["solve"], _DLS["task_error"], _DLS["free"]
D_DQ, D_OVER, D_PINNED, DLS_SIZE = _DLS["dq"], _DLS["over"], _DLS["pinned"], _DLS["end"]
W_ERROR, W_GRADIENT, W_STEP, WORK_SIZE = (
    _WORK["error"],
    _WORK["gradient"],
    _WORK["step"],
    _WORK["end"],
)
U_Q_FROM, U_Q_GOAL, U_UP0, U_UP1 = (
    _UPRIGHT["q_from"],
    _UPRIGHT["q_goal"],
    _UPRIGHT["up0"],
    _UPRIGHT["up1"],
)
U_GAIN, U_CAP, U_REACH, U_COS_MAX = (
    _UPRIGHT["gain"],
    _UPRIGHT["cap"],
    _UPRIGHT["reach"],
    _UPRIGHT["cos_max"],
)
UPRIGHT_SIZE = _UPRIGHT["end"]

# One float64 context array per tracker carries everything but the joints, the pose and the
# Jacobian: a compiled call costs ~0.15 µs per array argument, more than the work it does.
# Its slots, in order, as (name, size); the offsets below are derived from this table and
# checked at import, so a new slot is one line here.
CONTEXT_LAYOUT: tuple[tuple[str, int], ...] = (
    ("ref", 16),  # reference pose (4, 4), updated as the reference advances
    ("start", 16),  # start of the screw T_a (4, 4)
    ("goal", 16),  # goal pose (4, 4)
    ("xi", 6),  # screw twist (6,)
    ("state", STATE_SIZE),  # tracker state (TAU, BEST, …)
    ("limits", 4 * 7),  # rows lo, hi, mid, half (4, 7)
    ("params", PARAM_SIZE),  # parameters (P_DAMP2, P_GAIN, …)
    ("upright", UPRIGHT_SIZE),  # the upright move's goal and gains
    ("work", WORK_SIZE),  # scratch
)


_OFFSETS = context_offsets(CONTEXT_LAYOUT)
# The kernels slice ``ctx[C_A:C_B]`` between neighbouring slots; numba needs plain int globals.
C_REF = _OFFSETS["ref"]
C_START = _OFFSETS["start"]
C_GOAL = _OFFSETS["goal"]
C_XI = _OFFSETS["xi"]
C_STATE = _OFFSETS["state"]
C_LIMITS = _OFFSETS["limits"]
C_PARAMS = _OFFSETS["params"]
C_UPRIGHT = _OFFSETS["upright"]
C_WORK = _OFFSETS["work"]
CONTEXT_SIZE = _OFFSETS["end"]


def _check_layouts() -> None:
    """Each nested table fills its parent's slot exactly, and the slots the kernels index
    past a slot's start fit (checked at import: a slip fails here, not in a plan)."""
    nested = (
        ("ctx", CONTEXT_LAYOUT, "work", WORK_LAYOUT),
        ("ctx", CONTEXT_LAYOUT, "upright", UPRIGHT_LAYOUT),
        ("work", WORK_LAYOUT, "step", DLS_LAYOUT),
        ("step", DLS_LAYOUT, "solve", SOLVE_LAYOUT),
    )
    for parent, layout, slot, inner in nested:
        if dict(layout)[slot] != context_offsets(inner)["end"]:
            raise AssertionError(f"{parent}[{slot!r}] does not hold its table's slots")
    if SOLVE_SIZE < 16:
        raise AssertionError("the step's solve scratch must hold the reference's exp (4, 4)")
    if (U_CAP, U_REACH, U_COS_MAX) != (U_GAIN + 1, U_GAIN + 2, U_GAIN + 3):
        raise AssertionError("the upright constants must follow each other (start_upright)")


_check_layouts()


def parameters(
    *,
    damping: float,
    gain: float,
    nullspace_gain: float,
    nullspace_power: float,
    nullspace_max_rad: float,
    lag_m: float,
    stall_iterations: int,
    position_tol_m: float,
    rotation_tol_rad: float,
    step_m: float,
    step_rad: float,
    iterations_per_step: float,
    waypoint_position_tol_m: float,
    waypoint_rotation_tol_rad: float,
) -> np.ndarray:
    """The parameter array (PARAM_SIZE,) of the kernels, from the tracker's options (named as
    in :class:`planner.motion.MotionOptions`)."""
    params = np.empty(PARAM_SIZE)
    params[P_DAMP2] = damping**2
    params[P_GAIN] = gain
    params[P_GRAD_SCALE] = nullspace_power * nullspace_gain
    params[P_POWER] = nullspace_power - 1.0
    params[P_NULL_MAX] = nullspace_max_rad
    params[P_LAG2] = lag_m**2
    params[P_STALL] = float(stall_iterations)
    params[P_POS_TOL] = position_tol_m
    params[P_ROT_TOL] = rotation_tol_rad
    params[P_STEP_M] = step_m
    params[P_STEP_RAD] = step_rad
    params[P_PER_STEP] = iterations_per_step
    params[P_WAYPOINT_POS] = waypoint_position_tol_m
    params[P_WAYPOINT_ROT] = waypoint_rotation_tol_rad
    return params


def new_context(limits: np.ndarray, params: np.ndarray) -> np.ndarray:
    """A context array with the joint limits (4, 7) and parameters (PARAM_SIZE,) filled in."""
    ctx = np.zeros(CONTEXT_SIZE)
    ctx[C_LIMITS:C_PARAMS] = np.asarray(limits, dtype=float).ravel()
    ctx[C_PARAMS:C_UPRIGHT] = params
    return ctx


def start_screw(
    ctx: np.ndarray, T_a: np.ndarray, T_goal: np.ndarray, xi: np.ndarray, dtau: float
) -> None:
    """Reset ``ctx`` to follow ``T_a · exp(τ ξ)`` to ``T_goal`` by steps of ``dtau`` in τ
    (:func:`planner.resolved_rate.track_screws` does the same in its kernel)."""
    ctx[C_REF:C_START] = T_a.ravel()
    ctx[C_START:C_GOAL] = T_a.ravel()
    ctx[C_GOAL:C_XI] = np.asarray(T_goal, dtype=float).ravel()
    ctx[C_XI:C_STATE] = xi
    state = ctx[C_STATE:C_LIMITS]
    state[:] = 0.0
    state[BEST] = state[BEST_LAG] = math.inf
    state[DTAU] = dtau


def start_ik(ctx: np.ndarray, T_goal: np.ndarray) -> None:
    """Reset ``ctx`` for :func:`ik_iteration` towards the fixed pose ``T_goal``."""
    ctx[C_GOAL:C_XI] = np.asarray(T_goal, dtype=float).ravel()
    state = ctx[C_STATE:C_LIMITS]
    state[:] = 0.0
    state[BEST] = math.inf


def start_upright(
    ctx: np.ndarray,
    q_from: np.ndarray,
    q_goal: np.ndarray,
    up0: np.ndarray,
    up1: np.ndarray,
    constants: tuple[float, float, float, float],
) -> None:
    """Reset ``ctx`` for :func:`upright_iteration`: from ``q_from`` to ``q_goal`` (7,), the
    tool-frame up direction blending from ``up0`` to ``up1`` (3,); ``constants`` are the pull
    gain, the pull cap [rad], the reach [rad] and the cosine of the largest tilt."""
    u = ctx[C_UPRIGHT:C_WORK]
    u[U_Q_FROM:U_Q_GOAL], u[U_Q_GOAL:U_UP0] = q_from, q_goal
    u[U_UP0:U_UP1], u[U_UP1:U_GAIN] = up0, up1
    u[U_GAIN : U_COS_MAX + 1] = constants


def state_of(ctx: np.ndarray) -> np.ndarray:
    """The state slots of ``ctx`` (a view)."""
    return ctx[C_STATE:C_LIMITS]


def limits_table(lo: np.ndarray, hi: np.ndarray, mid: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Rows lo, hi, mid, half (4, 7) as the kernels take them."""
    return np.ascontiguousarray(np.stack([lo, hi, mid, half]), dtype=float)
