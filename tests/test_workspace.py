"""planner.workspace: where a task may be asked for (the passive on the table, the tilt)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import InvalidInputError
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M
from planner.workspace import (
    TABLE_Z_TOLERANCE_M,
    OffTableError,
    check_passive_on_table,
    check_task,
    check_tilt_threshold,
)


def _at(x: float, y: float, z: float = TABLE_Z_M) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def test_the_workspace_corners_are_on_the_table_and_just_outside_is_not() -> None:
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    for x, y in [(x0, y0), (x0, y1), (x1, y0), (x1, y1)]:
        check_passive_on_table(_at(x, y))
    for x, y in [(x0 - 1e-3, y0), (x1 + 1e-3, y1), (x0, y0 - 1e-3), (x1, y1 + 1e-3)]:
        with pytest.raises(OffTableError, match="off the table workspace"):
            check_passive_on_table(_at(x, y))


def test_a_passive_above_or_below_the_table_is_refused() -> None:
    x, y = np.mean(PASSIVE_WORKSPACE_X_M), np.mean(PASSIVE_WORKSPACE_Y_M)
    check_passive_on_table(_at(x, y, TABLE_Z_M + 0.9 * TABLE_Z_TOLERANCE_M))
    for dz in (1.5 * TABLE_Z_TOLERANCE_M, -1.5 * TABLE_Z_TOLERANCE_M):
        with pytest.raises(OffTableError, match="not on the table"):
            check_passive_on_table(_at(x, y, TABLE_Z_M + dz))
    assert issubclass(OffTableError, InvalidInputError)  # a 4xx for the API


@pytest.mark.parametrize("tilt", [0.0, 180.0, -5.0, math.nan, math.inf, "40", None])
def test_a_tilt_outside_the_open_range_is_refused(tilt: object) -> None:
    with pytest.raises(InvalidInputError, match=r"tilt threshold must be .* in \(0, 180\)"):
        check_tilt_threshold(tilt)


def test_check_task_checks_the_tilt_first_then_the_table() -> None:
    x, y = np.mean(PASSIVE_WORKSPACE_X_M), np.mean(PASSIVE_WORKSPACE_Y_M)
    check_task(_at(x, y), 40)
    with pytest.raises(OffTableError):
        check_task(_at(0.0, 0.0), 40.0)
    with pytest.raises(InvalidInputError, match="tilt"):
        check_task(_at(0.0, 0.0), 180.0)
