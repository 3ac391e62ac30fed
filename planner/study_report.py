"""Turn a results file of :mod:`planner.experiment` into the paper's tables and figures.

Every number comes from the rows of the results CSV (:func:`summarize`); the config only
describes the sampling in the text, and the metadata sidecar only gives the wall time.

Definitions (REFERENCE §2):

* *counted* instances are those whose counted attempt has every method reaching the goal;
* Table I: % of counted instances whose plan is collision-free (primary vs passive);
* Table II: [min, max] over the counted, collision-free instances of the maximum tilt of the
  primary while its C-frame is outside the passive's rim [deg];
* head to head: over counted instances, C-frame tilt minus baseline tilt.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from planner.errors import InvalidInputError
from planner.experiment import (
    CATEGORIES,
    CATEGORY_TITLES,
    ExperimentConfig,
    ResultRow,
    config_from_dict,
    config_to_dict,
    read_meta,
    read_results,
)

__all__ = [
    "PAPER_TABLE_I",
    "PAPER_TABLE_II",
    "CellStats",
    "HeadToHead",
    "StudySummary",
    "summarize",
    "write_report",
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
    """

    methods: tuple[str, ...]
    cells: Mapping[tuple[str, str], CellStats]
    status_counts: Mapping[str, Mapping[str, int]]
    head_to_head: HeadToHead | None
    head_to_head_collision_free: HeadToHead | None
    rows: int
    plans_time_s: float
    by_n: Mapping[float, Mapping[str, tuple[int, int, int]]]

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
    found = {r.method for r in rows}
    methods = tuple(m for m in (CFRAME, BASELINE) if m in found) + tuple(
        sorted(found - {CFRAME, BASELINE})
    )
    # instance key → attempt → method → row
    instances: dict[tuple[int, int], dict[int, dict[str, ResultRow]]] = {}
    for r in rows:
        instances.setdefault(r.key, {}).setdefault(r.attempt, {})[r.method] = r
    status: dict[str, dict[str, int]] = {m: {} for m in methods}
    for r in rows:
        status[r.method][r.status] = status[r.method].get(r.status, 0) + 1

    per_cell: dict[tuple[str, str], list[dict[int, dict[str, ResultRow]]]] = {}
    for attempts in instances.values():
        first = next(iter(next(iter(attempts.values())).values()))
        per_cell.setdefault((first.passive_category, first.primary_category), []).append(attempts)

    cells: dict[tuple[str, str], CellStats] = {}
    pairs: list[tuple[float, float]] = []
    pairs_cf: list[tuple[float, float]] = []
    by_n: dict[float, dict[str, list[int]]] = {}
    for p in CATEGORIES:
        for q in CATEGORIES:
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
    )


# ----------------------------------------------------------------------------------- tables


def _pct(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.0f}"


def _versus(cell: CellStats, counts: Mapping[str, int], methods: Sequence[str]) -> str:
    return " vs ".join(_pct(cell.percent(counts, m)) for m in methods)


def _markdown_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return lines


def _grid(
    summary: StudySummary, render: Any, corner: str = "passive \\ primary"
) -> tuple[list[str], list[list[str]]]:
    """Rows = passive categories, columns = primary categories present (paper order)."""
    passives = [p for p in CATEGORIES if any(k[0] == p for k in summary.cells)]
    primaries = [q for q in CATEGORIES if any(k[1] == q for k in summary.cells)]
    header = [corner, *(CATEGORY_TITLES[q] for q in primaries)]
    body = []
    for p in passives:
        row = [f"**{CATEGORY_TITLES[p]}**"]
        for q in primaries:
            cell = summary.cells.get((p, q))
            row.append("–" if cell is None else render(cell))
        body.append(row)
    return header, body


def _table_i_cell(cell: CellStats, methods: Sequence[str]) -> str:
    text = _versus(cell, cell.collision_free, methods)
    paper = PAPER_TABLE_I.get((cell.passive_category, cell.primary_category))
    if paper and tuple(methods) == (CFRAME, BASELINE):
        text += f" (paper {paper[0]} vs {paper[1]})"
    return text


def _range_text(r: tuple[float, float] | None) -> str:
    return "–" if r is None else f"[{r[0]:.0f}, {r[1]:.0f}]"


def _spread(values: Sequence[float]) -> str:
    return "–" if not values else f"{min(values):.0f}–{max(values):.0f}"


