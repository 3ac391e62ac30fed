"""Task kinds: what a demonstration does with its two objects.

The paper's method transfers tasks whose success depends on critical locations of two objects;
each kind names its motion-transfer frames, its checks and its words for people. Pouring is
the paper's main example, scooping its second (the C-frame at the tip of the spoon).
"""

from __future__ import annotations

from enum import StrEnum

from planner.errors import parse_choice

__all__ = ["COMPLETION_FIELDS", "TaskKind"]


class TaskKind(StrEnum):
    POUR = "pour"
    SCOOP = "scoop"

    @classmethod
    def parse(cls, value: TaskKind | str) -> TaskKind:
        """The kind called ``value``.

        Raises:
            InvalidInputError: No such kind; the message lists the valid ones.
        """
        return parse_choice(cls, value, "task")


# The :class:`~planner.transfer.PlanReport` fields that say a plan did its task, per kind
# (every one must be true; the rules of each kind in :mod:`planner.tasks.pour` and
# :mod:`planner.tasks.scoop` fill them).
COMPLETION_FIELDS: dict[TaskKind, tuple[str, ...]] = {
    TaskKind.POUR: ("pours_in",),
    TaskKind.SCOOP: ("tip_enters", "carried_level"),
}
