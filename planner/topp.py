"""TOPP-RA for :mod:`planner.timing`: the joint paths and the rest-to-rest solve.

Apart because of toppra's import: :mod:`planner.timing` (the :class:`Timing` type, the limits)
imports this module only when it parametrises a path. toppra itself imports, for features this
module never calls, ``matplotlib.pyplot`` (its plots, ~0.4 s), ``scipy.interpolate`` (its own
spline paths; with it scipy.special, scipy.optimize, scipy.linalg: ~0.3 s) and ``scipy.sparse``
(its ECOS solver wrapper, ~0.2 s). Those are stand-ins while toppra imports
(:func:`_import_toppra_alone`), so a fresh process times a path for ~0.05 s of imports.

The paths are this module's, in numpy: :class:`_CubicPath` is scipy's not-a-knot
``CubicSpline`` (what ``toppra.SplineInterpolator`` wraps) and :class:`_ShapePreservingPath`
scipy's ``PchipInterpolator``, computed with the same floating-point operations in the same
order (the tridiagonal solve as LAPACK's ``dgtsv``, which scipy calls), so the timings are
those of scipy's paths to the last bit (``tests/test_topp.py`` holds them equal). The solved
trajectory is sampled all at once (:class:`_ConstantAcceleration`, toppra's expressions), not
point by point as toppra does.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from typing import Any

import numpy as np

__all__ = [
    "rest_to_rest",
    "scipy_shape_preserving_path",
    "scipy_spline_path",
    "shape_preserving_path",
    "spline_path",
]


class _Deferred:
    """A name of a module not imported yet: a call or an attribute read imports the module."""

    def __init__(self, module: str, name: str) -> None:
        self._module, self._name = module, name

    def _real(self) -> Any:
        return getattr(importlib.import_module(self._module), self._name)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self._real()(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real(), name)


class _StandIn(types.ModuleType):
    """Stands for a module while toppra imports: a name read of it is a :class:`_Deferred`
    then, and the real module's afterwards (importing it)."""

    def __getattr__(self, name: str) -> object:
        if name.startswith("__"):
            raise AttributeError(name)  # the import machinery's probes
        if sys.modules.get(self.__name__) is self:
            return _Deferred(self.__name__, name)
        return getattr(importlib.import_module(self.__name__), name)


def _stand_ins() -> tuple[str, ...]:
    """The modules to stand in for during toppra's import: those not imported yet, and
    scipy.sparse only when no optional solver toppra would import (ECOS, CVXPY) is installed
    (they import it for real)."""
    names: list[str] = []
    if not any(n in sys.modules for n in ("matplotlib", "matplotlib.pyplot")):
        names += ["matplotlib", "matplotlib.pyplot"]
    if "scipy.interpolate" not in sys.modules:
        names.append("scipy.interpolate")
    solvers = any(importlib.util.find_spec(n) is not None for n in ("ecos", "cvxpy"))
    if "scipy.sparse" not in sys.modules and not solvers:
        names.append("scipy.sparse")
    return tuple(names)


def _import_toppra_alone() -> None:
    """Import toppra with stand-ins for the modules of :func:`_stand_ins`: toppra keeps them
    (they import the real module if ever used), later imports get the real modules."""
    if "toppra" in sys.modules:
        return
    import scipy  # the real package, whose submodules stand in

    names = _stand_ins()
    for name in names:
        sys.modules[name] = _StandIn(name)
    for name in names:
        parent, _, child = name.rpartition(".")
        if parent:
            setattr(sys.modules[parent], child, sys.modules[name])
    try:
        import toppra  # noqa: F401
    finally:
        for name in names:
            del sys.modules[name]
            parent, _, child = name.rpartition(".")
            holder = scipy if parent == "scipy" else None
            if holder is not None and isinstance(vars(holder).get(child), _StandIn):
                delattr(holder, child)  # the package's own lazy import serves it from now on


_import_toppra_alone()