def _head_to_head_lines(h: HeadToHead | None, what: str) -> list[str]:
    if h is None:
        return [f"- {what}: no instances."]
    excess = (
        "never higher"
        if math.isnan(h.max_cframe_excess_deg)
        else f"by at most **{h.max_cframe_excess_deg:.1f}°**"
    )
    return [
        f"- {what}: {h.compared} instances. C-frame tilt higher in **{h.cframe_higher} of "
        f"{h.compared}** ({excess}); baseline worse by ≥ "
        f"{BASELINE_WORSE_DEG:.0f}° in **{h.baseline_worse_by_90}**; median (C-frames − "
        f"baseline) {h.median_difference_deg:.1f}°."
    ]


def _cm(interval: Any) -> str:
    return f"[{100 * interval.low:.2f}, {100 * interval.high:.2f}) cm"


def _config_lines(config: ExperimentConfig | None) -> list[str]:
    if config is None:
        return ["(no config recorded)"]
    lines = [
        f"- Demonstration: `{config.demonstration}`; methods: {', '.join(config.methods)}; "
        f"seed {config.seed}; tilt threshold {config.tilt_threshold_deg:g}°; "
        f"region of interest: "
        + (
            f"{config.roi_factor:g} × closest approach"
            if config.roi_factor
            else "none (all guiding poses)"
        )
        + ".",
        f"- n values: {', '.join(f'{n:g}' for n in config.n_values)}; "
        f"{config.instances_per_n} instance(s) per n and group "
        f"({config.instances_per_group} per group, {config.instance_count} in all); n pairing: "
        + (
            "primary and passive share the instance's n."
            if config.n_pairing == "same"
            else "primary takes the instance's n, the passive's n is drawn from the list."
        ),
        f"- Resampling: an instance where any method misses the goal is drawn again, up to "
        f"{config.max_attempts} draws; every draw is in the results (`attempt`, `counted`).",
        f"- Passive base uniform on x ∈ [{config.table.x_m.low}, {config.table.x_m.high}] m, "
        f"y ∈ [{config.table.y_m.low}, {config.table.y_m.high}] m, yaw ∈ "
        f"[{config.table.yaw_deg.low:g}, {config.table.yaw_deg.high:g}]°, on the table.",
    ]
    body = []
    for role in ("primary", "passive"):
        s = getattr(config, role)
        body.append(
            [
                role,
                f"a, b < {100 * s.thin_below_m:g} cm",
                f"h < {100 * s.short_below_m:g} cm",
                _cm(s.thin_ab_m),
                _cm(s.fat_ab_m),
                _cm(s.short_h_m),
                _cm(s.tall_h_m),
            ]
        )
    lines += [
        "",
        "Categories and sampling ranges (a and b drawn independently, uniform):",
        "",
        *_markdown_table(
            ["container", "thin if", "short if", "thin a, b", "fat a, b", "short h", "tall h"],
            body,
        ),
    ]
    return lines


def _run_lines(meta: Mapping[str, Any] | None, summary: StudySummary) -> list[str]:
    plans = summary.rows
    lines = [
        f"- Rows (plans): {plans}; sum of per-plan planning time "
        f"{summary.plans_time_s:.0f} s ({1000 * summary.plans_time_s / max(plans, 1):.0f} ms "
        "per plan)."
    ]
    sessions = (meta or {}).get("sessions", [])
    if sessions:
        wall = sum(float(s.get("wall_s", 0.0)) for s in sessions)
        logged = sum(int(s.get("plans", 0)) for s in sessions)
        workers = sorted({int(s.get("workers", 0)) for s in sessions})
        rate = f"{logged / wall:.1f}" if wall > 0 else "–"
        lines.append(
            f"- Wall time {wall:.0f} s ({wall / 60:.1f} min) over {len(sessions)} session(s) "
            f"with {', '.join(map(str, workers))} worker(s): **{rate} plans per second**."
        )
    return lines


# ---------------------------------------------------------------------------------- figures


def _heatmap(ax: Any, values: np.ndarray, labels: np.ndarray, title: str, **kw: Any) -> Any:
    image = ax.imshow(values, **kw)
    for (i, j), text in np.ndenumerate(labels):
        # Light text on dark cells: relative luminance of the cell colour.
        r, g, b, _ = image.cmap(image.norm(values[i, j])) if np.isfinite(values[i, j]) else (1,) * 4
        dark = 0.2126 * r + 0.7152 * g + 0.0722 * b < 0.45
        ax.text(j, i, text, ha="center", va="center", fontsize=8, color="w" if dark else "k")
    ax.set_title(title, fontsize=10)
    return image


