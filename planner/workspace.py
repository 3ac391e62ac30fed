"""Where a new task may be asked for: the passive on the table in reach, a pouring tilt that
means something.

:func:`check_task` is what every caller of the planner that takes requests from people (the
REST API, the 3D scene, the feasibility map) checks before planning; the planner itself
plans any upright passive within reach (:class:`~planner.transfer.TaskInstance`).
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import InvalidInputError
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M

__all__ = [
    "TABLE_Z_TOLERANCE_M",
    "TILT_THRESHOLD_RANGE_DEG",
    "OffTableError",
    "check_passive_on_table",
    "check_task",
    "check_tilt_threshold",
]

# A passive base this far above or below the table surface is not standing on it [m].
TABLE_Z_TOLERANCE_M = 0.01
# A pouring tilt from vertical must lie strictly inside this range [deg]: 0° pours upright,
# 180° never.
TILT_THRESHOLD_RANGE_DEG: tuple[float, float] = (0.0, 180.0)


class OffTableError(InvalidInputError):
    """The passive container does not stand on the table inside the workspace."""


def check_passive_on_table(T_world_passive: np.ndarray) -> None:
    """Raise :class:`OffTableError` unless the passive's base stands on the table in reach.

    The base origin must lie in :data:`~planner.robot.PASSIVE_WORKSPACE_X_M` ×
    :data:`~planner.robot.PASSIVE_WORKSPACE_Y_M` and within :data:`TABLE_Z_TOLERANCE_M` of
    the table surface (z = :data:`~planner.robot.TABLE_Z_M`).
    """
    T = np.asarray(T_world_passive, dtype=float)
    x, y, z = (float(v) for v in T[:3, 3])
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise OffTableError(
            f"passive pose (x, y) = ({x:.3f}, {y:.3f}) m is off the table workspace: "
            f"x must be in [{x0}, {x1}] m and y in [{y0}, {y1}] m"
        )
    if abs(z - TABLE_Z_M) > TABLE_Z_TOLERANCE_M:
        raise OffTableError(f"passive base z = {z:.3f} m is not on the table (z = {TABLE_Z_M} m)")


def check_tilt_threshold(tilt_threshold_deg: object) -> None:
    """Raise :class:`~planner.errors.InvalidInputError` unless the tilt is a finite number of
    degrees inside :data:`TILT_THRESHOLD_RANGE_DEG` (bounds excluded)."""
    tilt = tilt_threshold_deg
    lo, hi = TILT_THRESHOLD_RANGE_DEG
    if not isinstance(tilt, int | float) or not (math.isfinite(tilt) and lo < tilt < hi):
        raise InvalidInputError(
            f"tilt threshold must be a number of degrees in ({lo:g}, {hi:g}), got {tilt!r}"
        )


def check_task(T_world_passive: np.ndarray, tilt_threshold_deg: object) -> None:
    """Both checks of a request: the tilt threshold, then the passive on the table.

    Raises:
        InvalidInputError: A bad threshold.
        OffTableError: The passive is off the table or out of the workspace.
    """
    check_tilt_threshold(tilt_threshold_deg)
    check_passive_on_table(T_world_passive)
