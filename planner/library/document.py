"""A library plan as JSON-ready data: the plan document of :func:`planner.export.plan_to_dict`
with the recording it used in ``demonstration`` and a ``library`` section (every attempt in
rank order, why each was or was not taken) — one serialiser for the CLI and the REST API."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from planner.defaults import PLAYBACK_SPEED_FRACTION
from planner.export import plan_to_dict
from planner.library.plan import LibraryAttempt, LibraryPlan

__all__ = ["attempt_to_dict", "library_plan_to_dict"]


def attempt_to_dict(attempt: LibraryAttempt) -> dict[str, Any]:
    """One attempt: the recording, its ranking, what became of it and why."""
    r = attempt.ranking
    report = attempt.report
    return {
        "demonstration": attempt.demonstration,
        "rank": r.rank,
        "distance": round(r.distance, 6) if math.isfinite(r.distance) else None,
        "region_success": r.region_success,
        "cost": r.cost,
        "is_pour": r.is_pour,
        "outcome": attempt.outcome.value,
        "failure": attempt.failure.value,
        "reason": attempt.reason,
        "taken": attempt.taken,
        "max_candidates": attempt.max_candidates,
        "report": (
            {**dataclasses.asdict(report), "colliding_steps": list(report.colliding_steps)}
            if report is not None
            else None
        ),
    }


def library_plan_to_dict(
    lp: LibraryPlan,
    include_path: bool = True,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
) -> dict[str, Any]:
    """The plan document, ``demonstration`` = the recording used, plus ``library``:
    ``passed``, ``reason`` (``None`` when it passed), ``plans_computed``,
    ``planning_time_s`` and ``attempts`` (:func:`attempt_to_dict`, in rank order)."""
    doc = plan_to_dict(lp.plan, include_path=include_path, speed_fraction=speed_fraction)
    doc["demonstration"] = lp.demonstration
    doc["library"] = {
        "passed": lp.passed,
        "reason": lp.reason,
        "plans_computed": lp.plans_computed,
        "planning_time_s": lp.planning_time_s,
        "attempts": [attempt_to_dict(a) for a in lp.attempts],
    }
    return doc
