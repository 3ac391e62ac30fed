"""The study's numbers, computed from result rows alone (REFERENCE §2 definitions).

* *counted* instances are those whose counted attempt has every method reaching the goal;
* Table I: % of counted instances whose plan is collision-free (primary vs passive);
* Table II: [min, max] over the counted, collision-free instances of the maximum tilt of the
  primary while its C-frame is outside the passive's rim [deg];
* head to head: over counted instances, C-frame tilt minus baseline tilt;
* per demonstration and variant (:func:`transfer_stats`): reach (% of plans, every attempt,
  reaching the goal), collision-free and pouring in (% of counted instances), the tilt, and
  *usable* — % of plans, every attempt, that reach the goal collision-free, off the table and
  pour in: the chance that a new placement gets a plan one can run. Demonstrations are
  ranked by it (:func:`rank_demonstrations`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from planner.study.config import InstanceKey
from planner.study.protocol import CATEGORIES, column_order
from planner.study.results import ResultRow
from planner.study.tasks import StudyTask, study_task

__all__ = [
    "BASELINE",
    "BASELINE_WORSE_DEG",
    "CFRAME",
    "METHOD_TITLES",
    "PAPER_HEAD_TO_HEAD",
    "PAPER_TABLE_I",
    "PAPER_TABLE_II",
    "CellStats",
    "CheckCounts",
    "HeadToHead",
    "StudySummary",
    "TransferStats",
    "check_counts",
    "rank_demonstrations",
    "ranking_method",
    "summarize",
    "summarize_methods",
    "transfer_stats",
]

CFRAME, BASELINE = "cframe", "baseline"
METHOD_TITLES = {CFRAME: "C-frames", BASELINE: "baseline"}

# REFERENCE §2, Table I: % collision-free, (C-frames, baseline); rows passive, columns primary.
PAPER_TABLE_I: dict[tuple[str, str], tuple[int, int]] = {
    (p, r): value
    for p, row in zip(
        CATEGORIES,
        [
            [(80, 34), (91, 51), (93, 34), (86, 62)],
            [(85, 76), (94, 78), (87, 63), (93, 81)],
            [(86, 30), (69, 29), (78, 36), (88, 43)],
            [(87, 65), (92, 73), (89, 49), (93, 85)],
        ],
        strict=True,
    )
    for r, value in zip(CATEGORIES, row, strict=True)
}
# REFERENCE §2, Table II, only as ranges over the 16 cells: the cell minima lie in
# ``min_deg``, the cell maxima in ``max_deg`` [deg].
PAPER_TABLE_II: dict[str, dict[str, tuple[float, float]]] = {
    CFRAME: {"min_deg": (14.0, 24.0), "max_deg": (27.0, 42.0)},
    BASELINE: {"min_deg": (12.0, 33.0), "max_deg": (26.0, 127.0)},
}
PAPER_HEAD_TO_HEAD = "C-frame tilt higher in 1239 of 2400 instances, never by more than 11°"
BASELINE_WORSE_DEG = 90.0


# ---------------------------------------------------------------------------------- numbers


@dataclass(frozen=True)
class CellStats:
    """Counts of one (passive, primary) group, per method where it applies.

    Attributes:
        passive_category: Row of the tables.
        primary_category: Column of the tables.
        instances: Distinct instances with rows.
        counted: Instances with a counted attempt.
        exhausted: Instances with no counted attempt (every draw failed kinematically).
        attempts: Attempts over all instances.
        failed_attempts: Attempts in which at least one method missed the goal.
        method_failures: Attempts in which that method missed the goal.
        collision_free: Counted instances whose plan is collision-free.
        pours_in: Counted instances whose plan pours into the passive.
        table_free: Counted instances whose plan keeps the primary off the table.
        success: Counted instances collision-free, pouring in, off the table.
        tilt_range_deg: [min, max] max-tilt-outside over the counted collision-free ones.
    """

    passive_category: str
    primary_category: str
    instances: int
    counted: int
    exhausted: int
    attempts: int
    failed_attempts: int
    method_failures: Mapping[str, int]
    collision_free: Mapping[str, int]
    pours_in: Mapping[str, int]
    table_free: Mapping[str, int]
    success: Mapping[str, int]
    tilt_range_deg: Mapping[str, tuple[float, float] | None]

    def percent(self, counts: Mapping[str, int], method: str) -> float:
        """``counts[method]`` as % of the counted instances (NaN when none)."""
        return 100.0 * counts[method] / self.counted if self.counted else math.nan


@dataclass(frozen=True)
class HeadToHead:
    """C-frame vs baseline tilt on the same instances [deg].

    Attributes:
        compared: Instances compared.
        cframe_higher: Instances where the C-frame tilt is strictly higher.
        max_cframe_excess_deg: Largest (C-frame − baseline), NaN when none is higher.
        baseline_worse_by_90: Instances where baseline − C-frame ≥ 90°.
        median_difference_deg: Median of (C-frame − baseline).
    """

    compared: int
    cframe_higher: int
    max_cframe_excess_deg: float
    baseline_worse_by_90: int
    median_difference_deg: float


@dataclass(frozen=True)
class StudySummary:
    """Everything the report prints, computed from the rows.

    Attributes:
        methods: Methods found, C-frames first.
        cells: Per (passive, primary) category pair, only pairs with rows.
        status_counts: Per method, kinematic status → rows (all attempts).
        head_to_head: Over all counted instances (``None`` without both methods).
        head_to_head_collision_free: Over counted instances collision-free for both.
        rows: Rows read.
        plans_time_s: Sum of the per-plan planning times [s].
        by_n: Per primary n, per method, (counted, collision-free, pours-in).
        passives: Passive categories present, in table order (the rows).
        columns: Primary categories (a scoop's: tools) present, in table order.
    """

    methods: tuple[str, ...]
    cells: Mapping[tuple[str, str], CellStats]
    status_counts: Mapping[str, Mapping[str, int]]
    head_to_head: HeadToHead | None
    head_to_head_collision_free: HeadToHead | None
    rows: int
    plans_time_s: float
    by_n: Mapping[float, Mapping[str, tuple[int, int, int]]]
    passives: tuple[str, ...] = CATEGORIES
    columns: tuple[str, ...] = CATEGORIES

    def total(self, field: str, method: str | None = None) -> int:
        """Sum of a :class:`CellStats` count over the cells."""
        values = [getattr(c, field) for c in self.cells.values()]
        return int(sum(v[method] if method is not None else v for v in values))


def _head_to_head(pairs: Sequence[tuple[float, float]]) -> HeadToHead | None:
    if not pairs:
        return None
    d = np.array([c - b for c, b in pairs], dtype=float)
    higher = d > 0
    return HeadToHead(
        compared=len(d),
        cframe_higher=int(higher.sum()),
        max_cframe_excess_deg=float(d[higher].max()) if higher.any() else math.nan,
        baseline_worse_by_90=int((-d >= BASELINE_WORSE_DEG).sum()),
        median_difference_deg=float(np.median(d)),
    )


def summarize(rows: Sequence[ResultRow]) -> StudySummary:
    """Aggregate result rows into the study's numbers."""
    methods = summarize_methods(rows)
    # instance key → attempt → method → row
    instances: dict[InstanceKey, dict[int, dict[str, ResultRow]]] = {}
    for r in rows:
        instances.setdefault(r.key, {}).setdefault(r.attempt, {})[r.method] = r
    status: dict[str, dict[str, int]] = {m: {} for m in methods}
    for r in rows:
        status[r.method][r.status] = status[r.method].get(r.status, 0) + 1

    per_cell: dict[tuple[str, str], list[dict[int, dict[str, ResultRow]]]] = {}
    group_of: dict[tuple[str, str], int] = {}
    for attempts in instances.values():
        first = next(iter(next(iter(attempts.values())).values()))
        cell = (first.passive_category, first.primary_category)
        per_cell.setdefault(cell, []).append(attempts)
        group_of[cell] = first.group
    passives, columns = column_order(group_of)

    cells: dict[tuple[str, str], CellStats] = {}
    pairs: list[tuple[float, float]] = []
    pairs_cf: list[tuple[float, float]] = []
    by_n: dict[float, dict[str, list[int]]] = {}
    for p in passives:
        for q in columns:
            group = per_cell.get((p, q))
            if not group:
                continue
            counted_rows: list[dict[str, ResultRow]] = []
            n_attempts = n_failed = 0
            failures = dict.fromkeys(methods, 0)
            for attempts in group:
                for by_method in attempts.values():
                    n_attempts += 1
                    missed = [
                        m for m in methods if m not in by_method or not by_method[m].reached_goal
                    ]
                    n_failed += bool(missed)
                    for m in missed:
                        failures[m] += 1
                    if not missed and all(r.counted for r in by_method.values()):
                        counted_rows.append(by_method)
            tilt: dict[str, tuple[float, float] | None] = {}
            for m in methods:
                values = [c[m].max_tilt_outside_deg for c in counted_rows if c[m].collision_free]
                tilt[m] = (min(values), max(values)) if values else None
            for c in counted_rows:
                if CFRAME in c and BASELINE in c:
                    pair = (c[CFRAME].max_tilt_outside_deg, c[BASELINE].max_tilt_outside_deg)
                    pairs.append(pair)
                    if c[CFRAME].collision_free and c[BASELINE].collision_free:
                        pairs_cf.append(pair)
                n_key = next(iter(c.values())).primary_n
                for m in methods:
                    acc = by_n.setdefault(n_key, {}).setdefault(m, [0, 0, 0])
                    acc[0] += 1
                    acc[1] += c[m].collision_free
                    acc[2] += c[m].pours_in
            cells[(p, q)] = CellStats(
                passive_category=p,
                primary_category=q,
                instances=len(group),
                counted=len(counted_rows),
                exhausted=len(group) - len(counted_rows),
                attempts=n_attempts,
                failed_attempts=n_failed,
                method_failures=failures,
                collision_free={m: sum(c[m].collision_free for c in counted_rows) for m in methods},
                pours_in={m: sum(c[m].pours_in for c in counted_rows) for m in methods},
                table_free={
                    m: sum(c[m].table_collision_free for c in counted_rows) for m in methods
                },
                success={
                    m: sum(
                        c[m].collision_free and c[m].pours_in and c[m].table_collision_free
                        for c in counted_rows
                    )
                    for m in methods
                },
                tilt_range_deg=tilt,
            )
    return StudySummary(
        methods=methods,
        cells=cells,
        status_counts=status,
        head_to_head=_head_to_head(pairs),
        head_to_head_collision_free=_head_to_head(pairs_cf),
        rows=len(rows),
        plans_time_s=float(sum(r.planning_time_s for r in rows)),
        by_n={n: {m: (v[0], v[1], v[2]) for m, v in d.items()} for n, d in sorted(by_n.items())},
        passives=tuple(passives),
        columns=tuple(columns),
    )


# ------------------------------------------------------------ demonstrations and variants


@dataclass(frozen=True)
class TransferStats:
    """How one method did on one demonstration and variant (or pooled over several).

    Attributes:
        demonstration: Demonstration name, or ``"all"`` when pooled.
        variant: Variant label, or ``"all"`` when pooled.
        method: Transfer method.
        plans: Plans over every attempt.
        reached: Those that reached the goal within the joint limits.
        usable_plans: Those that also are collision-free, off the table and pour in.
        counted: Counted instances (every method reached the goal).
        collision_free: Counted instances whose plan is collision-free.
        pours_in: Counted instances whose plan pours in.
        median_tilt_deg: Median max-tilt-outside over the counted collision-free plans
            [deg] (NaN when none).
    """

    demonstration: str
    variant: str
    method: str
    plans: int
    reached: int
    usable_plans: int
    counted: int
    collision_free: int
    pours_in: int
    median_tilt_deg: float

    @staticmethod
    def _pct(part: int, whole: int) -> float:
        return 100.0 * part / whole if whole else math.nan

    @property
    def reach_pct(self) -> float:
        return self._pct(self.reached, self.plans)

    @property
    def usable_pct(self) -> float:
        return self._pct(self.usable_plans, self.plans)

    @property
    def collision_free_pct(self) -> float:
        return self._pct(self.collision_free, self.counted)

    @property
    def pours_in_pct(self) -> float:
        return self._pct(self.pours_in, self.counted)


def _usable(r: ResultRow) -> bool:
    # Every check of the row's task kind (a pour: collision-free, pouring in, off the table).
    return study_task(r.task).passed(r)


def _stats(
    demonstration: str, variant: str, method: str, rows: Sequence[ResultRow]
) -> TransferStats:
    counted = [r for r in rows if r.counted]
    tilts = [r.max_tilt_outside_deg for r in counted if r.collision_free]
    return TransferStats(
        demonstration=demonstration,
        variant=variant,
        method=method,
        plans=len(rows),
        reached=sum(r.reached_goal for r in rows),
        usable_plans=sum(_usable(r) for r in rows),
        counted=len(counted),
        collision_free=sum(r.collision_free for r in counted),
        pours_in=sum(r.pours_in for r in counted),
        median_tilt_deg=float(np.median(tilts)) if tilts else math.nan,
    )


def transfer_stats(
    rows: Sequence[ResultRow], by_demonstration: bool = True, by_variant: bool = True
) -> list[TransferStats]:
    """Stats per (demonstration, variant, method); a dimension not split is ``"all"``."""
    groups: dict[tuple[str, str, str], list[ResultRow]] = {}
    for r in rows:
        d = r.demonstration if by_demonstration else "all"
        v = r.variant if by_variant else "all"
        groups.setdefault((d, v, r.method), []).append(r)
    return [_stats(d, v, m, g) for (d, v, m), g in groups.items()]


def ranking_method(methods: Sequence[str]) -> str:
    """The method demonstrations are ranked by: C-frames when run, else the first."""
    return CFRAME if CFRAME in methods else methods[0]


def rank_demonstrations(rows: Sequence[ResultRow]) -> list[TransferStats]:
    """Per demonstration and variant, the ranking method's stats, best first.

    Best = most usable plans (%), then the lower median tilt, then the name.
    """
    methods = sorted({r.method for r in rows})
    if not methods:
        return []
    method = ranking_method(methods)
    stats = [s for s in transfer_stats(rows) if s.method == method]

    def order(s: TransferStats) -> tuple[float, float, str, str]:
        usable = -s.usable_pct if not math.isnan(s.usable_pct) else math.inf
        tilt = s.median_tilt_deg if not math.isnan(s.median_tilt_deg) else math.inf
        return (usable, tilt, s.demonstration, s.variant)

    return sorted(stats, key=order)


# ------------------------------------------------------------------- checks of a task kind


@dataclass(frozen=True)
class CheckCounts:
    """Every check of a task kind, per method, over some instances (a cell, an n, all).

    Attributes:
        plans: Per method, plans over every attempt.
        reached: Per method, those that reached the goal within the joint limits.
        counted: Counted instances (every method reached the goal on the same draw).
        holds: Check name → method → counted instances whose plan passes that check.
        passed: Per method, counted instances passing every check.
        only_passed: Per method, counted instances that method alone passed.
        check_disagreements: Check name → method → counted instances where that method
            alone fails the check (the other methods pass it).
    """

    plans: Mapping[str, int]
    reached: Mapping[str, int]
    counted: int
    holds: Mapping[str, Mapping[str, int]]
    passed: Mapping[str, int]
    only_passed: Mapping[str, int]
    check_disagreements: Mapping[str, Mapping[str, int]]

    def percent(self, count: int) -> float:
        return 100.0 * count / self.counted if self.counted else math.nan


def check_counts(rows: Sequence[ResultRow], task: StudyTask) -> CheckCounts:
    """The checks of ``task`` counted over ``rows`` (every attempt for reaching, the counted
    instances for the checks)."""
    methods = summarize_methods(rows)
    counted: dict[InstanceKey, dict[str, ResultRow]] = {}
    for r in rows:
        if r.counted:
            counted.setdefault(r.key, {})[r.method] = r
    both = [c for c in counted.values() if all(m in c for m in methods)]
    holds = {
        check.name: {m: sum(check.holds(c[m]) for c in both) for m in methods}
        for check in task.checks
    }
    passed = {m: sum(task.passed(c[m]) for c in both) for m in methods}
    only = {
        m: sum(
            task.passed(c[m]) and not any(task.passed(c[o]) for o in methods if o != m)
            for c in both
        )
        for m in methods
    }
    disagree = {
        check.name: {
            m: sum(
                not check.holds(c[m]) and all(check.holds(c[o]) for o in methods if o != m)
                for c in both
            )
            for m in methods
        }
        for check in task.checks
    }
    return CheckCounts(
        plans={m: sum(r.method == m for r in rows) for m in methods},
        reached={m: sum(r.method == m and r.reached_goal for r in rows) for m in methods},
        counted=len(both),
        holds=holds,
        passed=passed,
        only_passed=only if len(methods) > 1 else dict.fromkeys(methods, 0),
        check_disagreements=disagree,
    )


def summarize_methods(rows: Sequence[ResultRow]) -> tuple[str, ...]:
    """The methods of ``rows``, C-frames first, then the baseline, then any other."""
    found = {r.method for r in rows}
    return tuple(m for m in (CFRAME, BASELINE) if m in found) + tuple(
        sorted(found - {CFRAME, BASELINE})
    )
