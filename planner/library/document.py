"""A library plan as a plan document (:class:`planner.document.PlanDocument`): the plan's
document with the recording it used in ``demonstration`` and a ``library`` section (every
attempt in rank order, why each was or was not taken) — one serialiser for the CLI and the
REST API."""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

from planner.defaults import PLAYBACK_SPEED_FRACTION
from planner.document import AttemptSection, LibrarySection, PlanDocument, plan_document
from planner.library.plan import LibraryAttempt, LibraryPlan

if TYPE_CHECKING:
    from planner.timing import Timing

__all__ = [
    "attempt_section",
    "library_plan_document",
    "library_plan_to_dict",
]


def attempt_section(attempt: LibraryAttempt) -> AttemptSection:
    """One attempt: the recording, its ranking, what became of it and why."""
    r = attempt.ranking
    return AttemptSection(
        demonstration=attempt.demonstration,
        rank=r.rank,
        distance=round(r.distance, 6) if math.isfinite(r.distance) else None,
        region_success=r.region_success,
        cost=r.cost,
        is_pour=r.is_pour,
        outcome=attempt.outcome.value,
        failure=attempt.failure.value,
        reason=attempt.reason,
        taken=attempt.taken,
        max_candidates=attempt.max_candidates,
        report=attempt.report,
    )


def library_plan_document(
    lp: LibraryPlan,
    include_path: bool = True,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
    timing: Timing | None = None,
) -> PlanDocument:
    """The plan's document, ``demonstration`` = the recording used, plus ``library``:
    ``passed``, ``reason`` (``None`` when it passed), ``plans_computed``,
    ``planning_time_s`` and ``attempts`` (:func:`attempt_section`, in rank order).
    ``timing`` is the plan's path timed at ``speed_fraction``, if the caller has it."""
    doc = plan_document(lp.plan, include_path, speed_fraction, timing)
    library = LibrarySection(
        passed=lp.passed,
        reason=lp.reason,
        plans_computed=lp.plans_computed,
        planning_time_s=lp.planning_time_s,
        attempts=tuple(attempt_section(a) for a in lp.attempts),
    )
    return dataclasses.replace(doc, demonstration=lp.demonstration, library=library)


def library_plan_to_dict(
    lp: LibraryPlan,
    include_path: bool = True,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
    timing: Timing | None = None,
) -> dict[str, Any]:
    """:meth:`~planner.document.PlanDocument.to_json_dict` of :func:`library_plan_document`."""
    return library_plan_document(lp, include_path, speed_fraction, timing).to_json_dict()
