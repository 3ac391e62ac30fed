"""Compiled kernels of the resolved-rate loop of :mod:`planner.motion` (numba).

One resolved-rate iteration is ~40 small-array operations; from Python each costs 0.3–3 µs of
interpreter and numpy dispatch, 20–50× the work itself. The kernels here do a whole loop of
iterations in one compiled call (:func:`track_screws`, :func:`ik_solve`, :func:`ik_starts`,
:func:`upright_run`), the arm's kinematics included (:func:`fk_jacobian_into`, from the
constant arrays of :class:`planner.robot.SerialChain`, which the calls take as arguments).
Pinocchio stays the source of the model and of every other kinematics call; the compiled
kinematics repeat its operations in its order (so they agree with it to the last bit on
Baxter, tested). Everything else a kernel reads or writes is in one context array per
tracker, laid out by :mod:`planner.resolved_rate_context`.

numba cannot call pinocchio, so the maps the loop needs are written out here, each tested
against pinocchio's (``tests/test_resolved_rate.py``):

- ``log3(R)``: θ = arccos((tr R − 1)/2), ω = θ/(2 sin θ) · vee(R − Rᵀ), with the series
  θ/(2 sin θ) ≈ 1/2 + θ²/12 near 0 and the symmetric part of R near π;
- ``exp6(ξ)``, ξ = (v, ω): R = I + (sin θ/θ)[ω]× + ((1 − cos θ)/θ²)[ω]×²,
  p = (I + ((1 − cos θ)/θ²)[ω]× + ((θ − sin θ)/θ³)[ω]×²) v, θ = ‖ω‖ (series near 0);
- the forward kinematics ``oMᵢ = oMᵢ₋₁ · Pᵢ · Rot_axis(qᵢ)`` and the LOCAL_WORLD_ALIGNED
  Jacobian at the tool, column i = (ωᵢ × (p_tool − pᵢ), ωᵢ) with ωᵢ the joint's world axis;
- a segment's screw ``log6(T_a⁻¹ T_b)`` as pinocchio's, and its length and angle as CPython's
  ``math.dist``/``math.hypot`` (so that the compiled set-up of a segment matches the Python
  one it replaced to the bit: tested).

The damped least-squares solve uses a Cholesky factorisation of ``JJᵀ + λ²I`` (m ≤ 6 rows,
symmetric positive definite for λ > 0).

Functions are compiled on first use and cached on disk (numba ``cache=True``; the first call
in a fresh install compiles for a few seconds, later processes load the cache). numba itself
is imported then too, not with this module (~0.35 s CPU): a process that only reads prepared
results (a cached ``demo inspect``, the API's catalogue) never loads it.

The same functions also run interpreted, to the same bits (tested): ~40× slower per call, but
without numba's start (its import and the kernels' cache loads, ~0.75 s CPU), which is more
than a single ``plan`` request's kernels take interpreted. :func:`use_kernels` chooses
(``"compiled"``, the default; ``"python"``; ``"auto"``: interpreted until they have used
:data:`INTERPRETED_BUDGET_S` of CPU, then compiled for the rest of the process), and so does
the environment variable ``MOTION_TRANSFER_KERNELS`` (the same names), which wins over a
command's preference (:func:`prefer_kernels`: the ``plan`` command prefers ``"auto"``).
"""

from __future__ import annotations

import functools
import math
import os
import threading
import time
import types
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

# The context's tables and offsets, read by the kernels as globals; the public ones
# re-exported, so the tracker reaches the kernels and their context as ``rr.<name>``.
from planner.resolved_rate_context import (
    BEST,
    BEST_LAG,
    C_GOAL,
    C_LIMITS,
    C_PARAMS,
    C_REF,
    C_START,
    C_STATE,
    C_UPRIGHT,
    C_WORK,
    C_XI,
    CONTEXT_LAYOUT,
    CONTEXT_SIZE,
    CONTINUE,
    CONVERGED,
    D_DQ,
    D_FREE,
    D_OVER,
    D_PINNED,
    D_SOLVE,
    D_TASK_ERROR,
    DLS_LAYOUT,
    DLS_SIZE,
    DTAU,
    GOAL_STALL,
    I_BUDGET,
    I_CODE,
    I_NEAR,
    I_OFF_M,
    I_OFF_RAD,
    I_STEPS,
    LAG,
    LAG_STALL,
    LAG_STALL_COUNT,
    NO_ROOM,
    P_DAMP2,
    P_GAIN,
    P_GRAD_SCALE,
    P_LAG2,
    P_NULL_MAX,
    P_PER_STEP,
    P_POS_TOL,
    P_POWER,
    P_ROT_TOL,
    P_STALL,
    P_STEP_M,
    P_STEP_RAD,
    P_WAYPOINT_POS,
    P_WAYPOINT_ROT,
    POS_ERR,
    ROT_ERR,
    S_A,
    S_L,
    S_RHS,
    SATURATED,
    SEGMENT_INFO,
    SOLVE_LAYOUT,
    SOLVE_SIZE,
    STALL,
    TAU,
    U_CAP,
    U_COS_MAX,
    U_GAIN,
    U_Q_FROM,
    U_Q_GOAL,
    U_REACH,
    U_UP0,
    U_UP1,
    UPRIGHT_LAYOUT,
    W_ERROR,
    W_GRADIENT,
    W_STEP,
    WORK_LAYOUT,
    context_offsets,
    limits_table,
    new_context,
    parameters,
    start_ik,
    start_screw,
    start_upright,
    state_of,
)

__all__ = [
    "CONTEXT_DIGEST",
    "CONTEXT_LAYOUT",
    "CONTEXT_SIZE",
    "CONTINUE",
    "CONVERGED",
    "DLS_LAYOUT",
    "GOAL_STALL",
    "INTERPRETED_BUDGET_S",
    "KERNELS_ENV",
    "KERNEL_MODES",
    "LAG_STALL",
    "NO_ROOM",
    "SEGMENT_INFO",
    "SOLVE_LAYOUT",
    "UPRIGHT_LAYOUT",
    "WORK_LAYOUT",
    "context_digest",
    "context_offsets",
    "dls_step",
    "exp6",
    "fk_jacobian_into",
    "ik_iteration",
    "ik_solve",
    "ik_starts",
    "kernels_in_use",
    "limit_gradient",
    "limits_table",
    "log3",
    "new_context",
    "parameters",
    "prefer_kernels",
    "screw_twist_into",
    "start_ik",
    "start_screw",
    "start_upright",
    "state_of",
    "track_iteration",
    "track_screws",
    "upright_iteration",
    "upright_run",
    "use_kernels",
    "warm_up",
]


def context_digest() -> str:
    """SHA-256 (16 hex digits) of every constant of :mod:`planner.resolved_rate_context`
    (offsets, sizes, slot tables), which numba freezes into the kernels when it compiles them."""
    import hashlib

    import planner.resolved_rate_context as context

    constants = sorted(
        (name, value)
        for name, value in vars(context).items()
        if name.isupper() and isinstance(value, int | tuple)
    )
    return hashlib.sha256(repr(constants).encode()).hexdigest()[:16]


