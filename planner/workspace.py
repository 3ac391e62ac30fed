"""Where a new task may be asked for: the passive standing on the table in reach.

:func:`check_passive_on_table` is what every caller of the planner that takes requests from
people (the REST API, the 3D scene, the feasibility map, the command line through
:class:`planner.options.PassivePlacement`) checks before planning; the planner itself plans
any upright passive within reach (:class:`~planner.transfer.TaskInstance`). The options a
request may tune, the tilt threshold's range among them, are :mod:`planner.options`.
"""

from __future__ import annotations

import numpy as np

from planner.errors import InvalidInputError
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M

__all__ = [
    "TABLE_Z_TOLERANCE_M",
    "OffTableError",
    "check_passive_on_table",
    "check_passive_xy",
]

# A passive base this far above or below the table surface is not standing on it [m].
TABLE_Z_TOLERANCE_M = 0.01


class OffTableError(InvalidInputError):
    """The passive container does not stand on the table inside the workspace."""


def check_passive_xy(x_m: float, y_m: float) -> None:
    """Raise :class:`OffTableError` unless (x, y) [m] of the passive's base lies in
    :data:`~planner.robot.PASSIVE_WORKSPACE_X_M` × :data:`~planner.robot.PASSIVE_WORKSPACE_Y_M`
    (bounds included; NaN lies nowhere)."""
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    if not (x0 <= x_m <= x1 and y0 <= y_m <= y1):
        raise OffTableError(
            f"passive pose (x, y) = ({x_m:.3f}, {y_m:.3f}) m is off the table workspace: "
            f"x must be in [{x0}, {x1}] m and y in [{y0}, {y1}] m"
        )


def check_passive_on_table(T_world_passive: np.ndarray) -> None:
    """Raise :class:`OffTableError` unless the passive's base stands on the table in reach.

    The base origin must pass :func:`check_passive_xy` and lie within
    :data:`TABLE_Z_TOLERANCE_M` of the table surface (z = :data:`~planner.robot.TABLE_Z_M`).
    """
    T = np.asarray(T_world_passive, dtype=float)
    x, y, z = (float(v) for v in T[:3, 3])
    check_passive_xy(x, y)
    if not abs(z - TABLE_Z_M) <= TABLE_Z_TOLERANCE_M:
        raise OffTableError(f"passive base z = {z:.3f} m is not on the table (z = {TABLE_Z_M} m)")
