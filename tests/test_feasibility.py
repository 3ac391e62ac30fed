"""The feasibility map's pure part: the grid, the outcome of a plan, the nearest cell."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import assert_arrays_close

from planner.errors import InvalidInputError
from planner.feasibility import (
    Cell,
    Outcome,
    classify,
    feasibility_map,
    grid_positions,
    nearest_cell,
)
from planner.presets import get_preset
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, BaxterLeftArm
from planner.transfer import PreparedDemonstration, TaskInstance, plan_transfer


def test_grid_cells_tile_the_workspace() -> None:
    nx, ny = 4, 3
    cells = grid_positions(nx, ny)
    assert cells.shape == (nx * ny, 2)
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    dx, dy = (x1 - x0) / nx, (y1 - y0) / ny
    # Centres half a cell in from each edge, x fastest.
    assert_arrays_close(cells[0], [x0 + dx / 2, y0 + dy / 2])
    assert_arrays_close(cells[nx - 1], [x1 - dx / 2, y0 + dy / 2])
    assert_arrays_close(cells[-1], [x1 - dx / 2, y1 - dy / 2])
    assert np.all(np.diff(cells[:nx, 0]) > 0) and np.all(cells[:nx, 1] == cells[0, 1])


@pytest.mark.parametrize("grid", [(0, 3), (3, 41), (2.5, 2), (True, 2)])
def test_a_bad_grid_is_refused_by_name(grid: tuple[object, object]) -> None:
    with pytest.raises(InvalidInputError, match=r"grid n[xy]"):
        grid_positions(*grid)  # type: ignore[arg-type]


def test_outcome_follows_the_report(prepared1: PreparedDemonstration, arm: BaxterLeftArm) -> None:
    plan = plan_transfer(
        prepared1,
        TaskInstance.on_table(
            prepared1.demo.task.primary, prepared1.demo.task.passive, 0.9, 0.2, 0.0
        ),
        arm=arm,
    )
    r = plan.report
    assert r.passed and classify(r) is Outcome.PASSES
    assert classify(dataclasses.replace(r, collision_free=False)) is Outcome.FAILS_CHECKS
    assert classify(dataclasses.replace(r, pours_in=False)) is Outcome.FAILS_CHECKS
    assert classify(dataclasses.replace(r, table_collision_free=False)) is Outcome.FAILS_CHECKS
    assert classify(dataclasses.replace(r, reached_goal=False)) is Outcome.UNREACHABLE


def test_map_cells_are_the_plans_made_one_by_one(
    prepared1: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    """Every cell is what planning the passive at that spot gives, done independently."""
    can, tall = get_preset("tomato_soup_can").container, get_preset("master_chef_can").container
    seen: list[Cell] = []
    cells = feasibility_map(
        prepared1, can, tall, 0.3, "baseline", (3, 2), arm=arm, on_cell=seen.append
    )
    assert seen == cells and len(cells) == 6
    for cell in cells:
        again = plan_transfer(
            prepared1, TaskInstance.on_table(can, tall, cell.x, cell.y, 0.3), "baseline", arm=arm
        )
        assert cell.report.reached_goal == again.report.reached_goal
        assert cell.report.passed == again.report.passed
        assert cell.outcome is classify(again.report)
        assert_arrays_close(cell.q_last, again.q[-1])


def test_map_stops_when_cancelled(prepared1: PreparedDemonstration, arm: BaxterLeftArm) -> None:
    task = prepared1.demo.task
    done: list[Cell] = []
    cells = feasibility_map(
        prepared1,
        task.primary,
        task.passive,
        0.0,
        "cframe",
        (4, 4),
        arm=arm,
        on_cell=done.append,
        cancelled=lambda: len(done) >= 3,
    )
    assert len(cells) == 3


def _cell(x: float, y: float, outcome: Outcome, report: object) -> Cell:
    return Cell(x, y, outcome, report, np.zeros(7), 0, 1)  # type: ignore[arg-type]


def test_nearest_cell_of_an_outcome() -> None:
    cells = [
        _cell(0.8, 0.0, Outcome.PASSES, None),
        _cell(0.9, 0.1, Outcome.UNREACHABLE, None),
        _cell(1.0, 0.3, Outcome.PASSES, None),
    ]
    assert nearest_cell(cells, 0.95, 0.25) is cells[2]
    assert nearest_cell(cells, 0.75, 0.0) is cells[0]
    assert nearest_cell(cells, 0.9, 0.1, Outcome.FAILS_CHECKS) is None