import toppra  # noqa: E402
import toppra.algorithm  # noqa: E402
import toppra.constraint  # noqa: E402
from toppra.interpolator import AbstractGeometricPath  # noqa: E402


def _gtsv(dl: np.ndarray, d: np.ndarray, du: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve the tridiagonal system of sub-, main and super-diagonal ``dl`` (n-1,), ``d`` (n,),
    ``du`` (n-1,) for the right-hand sides ``b`` (n, k): LAPACK's ``dgtsv`` (Gaussian
    elimination with partial pivoting) step for step, so the result is scipy's bit for bit."""
    dl, d, du, b = dl.copy(), d.copy(), du.copy(), b.copy()
    n = len(d)
    for i in range(n - 1):
        last = i == n - 2  # dgtsv's last step keeps dl and du beyond the matrix as they are
        if abs(d[i]) >= abs(dl[i]):  # no row interchange
            if d[i] == 0.0:
                raise np.linalg.LinAlgError("singular tridiagonal system")
            fact = dl[i] / d[i]
            d[i + 1] = d[i + 1] - fact * du[i]
            b[i + 1] = b[i + 1] - fact * b[i]
            if not last:
                dl[i] = 0.0
        else:  # rows i and i + 1 interchanged; dl[i] holds the fill-in of the second band
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            if not last:
                dl[i] = du[i + 1]
                du[i + 1] = -fact * dl[i]
            du[i] = temp
            row = b[i].copy()
            b[i] = b[i + 1]
            b[i + 1] = row - fact * b[i + 1]
    if d[n - 1] == 0.0:
        raise np.linalg.LinAlgError("singular tridiagonal system")
    b[n - 1] = b[n - 1] / d[n - 1]
    if n > 1:
        b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i]
    return b


def _not_a_knot_slopes(x: np.ndarray, dx: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The derivatives (n, k) at the knots of the not-a-knot cubic spline through ``y``
    (n, k) over ``x`` (n,): scipy's ``CubicSpline`` (its expressions, in its order)."""
    n = len(x)
    dxr = dx[:, None]
    slope = np.diff(y, axis=0) / dxr
    if n == 2:  # a straight line (scipy takes the slope as both ends' derivative)
        return np.vstack([slope[0], slope[0]])
    if n == 3:  # the parabola through the three points (scipy's dense solve)
        A = np.array([[1.0, 1.0, 0.0], [dx[1], 2 * (dx[0] + dx[1]), dx[0]], [0.0, 1.0, 1.0]])
        b = np.vstack([2 * slope[0], 3 * (dxr[0] * slope[1] + dxr[1] * slope[0]), 2 * slope[1]])
        return np.linalg.solve(A, b)
    d = np.empty(n)
    du = np.empty(n - 1)
    dl = np.empty(n - 1)
    b = np.empty_like(y)
    d[1:-1] = 2 * (dx[:-1] + dx[1:])
    du[1:] = dx[:-1]
    dl[:-1] = dx[1:]
    b[1:-1] = 3 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])
    d[0] = dx[1]
    du[0] = x[2] - x[0]
    e = x[2] - x[0]
    b[0] = ((dxr[0] + 2 * e) * dxr[1] * slope[0] + dxr[0] ** 2 * slope[1]) / e
    d[-1] = dx[-2]
    dl[-1] = x[-1] - x[-3]
    e = x[-1] - x[-3]
    b[-1] = (dxr[-1] ** 2 * slope[-2] + (2 * e + dxr[-1]) * dxr[-2] * slope[-1]) / e
    return _gtsv(dl, d, du, b)