# numba's on-disk cache is keyed by this file, not by the context module whose constants the
# kernels freeze: a context change must change this file too, or the cache would serve
# kernels with the old offsets. So the digest of the context is written here and checked.
CONTEXT_DIGEST = "11d8e2210087b3bc"
if context_digest() != CONTEXT_DIGEST:
    raise AssertionError(
        f"planner/resolved_rate_context.py changed: set CONTEXT_DIGEST = {context_digest()!r} "
        "in planner/resolved_rate.py (so that numba compiles the kernels again)"
    )


_F = TypeVar("_F", bound=Callable[..., Any])
KERNELS_ENV = "MOTION_TRANSFER_KERNELS"
KERNEL_MODES = ("compiled", "python", "auto")
# CPU time [s] the interpreted kernels of ``auto`` may use before the compiled ones take over:
# about half of what numba's start costs a new process (its import and the kernels' cache
# loads, ~0.75 s), so a process that plans much more than one request pays at most that half
# more than with compiled kernels from the start.
INTERPRETED_BUDGET_S = 0.4
_PYTHON_KERNELS: dict[str, Callable[..., Any]] = {}  # name -> the function as written
_dispatchers: dict[str, Callable[..., Any]] = {}  # name -> numba's, once made
_interpreted: dict[str, Callable[..., Any]] = {}  # name -> a copy calling the others' copies
_compile_lock = threading.RLock()
_mode: str | None = None  # the mode chosen, None until the first kernel call
_installed = ""  # what this module's kernel names are bound to now: "compiled", "python", "auto"
_interpreted_s = 0.0  # thread CPU time spent in interpreted kernels under "auto" [s]
_before_compiling: Callable[[], None] | None = None  # run once, before numba is imported


def _kernel(fn: _F) -> _F:
    """Mark ``fn`` as a kernel: on the first call of any kernel, every one is replaced in this
    module's namespace by the kernels of the chosen mode (:func:`use_kernels`), so
    ``rr.<kernel>`` is the compiled function (or the interpreted one) from then on."""
    _PYTHON_KERNELS[fn.__name__] = fn

    @functools.wraps(fn)
    def first_call(*args: Any) -> Any:
        with _compile_lock:
            if _mode is None:
                use_kernels(_mode_from_environment() or "compiled")
        return globals()[fn.__name__](*args)

    return first_call  # type: ignore[return-value]


def _mode_from_environment() -> str | None:
    """``MOTION_TRANSFER_KERNELS`` if set (not empty).

    Raises:
        InvalidInputError: It is set to something but one of :data:`KERNEL_MODES`.
    """
    value = os.environ.get(KERNELS_ENV, "").strip().lower()
    if not value:
        return None
    if value not in KERNEL_MODES:
        from planner.errors import InvalidInputError

        modes = ", ".join(KERNEL_MODES)
        raise InvalidInputError(f"{KERNELS_ENV} must be one of {modes}, got {value!r}")
    return value


def use_kernels(mode: str) -> None:
    """Run the kernels ``"compiled"`` (numba, loaded from its on-disk cache or compiled; the
    default), ``"python"`` (interpreted: no numba import, ~30–50× slower per call) or
    ``"auto"`` (interpreted until they have used :data:`INTERPRETED_BUDGET_S` of CPU, then
    compiled) from now on in this process. The results are the same to the bit in every mode
    (``tests/test_resolved_rate.py``): the choice is one of speed.

    Raises:
        InvalidInputError: ``mode`` is not one of :data:`KERNEL_MODES`.
    """
    global _mode, _interpreted_s
    if mode not in KERNEL_MODES:
        from planner.errors import InvalidInputError

        raise InvalidInputError(f"kernel mode must be one of {', '.join(KERNEL_MODES)}: {mode!r}")
    with _compile_lock:
        _mode, _interpreted_s = mode, 0.0
        if mode == "compiled":
            _compile_kernels()
        else:
            _install("python" if mode == "python" else "auto")


def prefer_kernels(mode: str, before_compiling: Callable[[], None] | None = None) -> None:
    """``mode`` for this process unless ``MOTION_TRANSFER_KERNELS`` chooses or the kernels are
    in use already (a short command's choice: :mod:`app.cli.plan` prefers ``"auto"``), and
    ``before_compiling`` to run just before numba is imported, if it ever is (the command
    line's start-up work for numba: only when numba is needed).

    Raises:
        InvalidInputError: ``MOTION_TRANSFER_KERNELS`` or ``mode`` is not a mode.
    """
    global _before_compiling
    chosen = _mode_from_environment()
    with _compile_lock:
        if not _dispatchers:
            _before_compiling = before_compiling
        if _mode is None:
            use_kernels(chosen or mode)


def kernels_in_use() -> str:
    """What the kernel names are bound to now: ``"compiled"``, ``"python"``, ``"auto"`` (the
    interpreted kernels under their budget), or ``""`` before the first kernel call."""
    return _installed


def _install(kind: str) -> None:
    """Bind every kernel name of this module to the interpreted kernels (``"python"``) or to
    them with their CPU time counted against the budget (``"auto"``). The copies call each
    other directly (in a namespace of their own), so only calls from outside are counted."""
    global _installed
    if not _interpreted:
        namespace = dict(globals())
        for name, fn in _PYTHON_KERNELS.items():
            copy = types.FunctionType(fn.__code__, namespace, name, fn.__defaults__, fn.__closure__)
            copy.__kwdefaults__ = fn.__kwdefaults__
            _interpreted[name] = namespace[name] = copy
    module = globals()
    for name, fn in _interpreted.items():
        module[name] = fn if kind == "python" else _budgeted(fn)
    _installed = kind


