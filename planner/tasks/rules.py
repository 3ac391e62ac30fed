"""The rules of each task kind, by kind."""

from __future__ import annotations

from planner.tasks import TaskKind
from planner.tasks.base import TaskRules
from planner.tasks.pour import POUR
from planner.tasks.scoop import SCOOP

__all__ = ["rules_for"]

_RULES: dict[TaskKind, TaskRules] = {TaskKind.POUR: POUR, TaskKind.SCOOP: SCOOP}


def rules_for(kind: TaskKind | str) -> TaskRules:
    """The rules of the task ``kind``.

    Raises:
        InvalidInputError: No such kind; the message lists the valid ones.
    """
    return _RULES[TaskKind.parse(kind)]