def _pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The derivatives (n, k) at the knots of the PCHIP interpolant of ``y`` (n, k) over
    ``x`` (n,): scipy's ``PchipInterpolator`` (Fritsch–Carlson: the weighted harmonic mean
    of the neighbouring slopes, zero where they differ in sign, Moler's ends)."""
    xv = x[:, None]
    hk = xv[1:] - xv[:-1]
    mk = (y[1:] - y[:-1]) / hk
    if len(y) == 2:
        return np.vstack([mk[0], mk[0]])
    smk = np.sign(mk)
    condition = (smk[1:] != smk[:-1]) | (mk[1:] == 0) | (mk[:-1] == 0)
    w1 = 2 * hk[1:] + hk[:-1]
    w2 = hk[1:] + 2 * hk[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):  # the excluded rows divide by 0
        whmean = (w1 / mk[:-1] + w2 / mk[1:]) / (w1 + w2)
    dk = np.zeros_like(y)
    dk[1:-1][~condition] = 1.0 / whmean[~condition]
    dk[0] = _pchip_end(hk[0], hk[1], mk[0], mk[1])
    dk[-1] = _pchip_end(hk[-1], hk[-2], mk[-1], mk[-2])
    return dk


def _pchip_end(h0: np.ndarray, h1: np.ndarray, m0: np.ndarray, m1: np.ndarray) -> np.ndarray:
    """A PCHIP end's derivative: the one-sided three-point estimate, kept to the data's shape."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    mask = np.sign(d) != np.sign(m0)
    mask2 = (np.sign(m0) != np.sign(m1)) & (np.abs(d) > 3.0 * np.abs(m0))
    mmm = (~mask) & mask2
    d[mask] = 0.0
    d[mmm] = 3.0 * m0[mmm]
    return d


class _HermitePath(AbstractGeometricPath):  # type: ignore[misc]
    """A piecewise cubic joint path through rows ``q`` (M, 7) [rad] over ``s`` (M,) [rad] with
    the given derivatives at the rows, evaluated as scipy's ``PPoly`` (and its derivatives)
    evaluates: the local coefficients ``c`` (4, M-1, 7), summed from the constant term up."""

    def __init__(self, s: np.ndarray, q: np.ndarray, dq: np.ndarray) -> None:
        self._s = np.asarray(s, dtype=float)
        self._q = np.asarray(q, dtype=float)
        dxr = np.diff(self._s)[:, None]
        slope = np.diff(self._q, axis=0) / dxr
        t = (dq[:-1] + dq[1:] - 2 * slope) / dxr
        c = np.stack((t / dxr, (slope - dq[:-1]) / dxr - t, dq[:-1], self._q[:-1]))
        first = c[:-1] * np.array([3.0, 2.0, 1.0])[:, None, None]  # PPoly.derivative()
        self._pieces = (c, first, first[:-1] * np.array([2.0, 1.0])[:, None, None])

    def __call__(self, path_positions: np.ndarray | float, order: int = 0) -> np.ndarray:
        if order not in (0, 1, 2):
            raise ValueError(f"Invalid order {order}")
        c = self._pieces[order]
        at = np.asarray(path_positions, dtype=float)
        flat = at.ravel()
        # The piece of each point: s[i] <= point < s[i+1], the last closed, the ends extended.
        i = np.clip(np.searchsorted(self._s, flat, side="right") - 1, 0, len(self._s) - 2)
        h = (flat - self._s[i])[:, None]
        value = 0.0 + c[-1, i]
        power = h
        for k in range(len(c) - 2, -1, -1):
            value = value + c[k, i] * power
            if k:
                power = power * h
        return value.reshape((*at.shape, self._q.shape[1]))

    @property
    def dof(self) -> int:
        return int(self._q.shape[1])

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([self._s[0], self._s[-1]])


def spline_path(s: np.ndarray, q: np.ndarray) -> AbstractGeometricPath:
    """The not-a-knot cubic spline through the rows ``q`` (M, 7) [rad] over ``s`` (M,) [rad]
    (M ≥ 2, ``s`` increasing): ``toppra.SplineInterpolator(s, q)``'s path, without scipy."""
    s, q = np.asarray(s, dtype=float), np.asarray(q, dtype=float)
    return _HermitePath(s, q, _not_a_knot_slopes(s, np.diff(s), q))


