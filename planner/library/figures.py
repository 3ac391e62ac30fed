"""The library's figures (PNG, matplotlib's object API so no display is needed): the
coverage heat map over the table and the coverage curve against library size."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from planner.library.coverage import Coverage
from planner.library.selection import Selection
from planner.study.figures import heatmap

__all__ = ["figure_coverage", "figure_curve"]


def figure_coverage(coverage: Coverage, path: Path, title: str) -> None:
    """Top view of the table, the robot at the bottom: each region coloured by its lower
    bound, labelled with it, passes/instances and the best recording's number."""
    g = coverage.grid
    # Rows are x (far from the robot at the top), columns are y (the robot's left at the left).
    values = np.full((g.nx, g.ny), np.nan)
    labels = np.full((g.nx, g.ny), "", dtype=object)
    names = coverage.demonstrations
    for rc in coverage.regions:
        i, j = g.nx - 1 - rc.region.ix, g.ny - 1 - rc.region.iy
        values[i, j] = rc.p_lower
        best = rc.best_recording
        tag = f"#{names.index(best) + 1}" if best is not None else "none"
        labels[i, j] = f"{rc.p_lower:.2f}\n{rc.passed}/{rc.instances}\n{tag}"
    fig = Figure(figsize=(1.3 * g.ny + 2.6, 1.1 * g.nx + 1.6), layout="constrained")
    ax = fig.subplots()
    image = heatmap(
        ax,
        values,
        labels,
        f"lower bound of success ({coverage.bound.value}, {coverage.confidence:.0%})",
        vmin=0.0,
        vmax=1.0,
        cmap="RdYlGn",
    )
    ys = [f"{r.region.centre[1]:.2f}" for r in coverage.regions[:: g.nx]][::-1]
    xs = [f"{r.region.centre[0]:.2f}" for r in coverage.regions[: g.nx]][::-1]
    ax.set_xticks(range(g.ny), ys, fontsize=8)
    ax.set_yticks(range(g.nx), xs, fontsize=8)
    ax.set_xlabel("bowl y [m] (robot's left ←)")
    ax.set_ylabel("bowl x [m] (away from the robot ↑)")
    nxt = coverage.next_demonstration
    i, j = g.nx - 1 - nxt.region.ix, g.ny - 1 - nxt.region.iy
    ax.add_patch(
        Rectangle((j - 0.5, i - 0.5), 1.0, 1.0, edgecolor="k", facecolor="none", linewidth=2.5)
    )
    fig.colorbar(image, ax=ax, shrink=0.8, label="p_lower")
    fig.suptitle(
        f"{title}\nper region: p_lower, passed/instances, the recording passing most there; "
        "the next demonstration's region boxed",
        fontsize=8,
    )
    _legend(fig, names)
    fig.savefig(path, dpi=120)


def _legend(fig: Figure, names: Sequence[str]) -> None:
    """The library's numbering (#1 = its first recording), under the axes."""
    text = "\n".join(f"#{k + 1} {n}" for k, n in enumerate(names))
    engine: Any = fig.get_layout_engine()  # constrained: leave room at the bottom
    engine.set(rect=(0, 0.04 * len(names), 1, 1 - 0.04 * len(names)))
    fig.text(0.01, 0.01, text, fontsize=7, va="bottom", ha="left")


def figure_curve(
    selection: Selection, names: Sequence[str], regions: int, path: Path, title: str
) -> None:
    """Certified coverage against library size along the greedy order."""
    steps = selection.steps
    sizes = [s.size for s in steps]
    fig = Figure(figsize=(6.4, 3.8), layout="constrained")
    ax = fig.subplots()
    ax.plot(sizes, [s.mean_p_lower for s in steps], "o-", label="mean p_lower over regions")
    ax.plot(sizes, [s.min_p_lower for s in steps], "s--", label="min p_lower")
    ax.set_ylim(0.0, 1.0)
    ax.set_xlabel("library size (recordings, greedy order)")
    ax.set_ylabel("lower bound of success")
    ticks = ["0"] + [f"{s.size}\n+#{names.index(s.added) + 1}" for s in steps[1:]]
    ax.set_xticks(sizes, ticks, fontsize=8)
    right = ax.twinx()
    right.bar(sizes, [s.certified for s in steps], alpha=0.2, color="tab:green", width=0.5)
    right.set_ylim(0, max(1, regions))
    right.yaxis.set_major_locator(MaxNLocator(integer=True))
    right.set_ylabel(f"regions with p_lower ≥ {selection.target:g}")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title, fontsize=9)
    _legend(fig, names)
    fig.savefig(path, dpi=120)
