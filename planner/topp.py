"""TOPP-RA for :mod:`planner.timing`: the joint paths and the rest-to-rest solve.

Apart because toppra's import brings scipy.interpolate (and with it scipy.optimize,
scipy.special, scipy.fft: ~0.3 s of start-up): :mod:`planner.timing` (the :class:`Timing` type,
the limits) imports this module only when it parametrises a path.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import Any

import numpy as np

__all__ = ["rest_to_rest", "shape_preserving_path", "spline_path"]


class _LazyModule(types.ModuleType):
    """Stands for a module and imports the real one on first attribute access."""

    def __getattr__(self, name: str) -> object:
        if name.startswith("__") or sys.modules.get(self.__name__) is self:
            raise AttributeError(name)  # the import machinery's probes, while standing in
        return getattr(importlib.import_module(self.__name__), name)


def _import_toppra_without_pyplot() -> None:
    """Import toppra without matplotlib (~0.4 s): toppra imports ``matplotlib.pyplot`` at
    import time for plotting methods this module never calls. During the import, stand-ins
    take the place of ``matplotlib`` and ``matplotlib.pyplot``; toppra keeps its stand-in
    (which imports the real pyplot if ever used), and later imports get the real modules."""
    names = ("matplotlib", "matplotlib.pyplot")
    if "toppra" in sys.modules or any(n in sys.modules for n in names):
        return
    for name in names:
        sys.modules[name] = _LazyModule(name)
    sys.modules["matplotlib"].pyplot = sys.modules["matplotlib.pyplot"]  # type: ignore[attr-defined]
    try:
        import toppra  # noqa: F401
    finally:
        for name in names:
            del sys.modules[name]


_import_toppra_without_pyplot()

import toppra  # noqa: E402
import toppra.algorithm  # noqa: E402
import toppra.constraint  # noqa: E402
from scipy.interpolate import PchipInterpolator  # noqa: E402
from toppra.interpolator import AbstractGeometricPath  # noqa: E402


class _ShapePreservingPath(AbstractGeometricPath):  # type: ignore[misc]
    """The joint path for TOPP-RA: a PCHIP interpolant of the rows over ``s``.

    Per joint it is monotone between consecutive rows, so it never goes beyond the rows it
    joins (a cubic spline overshoots where the planner saturated a joint at its limit, and
    the playback would leave the joint limits); it is C¹, which is what TOPP-RA needs.
    """

    def __init__(self, s: np.ndarray, q: np.ndarray) -> None:
        self._s = s
        self._q = q
        self._pieces = [PchipInterpolator(s, q, axis=0)]
        self._pieces += [self._pieces[0].derivative(k) for k in (1, 2)]

    def __call__(self, path_positions: np.ndarray | float, order: int = 0) -> np.ndarray:
        return np.asarray(self._pieces[order](path_positions))

    @property
    def dof(self) -> int:
        return int(self._q.shape[1])

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([self._s[0], self._s[-1]])


def spline_path(s: np.ndarray, q: np.ndarray) -> AbstractGeometricPath:
    """The cubic spline through the rows ``q`` (M, 7) [rad] over ``s`` (M,) [rad]."""
    return toppra.SplineInterpolator(s, q)


def shape_preserving_path(s: np.ndarray, q: np.ndarray) -> AbstractGeometricPath:
    """The PCHIP path through the rows (see :class:`_ShapePreservingPath`)."""
    return _ShapePreservingPath(s, q)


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
    return trajectory, np.asarray(problem.problem_data.sd_vec, dtype=float)
