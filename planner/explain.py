"""Why a plan failed, in words for people (the scene's status line, the API's ``reason``).

The planner's own messages name iteration counts and goal indices ("goal pose 0: no
convergence within 606 iterations"); these say what the arm could not do, where along the
pour, and which joint stopped it ("the arm cannot reach the first pose of the pour from here
(joint w1 at its limit)"). The words for the checks of each task kind come from its rules
(:mod:`planner.tasks.pour`, :mod:`planner.tasks.scoop`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.motion import StopReason
from planner.robot import JOINT_LOWER, JOINT_NAMES, JOINT_UPPER
from planner.tasks.rules import rules_for
from planner.transfer import PlanReport

__all__ = ["AT_LIMIT_RAD", "failure_reasons", "joints_at_limits", "pose_ordinal"]

# A joint this close to a limit counts as stopped by it [rad].
AT_LIMIT_RAD = 1e-3


def joints_at_limits(q: np.ndarray, tol_rad: float = AT_LIMIT_RAD) -> tuple[str, ...]:
    """Short names (``"w1"``) of the joints of ``q`` (7,) [rad] at a limit, in joint order."""
    q = np.asarray(q, dtype=float).reshape(7)
    at = (q <= JOINT_LOWER + tol_rad) | (q >= JOINT_UPPER - tol_rad)
    return tuple(
        name.removeprefix("left_") for name, hit in zip(JOINT_NAMES, at, strict=True) if hit
    )


def pose_ordinal(index: int, count: int, task: str = "pour") -> str:
    """``"the first pose"``, ``"the last pose"`` or ``"pose 3 of 7"`` of the ``task``
    (``"pour"``, ``"scoop"``)."""
    if index <= 0:
        return f"the first pose of the {task}"
    if index >= count - 1:
        return f"the last pose of the {task}"
    return f"pose {index + 1} of {count} of the {task}"


def _joint_clause(joints: Sequence[str]) -> str:
    if not joints:
        return ""
    if len(joints) == 1:
        return f" (joint {joints[0]} at its limit)"
    return f" (joints {', '.join(joints)} at their limits)"


def failure_reasons(
    report: PlanReport,
    q_last: np.ndarray | None = None,
    goal_index: int | None = None,
    goal_count: int | None = None,
) -> tuple[str, ...]:
    """Every failed check of a plan as a sentence for a person; empty when it passed.

    Args:
        report: The plan's report.
        q_last: Last row of the joint path (7,) [rad], to name joints stopped at a limit.
        goal_index: Guiding pose the arm was heading to when it stopped
            (``path.segment[-1]`` of the plan document).
        goal_count: Guiding poses of the plan.
    """
    reasons: list[str] = []
    if not report.reached_goal:
        where = (
            pose_ordinal(goal_index, goal_count, report.task)
            if goal_index is not None and goal_count is not None
            else f"every pose of the {report.task}"
        )
        joints = joints_at_limits(q_last) if q_last is not None else ()
        status = StopReason(report.status)
        if status is StopReason.JOINT_LIMIT or joints:
            why = _joint_clause(joints)
        elif status is StopReason.NO_PROGRESS:
            why = " (the hand stops short of it)"
        else:
            why = " (the hand does not settle on it)"
        sentence = f"the arm cannot reach {where} from here{why}"
        if "no other arm configuration" in report.message:
            sentence += "; no other arm posture helped"
        reasons.append(sentence)
        return tuple(reasons)  # the other checks of a path that stops early say little
    reasons += rules_for(report.task).failure_reasons(report)
    return tuple(reasons)
