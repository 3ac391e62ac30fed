"""What a study of each task kind counts and how its report speaks: the checks of a plan, in
the order the report lists them, and the words for the held object and the columns.

A plan *passes* when it reaches the goal and every check of its kind holds (the product's
:attr:`~planner.transfer.PlanReport.passed`, from the row's columns).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from planner.study.results import ResultRow
from planner.tasks import TaskKind

__all__ = ["POUR_STUDY", "SCOOP_STUDY", "StudyCheck", "StudyTask", "study_task"]


@dataclass(frozen=True)
class StudyCheck:
    """One check of a plan that reached the goal.

    Attributes:
        name: Short key (``tip_enters``), the results column it reads.
        title: Table heading (``tip reaches the contents``).
        words: What it means, one sentence for the report.
        holds: Whether a row passes it.
    """

    name: str
    title: str
    words: str
    holds: Callable[[ResultRow], bool]


@dataclass(frozen=True)
class StudyTask:
    """A task kind as a study sees it.

    Attributes:
        kind: The task kind.
        gerund: ``pouring``, ``scooping``.
        held: The held object (``primary``, ``tool``).
        columns: What the tables' columns are (``primary``, ``tool``).
        checks: The checks after reaching the goal, in report order.
    """

    kind: TaskKind
    gerund: str
    held: str
    columns: str
    checks: tuple[StudyCheck, ...]

    def passed(self, row: ResultRow) -> bool:
        """Reached the goal and passed every check of the kind."""
        return row.reached_goal and all(c.holds(row) for c in self.checks)


POUR_STUDY = StudyTask(
    kind=TaskKind.POUR,
    gerund="pouring",
    held="primary",
    columns="primary",
    checks=(
        StudyCheck(
            "collision_free",
            "collision-free",
            "the held primary never touches the passive",
            lambda r: r.collision_free,
        ),
        StudyCheck(
            "pours_in",
            "pours in",
            "the contents go into the passive (tilted past the threshold inside its rim)",
            lambda r: r.pours_in,
        ),
        StudyCheck(
            "table_collision_free",
            "table clear",
            "the held primary never goes into the table",
            lambda r: r.table_collision_free,
        ),
    ),
)

SCOOP_STUDY = StudyTask(
    kind=TaskKind.SCOOP,
    gerund="scooping",
    held="tool",
    columns="tool",
    checks=(
        StudyCheck(
            "tip_enters",
            "tip reaches the contents",
            "(a) the tool's tip goes down through the passive's opening, inside its wall, and "
            "below the contents' surface",
            lambda r: r.tip_enters,
        ),
        StudyCheck(
            "collision_free",
            "no wall or bottom hit",
            "(b) the tool (bowl and handle) never penetrates the passive's wall or bottom (the "
            "cavity is free space)",
            lambda r: r.collision_free,
        ),
        StudyCheck(
            "carried_level",
            "carried level",
            "(c) from leaving the contents to the end the bowl's axis stays within the level "
            "tolerance of vertical, so nothing falls out",
            lambda r: r.carried_level,
        ),
        StudyCheck(
            "table_collision_free",
            "table clear",
            "(d) the tool never goes into the table",
            lambda r: r.table_collision_free,
        ),
    ),
)

_BY_KIND = {TaskKind.POUR: POUR_STUDY, TaskKind.SCOOP: SCOOP_STUDY}


def study_task(kind: TaskKind | str) -> StudyTask:
    """The study's view of the task ``kind``."""
    return _BY_KIND[TaskKind.parse(kind)]