def shape_preserving_path(s: np.ndarray, q: np.ndarray) -> AbstractGeometricPath:
    """The PCHIP path through the rows (M ≥ 2): per joint monotone between consecutive rows,
    so it never goes beyond the rows it joins (a cubic spline overshoots where the planner
    saturated a joint at its limit, and the playback would leave the joint limits); C¹,
    which is what TOPP-RA needs. scipy's ``PchipInterpolator``'s path, without scipy."""
    s, q = np.asarray(s, dtype=float), np.asarray(q, dtype=float)
    return _HermitePath(s, q, _pchip_slopes(s, q))


def scipy_spline_path(s: np.ndarray, q: np.ndarray) -> AbstractGeometricPath:
    """:func:`spline_path` through scipy (``toppra.SplineInterpolator``): the reference the
    tests hold it to (imports scipy.interpolate)."""
    return toppra.SplineInterpolator(s, q)


def scipy_shape_preserving_path(s: np.ndarray, q: np.ndarray) -> AbstractGeometricPath:
    """:func:`shape_preserving_path` through scipy's ``PchipInterpolator``: the reference the
    tests hold it to (imports scipy.interpolate)."""
    from scipy.interpolate import PchipInterpolator

    class _Pchip(AbstractGeometricPath):  # type: ignore[misc]
        def __init__(self) -> None:
            first = PchipInterpolator(s, q, axis=0)
            self._pieces = (first, first.derivative(1), first.derivative(2))

        def __call__(self, path_positions: np.ndarray | float, order: int = 0) -> np.ndarray:
            return np.asarray(self._pieces[order](path_positions))

        @property
        def dof(self) -> int:
            return int(np.shape(q)[1])

        @property
        def path_interval(self) -> np.ndarray:
            return np.array([s[0], s[-1]])

    return _Pchip()


def rest_to_rest(
    path: AbstractGeometricPath, grid: np.ndarray, v_max: np.ndarray, a_max: np.ndarray
) -> tuple[Any, np.ndarray] | None:
    """TOPP-RA's fastest ``ṡ(s)`` from rest to rest along ``path`` on ``grid`` under the
    joint velocity [rad/s] and acceleration [rad/s²] limits (7,): the trajectory (a callable
    of time [s]) and ``ṡ`` at the grid points; ``None`` when TOPP-RA finds none."""
    problem = toppra.algorithm.TOPPRA(
        [
            toppra.constraint.JointVelocityConstraint(np.column_stack([-v_max, v_max])),
            toppra.constraint.JointAccelerationConstraint(np.column_stack([-a_max, a_max])),
        ],
        path,
        gridpoints=grid,
        parametrizer="ParametrizeConstAccel",
    )
    trajectory = problem.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        return None
    return _ConstantAcceleration(trajectory), np.asarray(problem.problem_data.sd_vec, dtype=float)


class _ConstantAcceleration:
    """TOPP-RA's trajectory (toppra's ``ParametrizeConstAccel``: constant path acceleration
    between grid points) evaluated at many times at once, with toppra's expressions in its
    order (toppra evaluates point by point in Python: ~10 ms for a playback of 2 000 rows)."""

    def __init__(self, trajectory: Any) -> None:
        # toppra 0.6.10's (pinned) parametrisation: knot times, path positions, ṡ, s̈.
        self._path = trajectory._path
        self._t = np.asarray(trajectory._ts, dtype=float)
        self._s = np.asarray(trajectory._ss, dtype=float)
        self._sd = np.asarray(trajectory._velocities, dtype=float)
        self._sdd = np.asarray(trajectory._us, dtype=float)
        self.duration = float(trajectory.duration)

    def __call__(self, times: np.ndarray) -> np.ndarray:
        """The joint rows (N, 7) [rad] at ``times`` (N,) [s] from the start."""
        i = np.searchsorted(self._t, times, side="right") - 1
        i[i == len(self._sdd)] -= 1  # at or past the end: the last piece
        dt = times - self._t[i]
        s = self._s[i] + dt * self._sd[i] + 0.5 * dt**2 * self._sdd[i]
        return np.asarray(self._path(s))
