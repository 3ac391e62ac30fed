"""The study's figures (PNG, matplotlib's object API so no display is needed)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from planner.study.config import InstanceKey
from planner.study.protocol import column_title
from planner.study.results import ResultRow
from planner.study.summary import (
    BASELINE,
    CFRAME,
    METHOD_TITLES,
    CellStats,
    CheckCounts,
    StudySummary,
    TransferStats,
)
from planner.study.tasks import StudyTask

__all__ = [
    "figure_by_n",
    "figure_check_grid",
    "figure_checks",
    "figure_checks_by_n",
    "figure_demonstrations",
    "figure_table_i",
    "figure_table_ii",
    "figure_tilt",
    "heatmap",
]


def _pct(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.0f}"


def _range_text(r: tuple[float, float] | None) -> str:
    return "–" if r is None else f"[{r[0]:.0f}, {r[1]:.0f}]"


def heatmap(ax: Any, values: np.ndarray, labels: np.ndarray, title: str, **kw: Any) -> Any:
    """``values`` (rows, cols) as an image on ``ax`` with ``labels`` written in the cells."""
    image = ax.imshow(values, **kw)
    for (i, j), text in np.ndenumerate(labels):
        # Light text on dark cells: relative luminance of the cell colour.
        r, g, b, _ = image.cmap(image.norm(values[i, j])) if np.isfinite(values[i, j]) else (1,) * 4
        dark = 0.2126 * r + 0.7152 * g + 0.0722 * b < 0.45
        ax.text(j, i, text, ha="center", va="center", fontsize=8, color="w" if dark else "k")
    ax.set_title(title, fontsize=10)
    return image


def _axes_labels(
    ax: Any, rows: Sequence[str], cols: Sequence[str], xlabel: str = "primary"
) -> None:
    ax.set_xticks(range(len(cols)), [column_title(c) for c in cols], fontsize=8)
    ax.set_yticks(range(len(rows)), [column_title(r) for r in rows], fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("passive")


def _cell_arrays(
    summary: StudySummary, value: Any
) -> tuple[list[str], list[str], np.ndarray, np.ndarray]:
    rows, cols = list(summary.passives), list(summary.columns)
    v = np.full((len(rows), len(cols)), np.nan)
    labels = np.full((len(rows), len(cols)), "–", dtype=object)
    for i, p in enumerate(rows):
        for j, q in enumerate(cols):
            cell = summary.cells.get((p, q))
            if cell is not None:
                v[i, j], labels[i, j] = value(cell)
    return rows, cols, v, labels


def figure_table_i(summary: StudySummary, path: Path) -> None:
    panels = [(m, f"{METHOD_TITLES.get(m, m)}: % collision-free") for m in summary.methods]
    both = CFRAME in summary.methods and BASELINE in summary.methods
    fig = Figure(figsize=(4.2 * (len(panels) + both), 3.8), layout="constrained")
    axes = fig.subplots(1, len(panels) + both, squeeze=False)[0]
    for ax, (m, title) in zip(axes, panels, strict=False):

        def pct(cell: CellStats, m: str = m) -> tuple[float, str]:
            v = cell.percent(cell.collision_free, m)
            return v, _pct(v)

        rows, cols, v, labels = _cell_arrays(summary, pct)
        image = heatmap(ax, v, labels, title, vmin=0, vmax=100, cmap="viridis")
        _axes_labels(ax, rows, cols)
        fig.colorbar(image, ax=ax, shrink=0.8)
    if both:

        def diff(cell: CellStats) -> tuple[float, str]:
            d = cell.percent(cell.collision_free, CFRAME) - cell.percent(
                cell.collision_free, BASELINE
            )
            return d, "–" if math.isnan(d) else f"{d:+.0f}"

        rows, cols, v, labels = _cell_arrays(summary, diff)
        image = heatmap(
            axes[-1], v, labels, "C-frames − baseline [points]", vmin=-100, vmax=100, cmap="RdBu"
        )
        _axes_labels(axes[-1], rows, cols)
        fig.colorbar(image, ax=axes[-1], shrink=0.8)
    fig.suptitle("Table I: collision-free plans among counted instances")
    fig.savefig(path, dpi=120)


def figure_table_ii(summary: StudySummary, path: Path) -> None:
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
        image = heatmap(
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


def figure_tilt(rows: Sequence[ResultRow], summary: StudySummary, path: Path) -> None:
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
    by_key: dict[InstanceKey, dict[str, float]] = {}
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


def figure_by_n(summary: StudySummary, path: Path) -> None:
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


def figure_demonstrations(ranking: Sequence[TransferStats], path: Path) -> None:
    """Usable, reach, collision-free and pouring-in rates per demonstration, best first."""
    one_variant = len({s.variant for s in ranking}) == 1
    labels = [
        s.demonstration if one_variant else f"{s.demonstration}\n{s.variant}" for s in ranking
    ]
    measures = [
        ("usable", [s.usable_pct for s in ranking]),
        ("reach", [s.reach_pct for s in ranking]),
        ("collision-free", [s.collision_free_pct for s in ranking]),
        ("pours in", [s.pours_in_pct for s in ranking]),
    ]
    fig = Figure(figsize=(max(6.0, 1.2 * len(ranking) + 2), 4), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / len(measures)
    x = np.arange(len(ranking))
    for k, (name, values) in enumerate(measures):
        ax.bar(x + (k - 1.5) * width, values, width, label=name)
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylim(0, 105)
    ax.set_ylabel("%")
    method = METHOD_TITLES.get(ranking[0].method, ranking[0].method) if ranking else ""
    ax.set_title(f"Demonstrations, best first ({method})", fontsize=10)
    ax.legend(fontsize=8, ncols=4, loc="upper right")
    fig.savefig(path, dpi=120)


# ------------------------------------------------------------ checks of a task kind (scoop)


def figure_checks(
    counts: CheckCounts, task: StudyTask, methods: Sequence[str], path: Path, title: str = ""
) -> None:
    """Bars: % reached (of plans) and % of counted instances passing each check and every
    check, per method."""
    labels = ["reached\n(% of plans)", *(c.title.replace(" ", "\n", 1) for c in task.checks)]
    labels.append("passed\nevery check")
    fig = Figure(figsize=(9, 4), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(labels))
    width = 0.8 / max(len(methods), 1)
    for k, m in enumerate(methods):
        values = [
            100.0 * counts.reached[m] / counts.plans[m] if counts.plans[m] else math.nan,
            *(counts.percent(counts.holds[c.name][m]) for c in task.checks),
            counts.percent(counts.passed[m]),
        ]
        bars = ax.bar(x + (k - (len(methods) - 1) / 2) * width, values, width, label=_method(m))
        ax.bar_label(bars, [_pct(v) for v in values], fontsize=7)
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylim(0, 110)
    ax.set_ylabel("%")
    ax.set_title(
        f"{task.gerund.capitalize()} checks over {counts.counted} counted instances{title}",
        fontsize=10,
    )
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)


def figure_check_grid(
    summary: StudySummary,
    cells: Mapping[tuple[str, str], CheckCounts],
    task: StudyTask,
    path: Path,
    title: str = "",
) -> None:
    """Heat maps of % passing every check per (passive, column) cell, per method, and the
    C-frames − baseline difference."""
    methods = summary.methods
    both = CFRAME in methods and BASELINE in methods
    rows, cols = list(summary.passives), list(summary.columns)
    fig = Figure(figsize=(4.2 * (len(methods) + both), 3.8), layout="constrained")
    axes = fig.subplots(1, len(methods) + both, squeeze=False)[0]

    def arrays(value: Any) -> tuple[np.ndarray, np.ndarray]:
        v = np.full((len(rows), len(cols)), np.nan)
        labels = np.full((len(rows), len(cols)), "–", dtype=object)
        for i, p in enumerate(rows):
            for j, q in enumerate(cols):
                if (p, q) in cells:
                    v[i, j], labels[i, j] = value(cells[(p, q)])
        return v, labels

    for ax, m in zip(axes, methods, strict=False):
        v, labels = arrays(lambda c, m=m: (c.percent(c.passed[m]), _pct(c.percent(c.passed[m]))))
        image = heatmap(
            ax, v, labels, f"{_method(m)}: % passed every check", vmin=0, vmax=100, cmap="viridis"
        )
        _axes_labels(ax, rows, cols, task.columns)
        fig.colorbar(image, ax=ax, shrink=0.8)
    if both:

        def diff(c: CheckCounts) -> tuple[float, str]:
            d = c.percent(c.passed[CFRAME]) - c.percent(c.passed[BASELINE])
            return d, "–" if math.isnan(d) else f"{d:+.0f}"

        v, labels = arrays(diff)
        image = heatmap(
            axes[-1], v, labels, "C-frames − baseline [points]", vmin=-100, vmax=100, cmap="RdBu"
        )
        _axes_labels(axes[-1], rows, cols, task.columns)
        fig.colorbar(image, ax=axes[-1], shrink=0.8)
    fig.suptitle(f"{task.gerund.capitalize()}: passed every check, counted instances{title}")
    fig.savefig(path, dpi=120)


def figure_checks_by_n(
    by_n: Mapping[float, CheckCounts], methods: Sequence[str], path: Path, title: str = ""
) -> None:
    """% of counted instances passing every check against the passive's exponent n."""
    ns = list(by_n)
    fig = Figure(figsize=(6, 3.8), layout="constrained")
    ax = fig.subplots()
    for m in methods:
        ax.plot(
            range(len(ns)), [by_n[n].percent(by_n[n].passed[m]) for n in ns], "o-", label=_method(m)
        )
    ax.set_xticks(range(len(ns)), [f"{n:g}" for n in ns])
    ax.set_xlabel("super-ellipse exponent n (passive)")
    ax.set_ylabel("% passed every check")
    ax.set_ylim(0, 105)
    ax.set_title(f"Passed every check by the passive's n{title}", fontsize=10)
    ax.legend()
    fig.savefig(path, dpi=120)


def _method(m: str) -> str:
    return METHOD_TITLES.get(m, m)