def _budgeted(fn: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        global _interpreted_s
        started = time.thread_time()
        try:
            return fn(*args)
        finally:
            _interpreted_s += time.thread_time() - started
            if _interpreted_s > INTERPRETED_BUDGET_S:
                with _compile_lock:
                    if _installed == "auto":
                        _compile_kernels()

    return call


def _compile_kernels() -> None:
    """Bind every kernel name to its ``numba.njit(cache=True)`` dispatcher (compiled, or loaded
    from the on-disk cache, when first called). Kernels calling kernels find the dispatchers
    as globals when numba compiles them."""
    global _installed, _before_compiling
    with _compile_lock:
        if not _dispatchers:
            hook, _before_compiling = _before_compiling, None
            if hook is not None:
                hook()
            from numba import njit

            for name, fn in _PYTHON_KERNELS.items():
                _dispatchers[name] = njit(cache=True)(fn)
        globals().update(_dispatchers)
        _installed = "compiled"


@_kernel
def _log3(
    r00: float,
    r01: float,
    r02: float,
    r10: float,
    r11: float,
    r12: float,
    r20: float,
    r21: float,
    r22: float,
) -> tuple[float, float, float]:
    """Rotation vector of the rotation matrix with entries r_ij (see the module docstring)."""
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    c = min(1.0, max(-1.0, c))
    theta = math.acos(c)
    w0, w1, w2 = r21 - r12, r02 - r20, r10 - r01
    if theta < 1e-4:
        k = 0.5 + theta * theta / 12.0
        return k * w0, k * w1, k * w2
    if theta < math.pi - 1e-3:
        k = theta / (2.0 * math.sin(theta))
        return k * w0, k * w1, k * w2
    # Near π the antisymmetric part vanishes: the axis comes from the symmetric part,
    # R + Rᵀ = 2(cos θ I + (1 − cos θ) n nᵀ), its sign from the antisymmetric part.
    d = 1.0 - c
    if r00 >= r11 and r00 >= r22:
        n0 = math.sqrt(max(0.0, (r00 - c) / d))
        n1 = 0.5 * (r01 + r10) / (d * n0)
        n2 = 0.5 * (r02 + r20) / (d * n0)
    elif r11 >= r22:
        n1 = math.sqrt(max(0.0, (r11 - c) / d))
        n0 = 0.5 * (r01 + r10) / (d * n1)
        n2 = 0.5 * (r12 + r21) / (d * n1)
    else:
        n2 = math.sqrt(max(0.0, (r22 - c) / d))
        n0 = 0.5 * (r02 + r20) / (d * n2)
        n1 = 0.5 * (r12 + r21) / (d * n2)
    if n0 * w0 + n1 * w1 + n2 * w2 < 0.0:
        n0, n1, n2 = -n0, -n1, -n2
    return theta * n0, theta * n1, theta * n2


@_kernel
def log3(R: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of a rotation matrix (3, 3) (see the module docstring)."""
    w = _log3(R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    return np.array([w[0], w[1], w[2]])


@_kernel
def _exp6_into(E: np.ndarray, xi: np.ndarray, scale: float) -> None:
    """``E = exp(scale · ξ)`` (4, 4) for ξ = (v, ω) (see the module docstring)."""
    vx, vy, vz = scale * xi[0], scale * xi[1], scale * xi[2]
    wx, wy, wz = scale * xi[3], scale * xi[4], scale * xi[5]
    t2 = wx * wx + wy * wy + wz * wz
    theta = math.sqrt(t2)
    if theta < 1e-4:
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
        cc = 1.0 / 6.0 - t2 / 120.0
    else:
        s, co = math.sin(theta), math.cos(theta)
        a = s / theta
        b = (1.0 - co) / t2
        cc = (theta - s) / (t2 * theta)
    # [ω]× and [ω]×² = ω ωᵀ − θ² I
    E[0, 0] = 1.0 + b * (wx * wx - t2)
    E[1, 1] = 1.0 + b * (wy * wy - t2)
    E[2, 2] = 1.0 + b * (wz * wz - t2)
    E[0, 1] = -a * wz + b * wx * wy
    E[1, 0] = a * wz + b * wx * wy
    E[0, 2] = a * wy + b * wx * wz
    E[2, 0] = -a * wy + b * wx * wz
    E[1, 2] = -a * wx + b * wy * wz
    E[2, 1] = a * wx + b * wy * wz
    # p = v + b ω × v + c ω × (ω × v)
    cx, cy, cz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx
    ccx, ccy, ccz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
    E[0, 3] = vx + b * cx + cc * ccx
    E[1, 3] = vy + b * cy + cc * ccy
    E[2, 3] = vz + b * cz + cc * ccz
    E[3, 0] = E[3, 1] = E[3, 2] = 0.0
    E[3, 3] = 1.0


@_kernel
def exp6(xi: np.ndarray) -> np.ndarray:
    """Homogeneous matrix (4, 4) of the twist ξ = (v, ω) (6,) (see the module docstring)."""
    E = np.empty((4, 4))
    _exp6_into(E, xi, 1.0)
    return E


@_kernel
def _compose_into(out: np.ndarray, A: np.ndarray, B: np.ndarray) -> None:
    """``out = A B`` for rigid transforms (4, 4), written out; ``out`` may not alias them."""
    for i in range(3):
        for j in range(4):
            acc = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
            out[i, j] = acc + A[i, 3] if j == 3 else acc
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@_kernel
def fk_jacobian_into(
    q: np.ndarray, placements: np.ndarray, axes: np.ndarray, T: np.ndarray, J: np.ndarray
) -> None:
    """``T`` (4, 4) = the tool pose and ``J`` (6, n) = its LOCAL_WORLD_ALIGNED Jacobian
    [linear; angular] at joints ``q`` (n,), for the chain ``placements`` (n + 1, 4, 4),
    ``axes`` (n,) of :class:`planner.robot.SerialChain`.

    The operations and their order are pinocchio's (``computeJointJacobians``, then
    ``getFrameJacobian``): Pᵢ · Rot(qᵢ) column by column as its revolute joint's
    ``se3Action``, the third column a cross product; Eigen's 3 × 3 products summing rows 0
    and 1 left to right and row 2 right to left; the world Jacobian (pᵢ × ωᵢ, ωᵢ), then
    p_tool × ωᵢ taken off its linear part. ``T`` holds the running joint pose meanwhile.
    """
    n = axes.shape[0]
    r00 = r01 = r02 = r10 = r11 = r12 = r20 = r21 = r22 = p0 = p1 = p2 = 0.0
    for k in range(n + 1):
        P = placements[k]
        if k > 0:  # the parent's pose, read before T is overwritten
            r00, r01, r02, p0 = T[0, 0], T[0, 1], T[0, 2], T[0, 3]
            r10, r11, r12, p1 = T[1, 0], T[1, 1], T[1, 2], T[1, 3]
            r20, r21, r22, p2 = T[2, 0], T[2, 1], T[2, 2], T[2, 3]
        a = 0
        if k < n:
            # Columns of Pᵢ · Rot_a(qᵢ): a as in Pᵢ, b = cos·P_b + sin·P_d, d = a × b.
            a = axes[k]
            b, d = (a + 1) % 3, (a + 2) % 3
            s, c = math.sin(q[k]), math.cos(q[k])
            xa0, xa1, xa2 = P[0, a], P[1, a], P[2, a]
            xb0 = c * P[0, b] + s * P[0, d]
            xb1 = c * P[1, b] + s * P[1, d]
            xb2 = c * P[2, b] + s * P[2, d]
            xd0, xd1, xd2 = xa1 * xb2 - xa2 * xb1, xa2 * xb0 - xa0 * xb2, xa0 * xb1 - xa1 * xb0
        else:  # the tool frame's fixed placement
            b, d = 1, 2
            xa0, xa1, xa2 = P[0, 0], P[1, 0], P[2, 0]
            xb0, xb1, xb2 = P[0, 1], P[1, 1], P[2, 1]
            xd0, xd1, xd2 = P[0, 2], P[1, 2], P[2, 2]
        for t in range(4):
            if t == 0:
                j, x0, x1, x2 = a, xa0, xa1, xa2
            elif t == 1:
                j, x0, x1, x2 = b, xb0, xb1, xb2
            elif t == 2:
                j, x0, x1, x2 = d, xd0, xd1, xd2
            else:
                j, x0, x1, x2 = 3, P[0, 3], P[1, 3], P[2, 3]
            if k == 0:
                T[0, j], T[1, j], T[2, j] = x0, x1, x2
                continue
            y0 = (r00 * x0 + r01 * x1) + r02 * x2
            y1 = (r10 * x0 + r11 * x1) + r12 * x2
            y2 = r20 * x0 + (r21 * x1 + r22 * x2)
            if j == 3:
                y0, y1, y2 = p0 + y0, p1 + y1, p2 + y2
            T[0, j], T[1, j], T[2, j] = y0, y1, y2
        if k < n:  # the world Jacobian's column: (p × ω, ω), ω the joint's axis in the world
            w0, w1, w2 = T[0, a], T[1, a], T[2, a]
            o0, o1, o2 = T[0, 3], T[1, 3], T[2, 3]
            J[0, k] = o1 * w2 - o2 * w1
            J[1, k] = o2 * w0 - o0 * w2
            J[2, k] = o0 * w1 - o1 * w0
            J[3, k], J[4, k], J[5, k] = w0, w1, w2
    f0, f1, f2 = T[0, 3], T[1, 3], T[2, 3]
    for k in range(n):  # LOCAL_WORLD_ALIGNED at the tool: v − p_tool × ω
        w0, w1, w2 = J[3, k], J[4, k], J[5, k]
        J[0, k] = J[0, k] - (f1 * w2 - f2 * w1)
        J[1, k] = J[1, k] - (f2 * w0 - f0 * w2)
        J[2, k] = J[2, k] - (f0 * w1 - f1 * w0)
    T[3, 0] = T[3, 1] = T[3, 2] = 0.0
    T[3, 3] = 1.0


@_kernel
def _norm3(x0: float, x1: float, x2: float) -> float:
    """‖(x0, x1, x2)‖ as CPython 3.10–3.11's ``math.hypot`` / ``math.dist`` compute it
    (``vector_norm``: scaled to [0.5, 1), squares split exactly, compensated sums, one
    correction step), so that a segment's nominal steps match the Python set-up's to the
    bit; later CPythons round differently in rare last bits."""
    v0, v1, v2 = abs(x0), abs(x1), abs(x2)
    peak = max(v0, max(v1, v2))
    if peak == 0.0 or math.isinf(peak) or math.isnan(peak):
        return peak
    _, max_e = math.frexp(peak)
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    if max_e < -1023:  # subnormal: CPython divides by the peak
        for x in (v0 / peak, v1 / peak, v2 / peak):
            x = x * x
            old = csum
            csum += x
            frac1 += (old - csum) + x
        return peak * math.sqrt(csum - 1.0 + frac1)
    scale = math.ldexp(1.0, -max_e)
    t27 = 134217729.0  # 2**27 + 1, Veltkamp's split
    for v in (v0, v1, v2):
        x = v * scale
        t = x * t27
        hi = t - (t - x)
        lo = x - hi
        x = hi * hi
        old = csum
        csum += x
        frac1 += (old - csum) + x
        x = 2.0 * hi * lo
        old = csum
        csum += x
        frac2 += (old - csum) + x
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    t = h * t27
    hi = t - (t - h)
    lo = h - hi
    x = -hi * hi
    old = csum
    csum += x
    frac1 += (old - csum) + x
    x = -2.0 * hi * lo
    old = csum
    csum += x
    frac2 += (old - csum) + x
    x = -lo * lo
    old = csum
    csum += x
    frac3 += (old - csum) + x
    x = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + x / (2.0 * h)) / scale


@_kernel
def screw_twist_into(xi: np.ndarray, T_a: np.ndarray, T_b: np.ndarray) -> None:
    """``xi`` (6,) = log6(T_a⁻¹ T_b) = (v, ω) for rigid transforms (4, 4), as pinocchio's
    ``log6(SE3(T_a).actInv(SE3(T_b)))`` computes it, in its order (bitwise equal in nearly
    every case, tested): ω = log3 of the renormalised rotation,
    v = α p − ½ ω × p + β (ω · p) ω with α = θ sin θ / (2 (1 − cos θ)),
    β = 1/θ² − sin θ / (2θ (1 − cos θ)) (series near θ = 0)."""
    R = np.empty((3, 3))
    p = np.empty(3)
    for i in range(3):  # Rᵀ_a R_b and Rᵀ_a (p_b − p_a), Eigen's sums left to right
        for j in range(3):
            R[i, j] = (T_a[0, i] * T_b[0, j] + T_a[1, i] * T_b[1, j]) + T_a[2, i] * T_b[2, j]
    d0, d1, d2 = T_b[0, 3] - T_a[0, 3], T_b[1, 3] - T_a[1, 3], T_b[2, 3] - T_a[2, 3]
    for i in range(3):
        p[i] = (T_a[0, i] * d0 + T_a[1, i] * d1) + T_a[2, i] * d2
    eps = 2.220446049250313e-16
    prec = eps ** (1.0 / 3.0)  # pinocchio's TaylorSeriesExpansion precision<2>
    a0, a1, a2 = 0.5 * (R[2, 1] - R[1, 2]), 0.5 * (R[0, 2] - R[2, 0]), 0.5 * (R[1, 0] - R[0, 1])
    t2 = (a0 * a0 + a1 * a1) + a2 * a2
    tr = R[0, 0] + (R[1, 1] + R[2, 2])
    # log3: columns 0 and 1 normalised, 2 = 0 × 1, then 0 = 1 × 2
    n0 = math.sqrt((R[0, 0] * R[0, 0] + R[1, 0] * R[1, 0]) + R[2, 0] * R[2, 0])
    n1 = math.sqrt((R[0, 1] * R[0, 1] + R[1, 1] * R[1, 1]) + R[2, 1] * R[2, 1])
    x0, x1, x2 = R[0, 0] / n0, R[1, 0] / n0, R[2, 0] / n0
    y0, y1, y2 = R[0, 1] / n1, R[1, 1] / n1, R[2, 1] / n1
    z0, z1, z2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    x0, x1, x2 = y1 * z2 - y2 * z1, y2 * z0 - y0 * z2, y0 * z1 - y1 * z0
    tr_n = x0 + (y1 + z2)
    cos_value = (tr_n - 1.0) / 2.0
    if cos_value >= -1.0 + prec:
        if tr_n <= 3.0 - prec:
            theta = math.acos(cos_value)
        else:
            theta = math.sqrt(2.0 * (1.0 - cos_value) + eps * eps)
        b0, b1, b2 = 0.5 * (y2 - z1), 0.5 * (z0 - x2), 0.5 * (x1 - y0)
        if theta >= prec:
            k = theta / math.sin(theta)
        else:
            nb = (b0 * b0 + b1 * b1) + b2 * b2
            k = 1.0 + nb / 6.0 + nb * nb * 3.0 / 40.0
        w0, w1, w2 = k * b0, k * b1, k * b2
    else:  # within ~3e-3 rad of π: the symmetric part's axis (as log3 here)
        w0, w1, w2 = _log3(x0, y0, z0, x1, y1, z1, x2, y2, z2)
        theta = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    st, ct = math.sin(theta), math.cos(theta)
    if tr >= 3.0 - prec:
        alpha = 1.0 - t2 / 12.0 - t2 * t2 / 720.0
        beta = 1.0 / 12.0 + t2 / 720.0
    else:
        alpha = theta * st / (2.0 * (1.0 - ct))
        beta = 1.0 / (theta * theta) - st / (2.0 * theta * (1.0 - ct))
    c0, c1, c2 = w1 * p[2] - w2 * p[1], w2 * p[0] - w0 * p[2], w0 * p[1] - w1 * p[0]
    bd = beta * ((w0 * p[0] + w1 * p[1]) + w2 * p[2])
    xi[0] = (alpha * p[0] - 0.5 * c0) + bd * w0
    xi[1] = (alpha * p[1] - 0.5 * c1) + bd * w1
    xi[2] = (alpha * p[2] - 0.5 * c2) + bd * w2
    xi[3], xi[4], xi[5] = w0, w1, w2


@_kernel
def _limit_gradient_into(
    grad: np.ndarray, q: np.ndarray, limits: np.ndarray, params: np.ndarray
) -> None:
    peak = 0.0
    for j in range(7):
        u = (q[j] - limits[2, j]) / limits[3, j]
        g = math.copysign(abs(u) ** params[P_POWER], u) * params[P_GRAD_SCALE] / limits[3, j]
        grad[j] = g
        peak = max(peak, abs(g))
    cap = params[P_NULL_MAX]
    if peak > cap:
        for j in range(7):
            grad[j] *= cap / peak


@_kernel
def limit_gradient(q: np.ndarray, limits: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Gradient of the joint-limit potential Σ |(q − mid)/half|^p (7,), capped in size."""
    grad = np.empty(7)
    _limit_gradient_into(grad, q, limits, params)
    return grad


@_kernel
def _solve_free(
    dq: np.ndarray,
    J: np.ndarray,
    e: np.ndarray,
    grad: np.ndarray,
    free: np.ndarray,
    damp2: float,
    work: np.ndarray,
) -> None:
    """``dq = J⁺e − (I − J⁺J) grad`` over the free joints (0 for the others), with the
    damped pseudo-inverse ``J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹`` of the free columns."""
    m = J.shape[0]
    A = work[S_A:S_L].reshape(6, 6)
    L = work[S_L:S_RHS].reshape(6, 6)
    x = work[S_RHS:SOLVE_SIZE].reshape(6, 2)
    for r in range(m):
        for s in range(r + 1):
            acc = 0.0
            for j in range(7):
                if free[j]:
                    acc += J[r, j] * J[s, j]
            A[r, s] = acc
        A[r, r] += damp2
        acc = 0.0
        for j in range(7):
            if free[j]:
                acc += J[r, j] * grad[j]
        x[r, 0] = e[r]
        x[r, 1] = acc
    # Cholesky A = L Lᵀ of the lower triangle, then the two triangular solves in place.
    ok = True
    for r in range(m):
        for s in range(r + 1):
            acc = A[r, s]
            for k in range(s):
                acc -= L[r, k] * L[s, k]
            if r == s:
                if acc <= 0.0:
                    ok = False
                    break
                L[r, r] = math.sqrt(acc)
            else:
                L[r, s] = acc / L[s, s]
        if not ok:
            break
    if ok:
        for c in range(2):
            for r in range(m):
                acc = x[r, c]
                for k in range(r):
                    acc -= L[r, k] * x[k, c]
                x[r, c] = acc / L[r, r]
            for r in range(m - 1, -1, -1):
                acc = x[r, c]
                for k in range(r + 1, m):
                    acc -= L[k, r] * x[k, c]
                x[r, c] = acc / L[r, r]
    else:  # not reached for λ > 0; kept for a degenerate λ = 0
        full = np.empty((m, m))
        for r in range(m):
            for s in range(r + 1):
                full[r, s] = full[s, r] = A[r, s]
        x[:m] = np.linalg.lstsq(full, x[:m].copy())[0]
    for j in range(7):
        if free[j]:
            s0 = 0.0
            s1 = 0.0
            for r in range(m):
                s0 += J[r, j] * x[r, 0]
                s1 += J[r, j] * x[r, 1]
            dq[j] = s0 - grad[j] + s1
        else:
            dq[j] = 0.0


@_kernel
def _dls_step(
    q: np.ndarray,
    J: np.ndarray,
    e: np.ndarray,
    grad: np.ndarray,
    limits: np.ndarray,
    params: np.ndarray,
    work: np.ndarray,
    out: np.ndarray,
) -> bool:
    """:func:`dls_step` into ``out`` (7,), which must not share memory with ``q``, ``work``
    its scratch; whether some joint was saturated (no array returned: one allocation less
    per iteration)."""
    m = J.shape[0]
    gain = params[P_GAIN]
    damp2 = params[P_DAMP2]
    solve = work[D_SOLVE:D_TASK_ERROR]
    ge = work[D_TASK_ERROR:D_FREE]
    free = work[D_FREE:D_DQ]
    dq = work[D_DQ:D_OVER]
    for r in range(m):
        ge[r] = e[r] * gain
    free[:] = 1.0
    _solve_free(dq, J, ge, grad, free, damp2, solve)
    any_over = False
    for j in range(7):
        out[j] = q[j] + dq[j]
        if out[j] < limits[0, j] or out[j] > limits[1, j]:
            any_over = True
    if not any_over:
        return False
    # Pin the offending joints at their limits and re-solve the rest, the pinned joints'
    # motion taken off the task; until no free joint leaves its limits.
    over = work[D_OVER:D_PINNED]
    pinned = work[D_PINNED:DLS_SIZE]
    for j in range(7):
        over[j] = 1.0 if out[j] < limits[0, j] or out[j] > limits[1, j] else 0.0
        pinned[j] = 0.0
    while any_over:
        n_free = 0
        for j in range(7):
            if over[j]:
                pinned[j] = min(max(out[j], limits[0, j]), limits[1, j]) - q[j]
                free[j] = 0.0
            if free[j]:
                n_free += 1
        if n_free == 0:
            break
        for r in range(m):
            acc = e[r] * gain
            for j in range(7):
                if not free[j]:
                    acc -= J[r, j] * pinned[j]
            ge[r] = acc
        _solve_free(dq, J, ge, grad, free, damp2, solve)
        any_over = False
        for j in range(7):
            if free[j]:
                pinned[j] = dq[j]
            out[j] = q[j] + pinned[j]
            over[j] = 1.0 if free[j] and (out[j] < limits[0, j] or out[j] > limits[1, j]) else 0.0
            any_over = any_over or over[j] > 0.0
    for j in range(7):
        out[j] = min(max(q[j] + pinned[j], limits[0, j]), limits[1, j])
    return True


@_kernel
def dls_step(
    q: np.ndarray,
    J: np.ndarray,
    e: np.ndarray,
    grad: np.ndarray,
    limits: np.ndarray,
    params: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """One damped least-squares step with null-space descent and saturation.

    ``J`` (m, 7) and ``e`` (m,) are the task rows; ``grad`` (7,) the null-space cost gradient.
    A joint that would leave [lo, hi] is pinned at the limit and the rest re-solved with
    the pinned joints' motion taken off the task. Returns the new joints and whether some
    joint was saturated.
    """
    work = np.empty(DLS_SIZE)
    out = np.empty(7)
    saturated = _dls_step(q, J, e, grad, limits, params, work, out)
    return out, saturated


@_kernel
def _errors(T_ref: np.ndarray, T: np.ndarray, e: np.ndarray) -> None:
    """``e`` (6,) = (p_ref − p, log3(R_ref Rᵀ)): the world-aligned error from T to T_ref."""
    for i in range(3):
        e[i] = T_ref[i, 3] - T[i, 3]
    # R_ref Rᵀ entry by entry, in scalars (no array per call: this runs every iteration)
    m00 = T_ref[0, 0] * T[0, 0] + T_ref[0, 1] * T[0, 1] + T_ref[0, 2] * T[0, 2]
    m01 = T_ref[0, 0] * T[1, 0] + T_ref[0, 1] * T[1, 1] + T_ref[0, 2] * T[1, 2]
    m02 = T_ref[0, 0] * T[2, 0] + T_ref[0, 1] * T[2, 1] + T_ref[0, 2] * T[2, 2]
    m10 = T_ref[1, 0] * T[0, 0] + T_ref[1, 1] * T[0, 1] + T_ref[1, 2] * T[0, 2]
    m11 = T_ref[1, 0] * T[1, 0] + T_ref[1, 1] * T[1, 1] + T_ref[1, 2] * T[1, 2]
    m12 = T_ref[1, 0] * T[2, 0] + T_ref[1, 1] * T[2, 1] + T_ref[1, 2] * T[2, 2]
    m20 = T_ref[2, 0] * T[0, 0] + T_ref[2, 1] * T[0, 1] + T_ref[2, 2] * T[0, 2]
    m21 = T_ref[2, 0] * T[1, 0] + T_ref[2, 1] * T[1, 1] + T_ref[2, 2] * T[1, 2]
    m22 = T_ref[2, 0] * T[2, 0] + T_ref[2, 1] * T[2, 1] + T_ref[2, 2] * T[2, 2]
    e[3], e[4], e[5] = _log3(m00, m01, m02, m10, m11, m12, m20, m21, m22)


@_kernel
def _limited_step(
    q: np.ndarray, J: np.ndarray, e: np.ndarray, ctx: np.ndarray, q_out: np.ndarray
) -> None:
    """The step of :func:`dls_step` with the joint-limit gradient in the null space, using
    the context's limits, parameters and scratch, into ``q_out`` (7,), not ``q``; records whether a
    joint saturated."""
    limits = ctx[C_LIMITS:C_PARAMS].reshape(4, 7)
    params = ctx[C_PARAMS:C_UPRIGHT]
    work = ctx[C_WORK:]
    grad = work[W_GRADIENT:W_STEP]
    _limit_gradient_into(grad, q, limits, params)
    saturated = _dls_step(q, J, e, grad, limits, params, work[W_STEP:], q_out)
    ctx[C_STATE + SATURATED] = 1.0 if saturated else 0.0


@_kernel
def track_iteration(
    q: np.ndarray, T: np.ndarray, J: np.ndarray, ctx: np.ndarray, q_out: np.ndarray
) -> int:
    """One iteration of following the screw of ``ctx`` (:func:`start_screw`) (REFERENCE §1).

    ``T`` (4, 4) and ``J`` (6, 7) are the tool pose and Jacobian at ``q``. The reference
    advances by the state's DTAU whenever the tool is within ``lag`` of it; at τ = 1 the
    goal must be reached within the tolerances, and an iteration whose error did not shrink
    counts as a stall. Returns a code; the new joints are written into ``q_out`` (7,) when
    it is :data:`CONTINUE` (an int alone: a returned array costs numba an unpickle of the
    array type per call, ~1 µs of a ~6 µs iteration).
    """
    T_ref = ctx[C_REF:C_START].reshape(4, 4)
    state = ctx[C_STATE:C_LIMITS]
    params = ctx[C_PARAMS:C_UPRIGHT]
    work = ctx[C_WORK:]
    e = work[W_ERROR:W_GRADIENT]
    scratch = work[W_STEP:]
    _errors(T_ref, T, e)
    tau = state[TAU]
    if tau < 1.0:
        lag = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
        state[LAG] = lag
        if lag < params[P_LAG2]:
            tau = min(1.0, tau + state[DTAU])
            state[TAU] = tau
            if tau >= 1.0:
                T_ref[:, :] = ctx[C_GOAL:C_XI].reshape(4, 4)
            else:
                E = scratch[D_SOLVE : D_SOLVE + 16].reshape(4, 4)
                _exp6_into(E, ctx[C_XI:C_STATE], tau)
                _compose_into(T_ref, ctx[C_START:C_GOAL].reshape(4, 4), E)
            _errors(T_ref, T, e)
            state[BEST_LAG] = math.inf
            state[LAG_STALL_COUNT] = 0.0
        elif lag < state[BEST_LAG] * (1.0 - 1e-3):
            state[BEST_LAG] = lag
            state[LAG_STALL_COUNT] = 0.0
        else:
            state[LAG_STALL_COUNT] += 1.0
            if state[LAG_STALL_COUNT] >= params[P_STALL]:
                return LAG_STALL
    if tau >= 1.0:
        pos_err = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        rot_err = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
        state[POS_ERR] = pos_err
        state[ROT_ERR] = rot_err
        if pos_err < params[P_POS_TOL] and rot_err < params[P_ROT_TOL]:
            return CONVERGED
        err = pos_err + 0.1 * rot_err
        if err < state[BEST] - 1e-6:
            state[BEST] = err
            state[STALL] = 0.0
        else:
            state[STALL] += 1.0
            if state[STALL] >= params[P_STALL]:
                return GOAL_STALL
    _limited_step(q, J, e, ctx, q_out)
    return CONTINUE


@_kernel
def ik_iteration(
    q: np.ndarray,
    T: np.ndarray,
    J: np.ndarray,
    ctx: np.ndarray,
    stall_steps: int,
    q_out: np.ndarray,
) -> int:
    """One resolved-rate step towards the fixed pose of ``ctx`` (:func:`start_ik`), into
    ``q_out`` (7,) when the code is :data:`CONTINUE` (as :func:`track_iteration`).

    :data:`CONVERGED` once within 1e-5 m and 1e-4 rad; :data:`GOAL_STALL` after
    ``stall_steps`` steps without the error e_p² + 0.01 e_r² shrinking by 2 %.
    """
    T_goal = ctx[C_GOAL:C_XI].reshape(4, 4)
    state = ctx[C_STATE:C_LIMITS]
    work = ctx[C_WORK:]
    e = work[W_ERROR:W_GRADIENT]
    _errors(T_goal, T, e)
    pos2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    rot2 = e[3] * e[3] + e[4] * e[4] + e[5] * e[5]
    if pos2 < 1e-10 and rot2 < 1e-8:
        return CONVERGED
    err = pos2 + 0.01 * rot2
    if err < 0.98 * state[BEST]:
        state[BEST] = err
        state[STALL] = 0.0
    else:
        state[STALL] += 1.0
        if state[STALL] >= stall_steps:
            return GOAL_STALL
    _limited_step(q, J, e, ctx, q_out)
    return CONTINUE


@_kernel
def upright_iteration(
    q: np.ndarray, T: np.ndarray, J: np.ndarray, ctx: np.ndarray, s: float, q_out: np.ndarray
) -> int:
    """One step of the upright move of ``ctx`` (:func:`start_upright`) at blend ``s`` ∈ [0, 1].

    The task is the two tilting components of the tool's rotation, (u_y, −u_x) of the world
    direction u of the blended tool-frame up vector; the null space pulls the joints towards
    the joint-space reference q_from + s (q_goal − q_from), capped. Returns
    :data:`LAG_STALL` when the tilt left the allowed cone (or the blend vanished),
    :data:`CONVERGED` when ``s`` = 1 and the new joints are within the reach of q_goal, else
    :data:`CONTINUE`; the new joints are written into ``q_out`` (7,) but for LAG_STALL.
    """
    u = ctx[C_UPRIGHT:C_WORK]
    limits = ctx[C_LIMITS:C_PARAMS].reshape(4, 7)
    params = ctx[C_PARAMS:C_UPRIGHT]
    work = ctx[C_WORK:]
    gain, cap, reach, cos_max = u[U_GAIN], u[U_CAP], u[U_REACH], u[U_COS_MAX]
    up0 = (1.0 - s) * u[U_UP0] + s * u[U_UP1]
    up1 = (1.0 - s) * u[U_UP0 + 1] + s * u[U_UP1 + 1]
    up2 = (1.0 - s) * u[U_UP0 + 2] + s * u[U_UP1 + 2]
    norm = math.sqrt(up0 * up0 + up1 * up1 + up2 * up2)
    if norm < 1e-3:  # start and goal hold opposite directions up: nothing to keep
        return LAG_STALL
    up0, up1, up2 = up0 / norm, up1 / norm, up2 / norm
    uw0 = T[0, 0] * up0 + T[0, 1] * up1 + T[0, 2] * up2
    uw1 = T[1, 0] * up0 + T[1, 1] * up1 + T[1, 2] * up2
    uw2 = T[2, 0] * up0 + T[2, 1] * up1 + T[2, 2] * up2
    if uw2 < cos_max:
        return LAG_STALL
    e = work[W_ERROR : W_ERROR + 2]
    e[0], e[1] = uw1, -uw0  # u × (0, 0, 1), first two components
    pull = work[W_GRADIENT:W_STEP]
    peak = 0.0
    for j in range(7):
        q_ref = u[U_Q_FROM + j] + s * (u[U_Q_GOAL + j] - u[U_Q_FROM + j])
        pull[j] = gain * (q[j] - q_ref)
        peak = max(peak, abs(pull[j]))
    if peak > cap:
        for j in range(7):
            pull[j] *= cap / peak
    _dls_step(q, J[3:5], e, pull, limits, params, work[W_STEP:], q_out)
    if s >= 1.0:
        far = 0.0
        for j in range(7):
            far = max(far, abs(q_out[j] - u[U_Q_GOAL + j]))
        if far < reach:
            return CONVERGED
    return CONTINUE


@_kernel
def track_screws(
    q: np.ndarray,
    goals: np.ndarray,
    placements: np.ndarray,
    axes: np.ndarray,
    ctx: np.ndarray,
    out_q: np.ndarray,
    out_T: np.ndarray,
    info: np.ndarray,
) -> tuple[int, int]:
    """Follow the screws from joints ``q`` (7,) through the tool poses ``goals`` (K, 4, 4),
    each from the pose the previous one ended at (REFERENCE §1 Step 2).

    Per segment: ξ = log6(T_a⁻¹ T_goal) (:func:`screw_twist_into`), n = max(length /
    step_m, angle / step_rad, 1) nominal steps, a budget of ⌊per_step · n⌋ + 10 · stall
    iterations of :func:`track_iteration`, the reference advancing by 1/n in τ, the kinematics
    by :func:`fk_jacobian_into` of the chain (``placements``, ``axes``). A segment that
    stops short of a goal before the last counts as reached if within the waypoint
    tolerances. Row 0 of ``out_q`` (rows ≥ 1, 7) / ``out_T`` (rows, 4, 4) is the start, then
    every step's joints and tool pose; ``info`` (K, SEGMENT_INFO) gets each segment's record
    (I_CODE, I_STEPS, …). Stops after the first segment not reached, or with code
    :data:`NO_ROOM` when the rows left cannot hold a segment's budget. Returns the number
    of segments run and of rows written.
    """
    params = ctx[C_PARAMS:C_UPRIGHT]
    state = ctx[C_STATE:C_LIMITS]
    J = np.empty((6, 7))
    e = np.empty(6)
    out_q[0] = q
    fk_jacobian_into(q, placements, axes, out_T[0], J)
    rows = 1
    goal_count = goals.shape[0]
    capacity = out_q.shape[0]
    for k in range(goal_count):
        T_a, T_goal = out_T[rows - 1], goals[k]
        xi = ctx[C_XI:C_STATE]
        screw_twist_into(xi, T_a, T_goal)
        length_m = _norm3(
            T_goal[0, 3] - T_a[0, 3], T_goal[1, 3] - T_a[1, 3], T_goal[2, 3] - T_a[2, 3]
        )
        angle_rad = _norm3(xi[3], xi[4], xi[5])
        steps = max(length_m / params[P_STEP_M], angle_rad / params[P_STEP_RAD], 1.0)
        budget = int(params[P_PER_STEP] * steps) + 10 * int(params[P_STALL])
        info[k, I_BUDGET] = budget
        if rows + budget > capacity:
            info[k, I_CODE] = NO_ROOM
            return k + 1, rows
        # start_screw: the reference at T_a, towards T_goal by 1/n in τ
        for i in range(4):
            for j in range(4):
                ctx[C_REF + 4 * i + j] = ctx[C_START + 4 * i + j] = T_a[i, j]
                ctx[C_GOAL + 4 * i + j] = T_goal[i, j]
        state[:] = 0.0
        state[BEST] = state[BEST_LAG] = math.inf
        state[DTAU] = 1.0 / steps
        # The screw's iterations; each step's joints and tool pose are the next row.
        code = CONTINUE
        done = 0
        q_now, T_now = out_q[rows - 1], T_a
        while done < budget:
            code = track_iteration(q_now, T_now, J, ctx, out_q[rows + done])
            if code != CONTINUE:
                break
            q_now, T_now = out_q[rows + done], out_T[rows + done]
            fk_jacobian_into(q_now, placements, axes, T_now, J)
            done += 1
        rows += done
        info[k, I_CODE], info[k, I_STEPS] = code, done
        if code == CONVERGED:
            continue
        if k < goal_count - 1:  # a waypoint: reached if close enough
            _errors(T_goal, out_T[rows - 1], e)
            off_m = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            off_rad = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
            info[k, I_OFF_M], info[k, I_OFF_RAD] = off_m, off_rad
            if off_m <= params[P_WAYPOINT_POS] and off_rad <= params[P_WAYPOINT_ROT]:
                info[k, I_NEAR] = 1.0
                continue
        return k + 1, rows
    return goal_count, rows


@_kernel
def ik_solve(
    q: np.ndarray,
    placements: np.ndarray,
    axes: np.ndarray,
    ctx: np.ndarray,
    steps: int,
    stall_steps: int,
    q_out: np.ndarray,
) -> int:
    """Up to ``steps`` iterations of :func:`ik_iteration` from ``q`` (7,) towards the pose of
    ``ctx`` (:func:`start_ik`), the kinematics as in :func:`track_screws`. The last joints
    go to ``q_out`` (7,); returns the number of steps taken."""
    T = np.empty((4, 4))
    J = np.empty((6, 7))
    q_next = np.empty(7)
    q_out[:] = q
    done = 0
    for _ in range(steps):
        fk_jacobian_into(q_out, placements, axes, T, J)
        if ik_iteration(q_out, T, J, ctx, stall_steps, q_next) != CONTINUE:
            break
        q_out[:] = q_next
        done += 1
    return done


@_kernel
def ik_starts(
    starts: np.ndarray,
    T_goal: np.ndarray,
    placements: np.ndarray,
    axes: np.ndarray,
    ctx: np.ndarray,
    steps: int,
    stall_steps: int,
    out_q: np.ndarray,
    out_p: np.ndarray,
) -> int:
    """:func:`ik_solve` towards ``T_goal`` (4, 4) from each row of ``starts`` (A, 7), the
    context reset as by :func:`start_ik` before each: the last joints into ``out_q``
    (A, 7), the tool position [m] there into ``out_p`` (A, 3) (the kinematics are
    pinocchio's to the bit). Returns the steps taken in all."""
    T = np.empty((4, 4))
    J = np.empty((6, 7))
    state = ctx[C_STATE:C_LIMITS]
    total = 0
    for a in range(starts.shape[0]):
        for i in range(4):
            for j in range(4):
                ctx[C_GOAL + 4 * i + j] = T_goal[i, j]
        state[:] = 0.0
        state[BEST] = math.inf
        total += ik_solve(starts[a], placements, axes, ctx, steps, stall_steps, out_q[a])
        fk_jacobian_into(out_q[a], placements, axes, T, J)
        out_p[a, 0], out_p[a, 1], out_p[a, 2] = T[0, 3], T[1, 3], T[2, 3]
    return total


@_kernel
def upright_run(
    q: np.ndarray,
    placements: np.ndarray,
    axes: np.ndarray,
    ctx: np.ndarray,
    ramp: int,
    out_q: np.ndarray,
    out_T: np.ndarray,
) -> tuple[int, int]:
    """The upright move of ``ctx`` (:func:`start_upright`) from ``q`` (7,): step i of
    :func:`upright_iteration` at blend min(1, i / ``ramp``), up to ``len(out_q)`` steps, the
    kinematics as in :func:`track_screws`, rows into ``out_q``/``out_T`` as there.

    Returns :data:`LAG_STALL` (the tilt left its cone), :data:`CONVERGED` (at the goal) or
    :data:`CONTINUE` (out of steps), and the number of rows written.
    """
    T = np.empty((4, 4))
    J = np.empty((6, 7))
    fk_jacobian_into(q, placements, axes, T, J)
    code = CONTINUE
    steps = 0
    for i in range(out_q.shape[0]):
        code = upright_iteration(q, T, J, ctx, min(1.0, i / ramp), out_q[i])
        if code == LAG_STALL:
            break
        q = out_q[i]
        T = out_T[i]
        fk_jacobian_into(q, placements, axes, T, J)
        steps += 1
        if code == CONVERGED:
            break
    return code, steps


def warm_up() -> float:
    """Compile (or load from the on-disk cache) every kernel the planner calls; the seconds
    it took. A fresh install compiles for ~10 s once; call this after installing (an image
    build, a server start) so that no plan pays for it."""
    import time

    started = time.perf_counter()
    limits = limits_table(-np.ones(7), np.ones(7), np.zeros(7), np.ones(7))
    params = parameters(
        damping=0.02,
        gain=1.0,
        nullspace_gain=0.05,
        nullspace_power=4.0,
        nullspace_max_rad=0.01,
        lag_m=0.003,
        stall_iterations=30,
        position_tol_m=5e-4,
        rotation_tol_rad=3e-3,
        step_m=0.015,
        step_rad=0.06,
        iterations_per_step=4.0,
        waypoint_position_tol_m=0.005,
        waypoint_rotation_tol_rad=0.05,
    )
    ctx = new_context(limits, params)
    q, T, J = np.zeros(7), np.eye(4), np.ascontiguousarray(np.eye(6, 7))
    start_screw(ctx, T, T, np.zeros(6), 0.5)
    q_out = np.empty(7)
    track_iteration(q, T, J, ctx, q_out)
    start_ik(ctx, T)
    ik_iteration(q, T, J, ctx, 10, q_out)
    start_upright(
        ctx, q, q, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0]), (0.5, 0.03, 0.01, 0.99)
    )
    upright_iteration(q, T, J, ctx, 0.5, q_out)
    grad = limit_gradient(q, limits, params)
    dls_step(q, J, np.zeros(6), grad, limits, params)
    # The compiled loops, with a chain of the planner's types (a placeholder arm).
    placements, axes = np.tile(np.eye(4), (8, 1, 1)), np.full(7, 2, dtype=np.int64)
    fk_jacobian_into(q, placements, axes, T.copy(), J.copy())
    xi = np.empty(6)
    screw_twist_into(xi, T, T)
    out_q, out_T = np.empty((400, 7)), np.empty((400, 4, 4))
    track_screws(q, T[None], placements, axes, ctx, out_q, out_T, np.zeros((1, SEGMENT_INFO)))
    start_ik(ctx, T)
    ik_solve(q, placements, axes, ctx, 2, 10, q_out)
    ik_starts(q[None], T, placements, axes, ctx, 2, 10, out_q[:1], np.empty((1, 3)))
    start_upright(
        ctx, q, q, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0]), (0.5, 0.03, 0.01, 0.99)
    )
    upright_run(q, placements, axes, ctx, 1, out_q, out_T)
    return time.perf_counter() - started
