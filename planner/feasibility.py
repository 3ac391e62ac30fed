"""Where on the table a transfer works: a grid of passive positions, each planned and
classified (the lab's grid search for a feasible x, y, as a map).

The pure part of the feasibility map: the grid (:func:`grid_positions`), the outcome of one
plan (:func:`classify`), one cell planned (:func:`plan_cell`), a whole map
(:func:`feasibility_map`) and the nearest cell of an outcome (:func:`nearest_cell`). The
server splits a map over its worker pool cell by cell; the outcome is the same.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from planner.containers import Container
from planner.errors import InvalidInputError
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, BaxterLeftArm
from planner.tools import Tool
from planner.transfer import (
    Method,
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
)

__all__ = [
    "DEFAULT_GRID",
    "MAX_GRID_SIDE",
    "Cell",
    "Outcome",
    "classify",
    "feasibility_map",
    "grid_positions",
    "nearest_cell",
    "plan_cell",
]

DEFAULT_GRID = (10, 10)  # cells along x and y
MAX_GRID_SIDE = 40


class Outcome(StrEnum):
    """What a plan with the passive in a cell does (the map's green / amber / red)."""

    PASSES = "passes"  # every check passes (green)
    FAILS_CHECKS = "fails_checks"  # reaches every guiding pose, but collides or spills (amber)
    UNREACHABLE = "unreachable"  # the arm cannot reach the guiding poses (red)


@dataclass(frozen=True)
class Cell:
    """One planned cell of a map.

    Attributes:
        x: Passive base x [m].
        y: Passive base y [m].
        outcome: What the plan there does.
        report: The plan's report.
        q_last: Last row of the plan's joint path (7,) [rad] (names joints at a limit).
        goal_index: Guiding pose the arm was heading to last.
        goal_count: Guiding poses of the plan.
    """

    x: float
    y: float
    outcome: Outcome
    report: PlanReport
    q_last: np.ndarray
    goal_index: int
    goal_count: int


def classify(report: PlanReport) -> Outcome:
    """Green when every check passes, amber when reached but colliding or spilling, else red."""
    if report.passed:
        return Outcome.PASSES
    if report.reached_goal:
        return Outcome.FAILS_CHECKS
    return Outcome.UNREACHABLE


def grid_positions(
    nx: int,
    ny: int,
    x_range_m: tuple[float, float] = PASSIVE_WORKSPACE_X_M,
    y_range_m: tuple[float, float] = PASSIVE_WORKSPACE_Y_M,
) -> np.ndarray:
    """Cell centres (nx · ny, 2) [m] of an nx × ny grid over the ranges, x fastest.

    Raises:
        InvalidInputError: A side is not a whole number in [1, :data:`MAX_GRID_SIDE`], or a
            range is empty.
    """
    for name, n in (("nx", nx), ("ny", ny)):
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_GRID_SIDE:
            raise InvalidInputError(
                f"grid {name} must be a whole number in [1, {MAX_GRID_SIDE}], got {n!r}"
            )
    (x0, x1), (y0, y1) = x_range_m, y_range_m
    if not (x0 < x1 and y0 < y1):
        raise InvalidInputError(f"grid ranges must not be empty, got x {x_range_m}, y {y_range_m}")
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def plan_cell(
    prepared: PreparedDemonstration,
    primary: Container,
    passive: Container,
    x: float,
    y: float,
    yaw: float,
    method: Method | str,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
    q_start: np.ndarray | None = None,
    tool: Tool | None = None,
) -> Cell:
    """Plan the transfer with the passive at (x, y) [m] turned by ``yaw`` [rad], classified
    (``tool``: a scoop's tool, default the demonstration's)."""
    instance = TaskInstance.on_table(primary, passive, x, y, yaw, q_start=q_start, tool=tool)
    plan = plan_transfer(prepared, instance, method, options, arm=arm)
    return Cell(
        x=float(x),
        y=float(y),
        outcome=classify(plan.report),
        report=plan.report,
        q_last=np.asarray(plan.q[-1], dtype=float).copy(),
        goal_index=int(plan.segment[-1]) if len(plan.segment) else 0,
        goal_count=len(plan.guiding_T_world_gripper),
    )


def feasibility_map(
    prepared: PreparedDemonstration,
    primary: Container,
    passive: Container,
    yaw: float,
    method: Method | str,
    grid: tuple[int, int] = DEFAULT_GRID,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
    q_start: np.ndarray | None = None,
    on_cell: Callable[[Cell], None] | None = None,
    cancelled: Callable[[], bool] = lambda: False,
) -> list[Cell]:
    """Every cell of ``grid`` = (nx, ny) over the passive's workspace, planned in order.

    ``on_cell`` sees each cell as it is done; when ``cancelled()`` turns true the cells done
    so far are returned.
    """
    if not math.isfinite(yaw):
        raise InvalidInputError(f"yaw must be a finite number of radians, got {yaw!r}")
    cells: list[Cell] = []
    for x, y in grid_positions(*grid):
        if cancelled():
            break
        cell = plan_cell(prepared, primary, passive, x, y, yaw, method, options, arm, q_start)
        cells.append(cell)
        if on_cell is not None:
            on_cell(cell)
    return cells


def nearest_cell(
    cells: Sequence[Cell], x: float, y: float, outcome: Outcome = Outcome.PASSES
) -> Cell | None:
    """The cell of ``outcome`` nearest to (x, y) [m], or ``None`` if there is none."""
    fitting = [c for c in cells if c.outcome is outcome]
    if not fitting:
        return None
    return min(fitting, key=lambda c: (c.x - x) ** 2 + (c.y - y) ** 2)
