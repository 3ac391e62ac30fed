"""How many demonstrations a workspace needs: recordings chosen greedily by the certified
coverage they add, from the rows of one evaluation (no re-planning).

The library plan of a sub-library is replayed from the rows: its recordings in the rank order
each row recorded (the ranking's key is per recording, so a sub-library keeps the full one's
relative order), the first ``max_recordings`` of them tried, passed when any passes. With
the default plan budget (never cutting a recording's own search short) this is exactly what
:func:`~planner.library.plan.plan_from_library` does with that sub-library.

Greedy step: add the recording that most raises the mean lower bound over the regions, then
the instances passed, then the earlier name. Then, with the target ``p_lower ≥ target``:

- **keep** — the recordings up to the last one that still raised the mean bound or the
  instances passed;
- **redo** — the others that pass fewer than :data:`REDO_BELOW` of all instances on their
  own: a poor recording (record it again, e.g. with a fuller pour, or drop it);
- **drop** — the others: every instance they pass is passed by the kept ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from planner.library.bounds import BoundMethod
from planner.library.coverage import coverage_from_rows
from planner.library.regions import RegionGrid
from planner.library.results import InstanceRow, RecordingResult

__all__ = [
    "DEFAULT_TARGET",
    "REDO_BELOW",
    "Selection",
    "SelectionStep",
    "greedy_selection",
    "sublibrary_rows",
]

REDO_BELOW = 0.25
DEFAULT_TARGET = 0.8  # the lab's ε = 0.2: a region certified at success ≥ 0.8


@dataclass(frozen=True)
class SelectionStep:
    """The library after ``size`` greedy additions.

    Attributes:
        size: Recordings in the library.
        added: The recording added at this step ("" for the empty library).
        mean_p_lower: Mean of the regions' lower bounds.
        min_p_lower: Lowest region bound.
        certified: Regions with ``p_lower ≥ target``.
        passed: Instances passed over the whole workspace.
    """

    size: int
    added: str
    mean_p_lower: float
    min_p_lower: float
    certified: int
    passed: int


@dataclass(frozen=True)
class Selection:
    """The greedy curve and the verdict on every recording (module docstring).

    Attributes:
        steps: Sizes 0 … len(library).
        target: The certification target of ``certified``.
        keep: Recordings to keep, in the order chosen.
        redo: Recordings to record again.
        drop: Recordings the kept ones make redundant.
        alone: Recording → fraction of all instances it passes on its own.
    """

    steps: tuple[SelectionStep, ...]
    target: float
    keep: tuple[str, ...]
    redo: tuple[str, ...]
    drop: tuple[str, ...]
    alone: dict[str, float]


def _replayed(row: InstanceRow, names: set[str], max_recordings: int) -> InstanceRow:
    """``row`` as if the library held only ``names``."""
    kept = sorted((r for r in row.recordings if r.demonstration in names), key=lambda r: r.rank)
    tried = kept[:max_recordings]
    winner: RecordingResult | None = next((r for r in tried if r.passed), None)
    if winner is None and tried:
        # Failed: report the first-ranked failure, as a stand-in for the best failed plan.
        winner = tried[0]
    return InstanceRow(
        region=row.region,
        index=row.index,
        x_m=row.x_m,
        y_m=row.y_m,
        yaw_rad=row.yaw_rad,
        primary=row.primary,
        passive=row.passive,
        library_demonstration=winner.demonstration if winner else "",
        library_passed=bool(winner and winner.passed),
        library_failure=winner.failure if winner else "planner error",
        library_tried=tuple(r.demonstration for r in tried),
        library_plans=sum(r.candidates for r in tried),
        recordings=tuple(kept),
        plans_computed=0,
        time_s=0.0,
    )


def sublibrary_rows(
    rows: Sequence[InstanceRow], names: Sequence[str], max_recordings: int
) -> list[InstanceRow]:
    """The rows as the library of ``names`` alone would have planned them (module docstring)."""
    chosen = set(names)
    return [_replayed(row, chosen, max_recordings) for row in rows]


def greedy_selection(
    rows: Sequence[InstanceRow],
    demonstrations: Sequence[str],
    grid: RegionGrid,
    confidence: float,
    bound: BoundMethod | str = BoundMethod.CLOPPER_PEARSON,
    max_recordings: int = 4,
    target: float = DEFAULT_TARGET,
) -> Selection:
    """The greedy order of ``demonstrations`` and the coverage curve (module docstring)."""

    def step(chosen: list[str], added: str) -> SelectionStep:
        sub = sublibrary_rows(rows, chosen, max_recordings)
        cov = coverage_from_rows(sub, grid, chosen or list(demonstrations), confidence, bound)
        return SelectionStep(
            len(chosen),
            added,
            cov.mean_p_lower,
            cov.min_p_lower,
            cov.certified(target),
            sum(r.library_passed for r in sub),
        )

    chosen: list[str] = []
    steps = [step(chosen, "")]
    left = list(demonstrations)
    while left:
        candidates = [step([*chosen, name], name) for name in left]
        best = max(
            candidates,
            key=lambda s: (s.mean_p_lower, s.passed, -demonstrations.index(s.added)),
        )
        chosen.append(best.added)
        left.remove(best.added)
        steps.append(best)
    gains = [
        i
        for i in range(1, len(steps))
        if steps[i].mean_p_lower > steps[i - 1].mean_p_lower
        or steps[i].passed > steps[i - 1].passed
    ]
    keep = tuple(chosen[: max(gains)] if gains else ())
    total = max(1, len(rows))
    alone = {name: sum(r.result(name).passed for r in rows) / total for name in demonstrations}
    rest = [n for n in chosen if n not in keep]
    redo = tuple(n for n in rest if alone[n] < REDO_BELOW)
    drop = tuple(n for n in rest if n not in redo)
    return Selection(tuple(steps), target, keep, redo, drop, alone)
