"""The cavity outline of a cup mesh, compiled (numba): see :meth:`Container.cavity_polyline`.

The cavity is the opening eroded by the wall: along the ray from the centre through each rim
vertex, it ends at the first point closer than the erosion radius to a dense sample of the rim
(found on 64 even steps along the ray, then bisected 30 times). In numpy with a k-d tree this
was ~8 ms per container (a new one for every draw of the paper's study, once its collision
geometry is needed): thousands of small queries. Here one compiled loop does the same tests in
the same order on the same numbers, so the outline is the same to the bit (tested against the
k-d tree): a rim sample is "nearer than the erosion radius" when ``dx·dx + dy·dy < e·e``.

Per ray only the rim samples nearer than e to the ray's line can be nearer than e to a point
on it; they are gathered first, so each test scans a few dozen samples, not thousands.

Compiled on first use and cached on disk (numba ``cache=True``), as :mod:`planner.resolved_rate`.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["cavity_radii", "warm_up"]

BISECTIONS = 30  # halvings of the step where a ray first comes too near the rim


def cavity_radii(
    outer: np.ndarray, dense: np.ndarray, centre_gap: float, erosion_m: float
) -> np.ndarray:
    """Distance [m] along each ray (R,) from the centre through ``outer`` (R, 2) [m] to where
    the cavity ends, against the rim samples ``dense`` (M, 2) [m].

    ``centre_gap`` is the distance from the centre to the nearest rim sample [m] and
    ``erosion_m`` (≤ centre_gap / 2) the erosion radius [m]. Steps along a ray nearer the
    centre than ``centre_gap − erosion_m`` are clear by the triangle inequality and not tested
    (with a margin that keeps rounding on the safe side), as the k-d tree version did."""
    outer = np.ascontiguousarray(outer, dtype=float)
    dense = np.ascontiguousarray(dense, dtype=float)
    r_outer = np.linalg.norm(outer, axis=1)
    u = outer / r_outer[:, None]
    fractions = np.linspace(0.0, 1.0, 65)
    sure_below = centre_gap - erosion_m - 1e-9 * centre_gap
    start, stop = _windows(dense, u, centre_gap, erosion_m)
    out = np.empty(len(outer))
    kernel = _compiled()
    kernel(outer, r_outer, u, dense, start, stop, fractions, erosion_m, sure_below, out)
    return out


def _windows(
    dense: np.ndarray, u: np.ndarray, centre_gap: float, erosion_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per ray, the range [start, stop) of rim samples (indices modulo M) that can be nearer
    than ``erosion_m`` to the ray: (R,) ints each.

    A sample p at angle ψ from the ray is ``|p| sin ψ`` from its line (if ψ ≤ 90°; else at
    least |p| from it), and ``|p| ≥ centre_gap ≥ 2·erosion_m``: only samples with
    ``sin ψ < erosion_m / centre_gap ≤ ½`` can be, a range of the rim samples, which go round
    counter-clockwise (angles increasing; all of them where that would not hold)."""
    M = len(dense)
    phi = np.mod(np.arctan2(dense[:, 1], dense[:, 0]), 2.0 * np.pi)
    if not np.all(np.diff(phi) > 0.0):
        return np.zeros(len(u), dtype=np.intp), np.full(len(u), M, dtype=np.intp)
    theta = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2.0 * np.pi)
    alpha = math.asin(min(1.0, erosion_m / centre_gap)) + 1e-6  # + rounding of the angles
    phi3 = np.concatenate([phi - 2.0 * np.pi, phi, phi + 2.0 * np.pi])
    start = np.searchsorted(phi3, theta - alpha, side="left")
    stop = np.minimum(np.searchsorted(phi3, theta + alpha, side="right"), start + M)
    return start.astype(np.intp), stop.astype(np.intp)


_compile_lock = threading.Lock()
_kernel: Callable[..., Any] | None = None