def _axes_labels(ax: Any, rows: Sequence[str], cols: Sequence[str]) -> None:
    ax.set_xticks(range(len(cols)), [CATEGORY_TITLES[c] for c in cols], fontsize=8)
    ax.set_yticks(range(len(rows)), [CATEGORY_TITLES[r] for r in rows], fontsize=8)
    ax.set_xlabel("primary")
    ax.set_ylabel("passive")


def _cell_arrays(
    summary: StudySummary, value: Any
) -> tuple[list[str], list[str], np.ndarray, np.ndarray]:
    rows = [p for p in CATEGORIES if any(k[0] == p for k in summary.cells)]
    cols = [q for q in CATEGORIES if any(k[1] == q for k in summary.cells)]
    v = np.full((len(rows), len(cols)), np.nan)
    labels = np.full((len(rows), len(cols)), "–", dtype=object)
    for i, p in enumerate(rows):
        for j, q in enumerate(cols):
            cell = summary.cells.get((p, q))
            if cell is not None:
                v[i, j], labels[i, j] = value(cell)
    return rows, cols, v, labels


def _figure_table_i(summary: StudySummary, path: Path) -> None:
    panels = [(m, f"{METHOD_TITLES.get(m, m)}: % collision-free") for m in summary.methods]
    both = CFRAME in summary.methods and BASELINE in summary.methods
    fig = Figure(figsize=(4.2 * (len(panels) + both), 3.8), layout="constrained")
    axes = fig.subplots(1, len(panels) + both, squeeze=False)[0]
    for ax, (m, title) in zip(axes, panels, strict=False):

        def pct(cell: CellStats, m: str = m) -> tuple[float, str]:
            v = cell.percent(cell.collision_free, m)
            return v, _pct(v)

        rows, cols, v, labels = _cell_arrays(summary, pct)
        image = _heatmap(ax, v, labels, title, vmin=0, vmax=100, cmap="viridis")
        _axes_labels(ax, rows, cols)
        fig.colorbar(image, ax=ax, shrink=0.8)
    if both:

        def diff(cell: CellStats) -> tuple[float, str]:
            d = cell.percent(cell.collision_free, CFRAME) - cell.percent(
                cell.collision_free, BASELINE
            )
            return d, "–" if math.isnan(d) else f"{d:+.0f}"

        rows, cols, v, labels = _cell_arrays(summary, diff)
        image = _heatmap(
            axes[-1], v, labels, "C-frames − baseline [points]", vmin=-100, vmax=100, cmap="RdBu"
        )
        _axes_labels(axes[-1], rows, cols)
        fig.colorbar(image, ax=axes[-1], shrink=0.8)
    fig.suptitle("Table I: collision-free plans among counted instances")
    fig.savefig(path, dpi=120)


def _figure_table_ii(summary: StudySummary, path: Path) -> None:
    fig = Figure(figsize=(4.4 * len(summary.methods), 3.8), layout="constrained")
    axes = fig.subplots(1, len(summary.methods), squeeze=False)[0]
    top = max(
        [r[1] for c in summary.cells.values() for r in c.tilt_range_deg.values() if r] or [90.0]
    )
    for ax, m in zip(axes, summary.methods, strict=True):

        def rng(cell: CellStats, m: str = m) -> tuple[float, str]:
            r = cell.tilt_range_deg[m]
            return (math.nan, "–") if r is None else (r[1], _range_text(r))

        rows, cols, v, labels = _cell_arrays(summary, rng)
        image = _heatmap(
            ax,
            v,
            labels,
            f"{METHOD_TITLES.get(m, m)}: [min, max] tilt outside rim",
            vmin=0,
            vmax=top,
            cmap="magma_r",
        )
        _axes_labels(ax, rows, cols)
        fig.colorbar(image, ax=ax, shrink=0.8, label="max [deg]")
    fig.suptitle("Table II: max tilt outside the rim, collision-free counted instances")
    fig.savefig(path, dpi=120)


def _figure_tilt(rows: Sequence[ResultRow], summary: StudySummary, path: Path) -> None:
    counted = [r for r in rows if r.counted]
    data = [
        np.array([r.max_tilt_outside_deg for r in counted if r.method == m], dtype=float)
        for m in summary.methods
    ]
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    shown = [(d, m) for d, m in zip(data, summary.methods, strict=True) if len(d)]
    if shown:
        ax1.violinplot([d for d, _ in shown], showmedians=True)
        ax1.set_xticks(range(1, len(shown) + 1), [METHOD_TITLES.get(m, m) for _, m in shown])
    ax1.set_ylabel("max tilt while outside the rim [deg]")
    ax1.set_title("All counted instances", fontsize=10)
    by_key: dict[tuple[int, int], dict[str, float]] = {}
    for r in counted:
        by_key.setdefault(r.key, {})[r.method] = r.max_tilt_outside_deg
    diffs = [v[CFRAME] - v[BASELINE] for v in by_key.values() if CFRAME in v and BASELINE in v]
    if diffs:
        ax2.hist(diffs, bins=40, color="tab:purple")
        ax2.axvline(0.0, color="k", lw=0.8)
    ax2.set_xlabel("C-frames − baseline [deg]")
    ax2.set_ylabel("instances")
    ax2.set_title("Head to head, same instance", fontsize=10)
    fig.savefig(path, dpi=120)


