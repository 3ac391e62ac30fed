"""``REPORT.md``, ``coverage.json`` and the figures of a library evaluation, from its rows.

The report states the library, the instance distribution, the bound and its confidence,
the region table, the library against each recording alone on the same instances, the
coverage curve against library size with the recordings to keep and redo, and ends with
WHERE TO RECORD THE NEXT DEMONSTRATION.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from planner.files import write_text_atomic
from planner.library.config import EvaluationConfig
from planner.library.coverage import Coverage, coverage_from_rows, write_coverage
from planner.library.figures import figure_coverage, figure_curve
from planner.library.results import InstanceRow, rows_in_order
from planner.library.selection import DEFAULT_TARGET, REDO_BELOW, Selection, greedy_selection

__all__ = [
    "COVERAGE_FILE",
    "CURVE_FIGURE",
    "HEATMAP_FIGURE",
    "REPORT_FILE",
    "LibraryVsSingle",
    "compare_with_single",
    "write_library_report",
]

COVERAGE_FILE = "coverage.json"
REPORT_FILE = "REPORT.md"
HEATMAP_FIGURE = "coverage.png"
CURVE_FIGURE = "curve.png"


@dataclass(frozen=True)
class LibraryVsSingle:
    """The library plan against each recording alone, on the same instances.

    Attributes:
        instances: Instances compared.
        library_passed: Library plans that passed every check.
        alone: Recording → instances it passes alone.
        first_ranked_passed: Instances where the recording ranked first passes alone.
        lost: Instances where the first-ranked recording passes and the library plan does not
            (0 by construction of :func:`~planner.library.plan.plan_from_library`).
    """

    instances: int
    library_passed: int
    alone: dict[str, int]
    first_ranked_passed: int
    lost: int

    @property
    def best_single(self) -> tuple[str, int]:
        return max(self.alone.items(), key=lambda kv: kv[1])


def compare_with_single(rows: Sequence[InstanceRow], names: Sequence[str]) -> LibraryVsSingle:
    alone = {n: sum(r.result(n).passed for r in rows) for n in names}
    first = [next(x for x in r.recordings if x.rank == 0) for r in rows]
    return LibraryVsSingle(
        instances=len(rows),
        library_passed=sum(r.library_passed for r in rows),
        alone=alone,
        first_ranked_passed=sum(f.passed for f in first),
        lost=sum(f.passed and not r.library_passed for f, r in zip(first, rows, strict=True)),
    )


def _pct(k: int, n: int) -> str:
    return f"{100 * k / n:.0f} %" if n else "–"


def _f(v: float) -> str:
    return "–" if math.isnan(v) else f"{v:.2f}"


def _region_table(coverage: Coverage, names: Sequence[str]) -> list[str]:
    lines = [
        "| region | x [m] | y [m] | instances | passed | p̂ | p_lower | recordings that pass "
        "there (alone / used) | dominant failure |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for rc in coverage.regions:
        r = rc.region
        covering = ", ".join(
            f"#{names.index(c.demonstration) + 1} {c.passed}/{c.used}" for c in rc.covering
        )
        lines.append(
            f"| {r.label} | {r.x_range[0]:.3f}–{r.x_range[1]:.3f} | "
            f"{r.y_range[0]:.3f}–{r.y_range[1]:.3f} | {rc.instances} | {rc.passed} | "
            f"{_f(rc.p_hat)} | {rc.p_lower:.2f} | {covering or 'none'} | "
            f"{rc.dominant_failure or '–'} |"
        )
    return lines


def _verdict(name: str, selection: Selection) -> str:
    if name in selection.keep:
        return f"keep (#{selection.keep.index(name) + 1} in the greedy order)"
    if name in selection.redo:
        return "redo (adds nothing and transfers poorly on its own)"
    return "drop or keep as a spare (the kept ones pass everything it passes)"


def _report(
    config: EvaluationConfig,
    rows: Sequence[InstanceRow],
    coverage: Coverage,
    selection: Selection,
    versus: LibraryVsSingle,
    run: dict[str, Any],
) -> str:
    names = list(config.names)
    n = len(rows)
    g = config.grid
    out = [
        f"# Library coverage: {config.name}",
        "",
        f"Written {datetime.now(UTC).isoformat(timespec='seconds')} from {n} of "
        f"{len(config.keys)} instances (`rows.jsonl`).",
        "",
        "## Set-up",
        "",
        f"- **Library**: {len(names)} recording(s): "
        + ", ".join(f"#{k + 1} `{name}`" for k, name in enumerate(names)),
        f"- **Regions**: {g.nx} × {g.ny} over the workspace x {g.x_range[0]:.3f}–"
        f"{g.x_range[1]:.3f} m, y {g.y_range[0]:.3f}–{g.y_range[1]:.3f} m; "
        f"{config.instances_per_region} instance(s) per region, seed {config.seed}.",
        f"- **Instances**: {config.distribution.describe()}.",
        f"- **Planning**: {config.method.value} method; each instance planned from the library "
        f"(at most {config.budget.max_recordings} recording(s), {config.budget.max_plans} "
        "candidate plans) with every check: reaches every pose, clear of the passive and the "
        "table, pours in — and every recording also on its own, for the comparison and the "
        "curve.",
        f"- **Bound**: one-sided lower bound on each region's success, {config.bound.value} "
        f"at {config.confidence:.0%} confidence.",
        f"- **Time**: {run.get('wall_s', 0.0):.1f} s wall over all sessions with "
        f"{run.get('workers', '?')} {run.get('backend', '?')} worker(s); "
        f"{run.get('plans', 0)} candidate plans.",
        "",
        "## Regions",
        "",
        *_region_table(coverage, names),
        "",
        f"Mean p_lower {coverage.mean_p_lower:.2f}, lowest {coverage.min_p_lower:.2f}; "
        f"{coverage.certified(selection.target)} of {len(g)} regions certified at "
        f"p_lower ≥ {selection.target:g}.",
        "",
        f"![coverage]({HEATMAP_FIGURE})",
        "",
        "## The library against each recording alone (same instances)",
        "",
        f"Library plans pass every check on **{versus.library_passed} of {n}** instances "
        f"({_pct(versus.library_passed, n)}); the best single recording, "
        f"`{versus.best_single[0]}`, passes {versus.best_single[1]} "
        f"({_pct(versus.best_single[1], n)}). The recording ranked first passes on its own "
        f"on {versus.first_ranked_passed}; the library failed on **{versus.lost}** of those.",
        "",
        "| # | recording | passes alone | used by the library (passed) | verdict |",
        "|---|---|---|---|---|",
    ]
    used = {
        name: sum(r.library_passed and r.library_demonstration == name for r in rows)
        for name in names
    }
    for k, name in enumerate(names):
        out.append(
            f"| {k + 1} | `{name}` | {versus.alone[name]} ({_pct(versus.alone[name], n)}) | "
            f"{used[name]} | {_verdict(name, selection)} |"
        )
    out += [
        "",
        "## How many demonstrations does this workspace need?",
        "",
        "Recordings added greedily by the mean lower bound they add (replayed from the rows, "
        "no re-planning; `planner.library.selection`):",
        "",
        f"| size | added | mean p_lower | min p_lower | regions ≥ {selection.target:g} | "
        "instances passed |",
        "|---|---|---|---|---|---|",
    ]
    for s in selection.steps:
        out.append(
            f"| {s.size} | {f'`{s.added}`' if s.added else '–'} | {s.mean_p_lower:.3f} | "
            f"{s.min_p_lower:.3f} | {s.certified} | {s.passed} |"
        )
    out += [
        "",
        f"![coverage curve]({CURVE_FIGURE})",
        "",
        f"- **Keep**: {', '.join(f'`{k}`' for k in selection.keep) or 'none'}.",
        f"- **Redo**: {', '.join(f'`{k}`' for k in selection.redo) or 'none'} "
        f"(add nothing and pass under {100 * REDO_BELOW:.0f} % of the instances alone).",
        f"- **Drop or spare**: {', '.join(f'`{k}`' for k in selection.drop) or 'none'}.",
        "",
    ]
    nxt = coverage.next_demonstration
    r = nxt.region
    out += [
        "## WHERE TO RECORD THE NEXT DEMONSTRATION",
        "",
        f"**Region {r.label}** (x {r.x_range[0]:.3f}–{r.x_range[1]:.3f} m, y "
        f"{r.y_range[0]:.3f}–{r.y_range[1]:.3f} m), **bowl at x = {nxt.x_m:.3f} m, "
        f"y = {nxt.y_m:.3f} m, yaw = {nxt.yaw_rad:.3f} rad ({math.degrees(nxt.yaw_rad):.0f}°)** "
        "in Baxter's base frame.",
        "",
        f"Why: {nxt.why}",
        "",
    ]
    return "\n".join(out)


def write_library_report(
    config: EvaluationConfig,
    rows: Sequence[InstanceRow],
    out_dir: str | Path,
    run: dict[str, Any] | None = None,
    target: float = DEFAULT_TARGET,
) -> Path:
    """Write ``coverage.json``, ``REPORT.md``, ``coverage.png`` and ``curve.png`` to ``out_dir``.

    Args:
        run: What the report says about the run (``wall_s``, ``workers``, ``backend``,
            ``plans``).
        target: Lower bound at which a region counts as certified.

    Returns:
        The report's path.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = rows_in_order(rows)
    names = config.names
    coverage = coverage_from_rows(rows, config.grid, names, config.confidence, config.bound)
    selection = greedy_selection(
        rows,
        names,
        config.grid,
        config.confidence,
        config.bound,
        config.budget.max_recordings,
        target,
    )
    versus = compare_with_single(rows, names)
    info = dict(run or {})
    write_coverage(
        out / COVERAGE_FILE,
        coverage,
        {
            "name": config.name,
            "seed": config.seed,
            "instances_per_region": config.instances_per_region,
            "instances": len(rows),
            "distribution": config.distribution.describe(),
            "method": config.method.value,
            "budget": {
                "max_recordings": config.budget.max_recordings,
                "max_plans": config.budget.max_plans,
            },
            "library_passed": versus.library_passed,
            "best_single": {"name": versus.best_single[0], "passed": versus.best_single[1]},
            "curve": [
                {
                    "size": s.size,
                    "added": s.added or None,
                    "mean_p_lower": round(s.mean_p_lower, 6),
                    "min_p_lower": round(s.min_p_lower, 6),
                    "certified": s.certified,
                    "passed": s.passed,
                }
                for s in selection.steps
            ],
            "keep": list(selection.keep),
            "redo": list(selection.redo),
            "drop": list(selection.drop),
        },
    )
    title = f"{config.name}: {len(rows)} instances, seed {config.seed}"
    figure_coverage(coverage, out / HEATMAP_FIGURE, title)
    figure_curve(selection, names, len(config.grid), out / CURVE_FIGURE, title)
    path = out / REPORT_FILE
    write_text_atomic(path, _report(config, rows, coverage, selection, versus, info))
    return path