def _compiled() -> Callable[..., Any]:
    """The kernel compiled (or loaded from numba's cache) once per process; its helper
    first, which the kernel then finds as a global when it is compiled (under a lock:
    server threads, and a second first caller finds it made)."""
    global _kernel
    if _kernel is not None:
        return _kernel
    with _compile_lock:
        if _kernel is not None:
            return _kernel
        from numba import njit  # ~0.35 s of imports: only when a cavity is built

        global _clear
        _clear = njit(cache=True, inline="always")(PYTHON_CLEAR)
        kernel = njit(cache=True)(_cavity_radii_kernel)
        kernel(  # compiled (or loaded) here, inside the lock, on a tiny ring
            np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]),
            np.ones(4),
            np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]),
            np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]),
            np.zeros(4, dtype=np.intp),
            np.full(4, 4, dtype=np.intp),
            np.linspace(0.0, 1.0, 65),
            0.1,
            0.0,
            np.empty(4),
        )
        _kernel = kernel
        return kernel  # type: ignore[no-any-return]


def warm_up() -> None:
    """Compile (or load) the kernel now, e.g. at a server's start, before anything else
    takes numba's compiler lock for long."""
    _compiled()


def _cavity_radii_kernel(
    outer: np.ndarray,
    r_outer: np.ndarray,
    u: np.ndarray,
    dense: np.ndarray,
    start: np.ndarray,
    stop: np.ndarray,
    fractions: np.ndarray,
    erosion_m: float,
    sure_below: float,
    out: np.ndarray,
) -> None:
    """Fill ``out`` (R,) with each ray's cavity radius [m] (see :func:`cavity_radii`); the
    rays' directions ``u`` (R, 2), the rim vertices' distances ``r_outer`` (R,) [m] and the
    ranges of rim samples to look at (:func:`_windows`)."""
    e2 = erosion_m * erosion_m
    wide = erosion_m * (1.0 + 1e-6)  # rounding never drops a sample that could be nearer
    M = dense.shape[0]
    S = fractions.shape[0]
    near_x = np.empty(M)
    near_y = np.empty(M)
    near_t = np.empty(M)
    for k in range(outer.shape[0]):
        ox = outer[k, 0]
        oy = outer[k, 1]
        r = r_outer[k]
        ux = u[k, 0]
        uy = u[k, 1]
        # The samples nearer than e to the ray's line, in order of their distance along it:
        # a point at t along the ray can only be nearer than e to those within e of t.
        # (Those behind the centre, along < 0, are ≥ centre_gap > e from every point of it.)
        K = 0
        for w in range(start[k], stop[k]):
            i = w % M
            px = dense[i, 0]
            py = dense[i, 1]
            along = px * ux + py * uy
            if along > 0.0 and abs(py * ux - px * uy) < wide:
                near_x[K] = px
                near_y[K] = py
                near_t[K] = along
                K += 1
        order = np.argsort(near_t[:K])
        xs = near_x[:K][order]
        ys = near_y[:K][order]
        ts = near_t[:K][order]
        # The first of the 65 steps from the centre (clear by the choice of erosion_m) to the
        # rim (never clear) that is not clear.
        first_bad = S - 1
        for j in range(1, S - 1):
            sx = fractions[j] * ox
            sy = fractions[j] * oy
            if math.sqrt(sx * sx + sy * sy) < sure_below:
                continue
            if not _clear(sx, sy, fractions[j] * r, xs, ys, ts, wide, e2):
                first_bad = j
                break
        lo = fractions[first_bad - 1] * r
        hi = fractions[first_bad] * r
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            if _clear(mid * ux, mid * uy, mid, xs, ys, ts, wide, e2):
                lo = mid
            else:
                hi = mid
        out[k] = lo


def _clear(
    qx: float,
    qy: float,
    t: float,
    xs: np.ndarray,
    ys: np.ndarray,
    ts: np.ndarray,
    wide: float,
    e2: float,
) -> bool:
    """No sample of ``xs``, ``ys`` at a distance² < ``e2`` of q, a point ``t`` along the ray;
    only the samples with ``ts`` (ascending) within ``wide`` of t can be."""
    # The first with ts ≥ t − wide, by bisection.
    lo_t = t - wide
    i = 0
    j = ts.shape[0]
    while i < j:
        m = (i + j) // 2
        if ts[m] < lo_t:
            i = m + 1
        else:
            j = m
    while i < ts.shape[0] and ts[i] < t + wide:
        dx = qx - xs[i]
        dy = qy - ys[i]
        if dx * dx + dy * dy < e2:
            return False
        i += 1
    return True


PYTHON_CLEAR = _clear  # the helper's source, before :func:`_compiled` compiles it (tests)