def _figure_by_n(summary: StudySummary, path: Path) -> None:
    ns = list(summary.by_n)
    fig = Figure(figsize=(10, 3.8), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    for m in summary.methods:
        counts = [summary.by_n[n].get(m, (0, 0, 0)) for n in ns]
        cf = [100 * c[1] / c[0] if c[0] else math.nan for c in counts]
        pi = [100 * c[2] / c[0] if c[0] else math.nan for c in counts]
        ax1.plot(range(len(ns)), cf, "o-", label=METHOD_TITLES.get(m, m))
        ax2.plot(range(len(ns)), pi, "o-", label=METHOD_TITLES.get(m, m))
    for ax, title in ((ax1, "% collision-free"), (ax2, "% pouring in")):
        ax.set_xticks(range(len(ns)), [f"{n:g}" for n in ns])
        ax.set_xlabel("super-ellipse exponent n (primary)")
        ax.set_ylim(0, 105)
        ax.set_title(title, fontsize=10)
        ax.legend()
    fig.savefig(path, dpi=120)


# ----------------------------------------------------------------------------------- report


FIGURES = {
    "table1": "table1_collision_free.png",
    "table2": "table2_tilt.png",
    "tilt": "tilt_distribution.png",
    "by_n": "by_n.png",
}


def _report_text(
    summary: StudySummary,
    config: ExperimentConfig | None,
    meta: Mapping[str, Any] | None,
    results_name: str,
) -> str:
    methods = summary.methods
    vs = " vs ".join(METHOD_TITLES.get(m, m) for m in methods)
    pair = tuple(methods) == (CFRAME, BASELINE)
    title = config.name if config else "study"
    out = [
        f"# Kinematic-simulation study `{title}`",
        "",
        f"Computed from `{results_name}` ({summary.rows} rows) by `planner.study_report`. "
        f"Every cell reads **{vs}**"
        + (", the paper's value beside it (REFERENCE §2)." if pair else "."),
        "",
        "## Setup",
        "",
        *_config_lines(config),
        "",
        "## Run",
        "",
        *_run_lines(meta, summary),
        "",
        "## Table I — % collision-free plans (counted instances)",
        "",
    ]
    out += _markdown_table(*_grid(summary, lambda c: _table_i_cell(c, methods)))
    out += [
        "",
        f"![Table I]({FIGURES['table1']})",
        "",
        "Counts behind Table I (collision-free / counted, per method):",
        "",
    ]
    out += _markdown_table(
        *_grid(
            summary,
            lambda c: " vs ".join(f"{c.collision_free[m]}/{c.counted}" for m in methods),
        )
    )
    counted = summary.total("counted")
    out += [
        "",
        "Overall: "
        + ", ".join(
            f"{METHOD_TITLES.get(m, m)} {_pct(100 * summary.total('collision_free', m) / counted)}%"
            if counted
            else f"{METHOD_TITLES.get(m, m)} –"
            for m in methods
        )
        + f" collision-free over {counted} counted instances.",
        "",
        "## Table II — [min, max] of the max tilt outside the rim [deg] (collision-free counted)",
        "",
    ]
    out += _markdown_table(
        *_grid(summary, lambda c: " vs ".join(_range_text(c.tilt_range_deg[m]) for m in methods))
    )
    out += ["", "The paper gives Table II only as ranges over its cells; ours over the same:", ""]
    body = []
    for m in methods:
        ranges = [c.tilt_range_deg[m] for c in summary.cells.values() if c.tilt_range_deg[m]]
        mins = [r[0] for r in ranges if r]
        maxs = [r[1] for r in ranges if r]
        paper = PAPER_TABLE_II.get(m)
        paper_text = (
            f"[{paper['min_deg'][0]:.0f}–{paper['min_deg'][1]:.0f}, "
            f"{paper['max_deg'][0]:.0f}–{paper['max_deg'][1]:.0f}]"
            if paper
            else "–"
        )
        body.append([METHOD_TITLES.get(m, m), f"[{_spread(mins)}, {_spread(maxs)}]", paper_text])
    out += _markdown_table(["method", "this study [mins, maxes]", "paper"], body)
    out += ["", f"![Table II]({FIGURES['table2']})", "", "## Head to head (tilt outside rim)", ""]
    if pair:
        out += _head_to_head_lines(summary.head_to_head, "All counted instances")
        out += _head_to_head_lines(
            summary.head_to_head_collision_free, "Counted, collision-free for both"
        )
        out += [f"- Paper: {PAPER_HEAD_TO_HEAD}; baseline often worse by 90° or more."]
    else:
        out += ["- Needs both methods."]
    out += [
        "",
        f"![tilt distribution]({FIGURES['tilt']})",
        "",
        "## Pouring in — % of counted instances whose contents go in",
        "",
    ]
    out += _markdown_table(*_grid(summary, lambda c: _versus(c, c.pours_in, methods)))
    out += [
        "",
        "## Full success — % collision-free, pouring in and off the table",
        "",
    ]
    out += _markdown_table(*_grid(summary, lambda c: _versus(c, c.success, methods)))
    out += [
        "",
        "Table contact of the held primary (% of counted plans free of it): "
        + ", ".join(
            f"{METHOD_TITLES.get(m, m)} {_pct(100 * summary.total('table_free', m) / counted)}%"
            if counted
            else "–"
            for m in methods
        )
        + ".",
        "",
        f"![by n]({FIGURES['by_n']})",
        "",
        "## Kinematic failures",
        "",
        "Per cell: counted / instances; attempts; attempts where any method missed the goal "
        f"(then: {', '.join(METHOD_TITLES.get(m, m) for m in methods)} missed); instances "
        "given up.",
        "",
    ]
    out += _markdown_table(
        *_grid(
            summary,
            lambda c: (
                f"{c.counted}/{c.instances}; {c.attempts}; {c.failed_attempts} ("
                + ", ".join(str(c.method_failures[m]) for m in methods)
                + f"); {c.exhausted}"
            ),
        )
    )
    attempts = summary.total("attempts")
    failed = summary.total("failed_attempts")
    out += [
        "",
        f"Overall: {failed} of {attempts} attempts failed kinematically "
        f"({_pct(100 * failed / attempts) if attempts else '–'}%); "
        f"{summary.total('exhausted')} instances given up; "
        + "; ".join(
            f"{METHOD_TITLES.get(m, m)} missed the goal in {summary.total('method_failures', m)}"
            for m in methods
        )
        + ".",
        "",
        "Kinematic status of every plan (all attempts):",
        "",
    ]
    statuses = sorted({s for d in summary.status_counts.values() for s in d})
    out += _markdown_table(
        ["method", *statuses],
        [
            [METHOD_TITLES.get(m, m), *(str(summary.status_counts[m].get(s, 0)) for s in statuses)]
            for m in methods
        ],
    )
    return "\n".join(out) + "\n"


def write_report(
    results_path: str | Path,
    out_dir: str | Path,
    config: ExperimentConfig | None = None,
) -> Path:
    """Write ``REPORT.md``, the PNG figures and ``config.json`` into ``out_dir``.

    Args:
        results_path: CSV written by :func:`planner.experiment.run_experiment`.
        out_dir: Output folder (created).
        config: Config to describe; default the one stored in the results' metadata.

    Returns:
        Path of ``REPORT.md``.

    Raises:
        ResultsFileError: Missing or unreadable results.
        InvalidInputError: The file holds no rows.
    """
    results = Path(results_path)
    rows = read_results(results)
    if not rows:
        raise InvalidInputError(f"{results}: no result rows to report")
    meta = read_meta(results)
    if config is None and meta is not None:
        try:
            config = config_from_dict(meta["config"], source=f"{results} metadata")
        except InvalidInputError:
            config = None  # e.g. the demonstration moved; the report still has the numbers
    summary = summarize(rows)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _figure_table_i(summary, out / FIGURES["table1"])
    _figure_table_ii(summary, out / FIGURES["table2"])
    _figure_tilt(rows, summary, out / FIGURES["tilt"])
    _figure_by_n(summary, out / FIGURES["by_n"])
    if config is not None:
        (out / "config.json").write_text(
            json.dumps(config_to_dict(config), indent=2) + "\n", encoding="utf-8"
        )
    report = out / "REPORT.md"
    report.write_text(_report_text(summary, config, meta, results.name), encoding="utf-8")
    return report
