"""Turn a results file into ``REPORT.md`` with the paper's tables, the demonstration ranking
and the figures.

Every number comes from the rows of the results CSV (:mod:`planner.study.summary`); the config
only describes the sampling in the text, and the metadata sidecar only gives the wall time.
A study of another task kind than the paper's pour (a scoop) is reported by
:mod:`planner.study.report_checks` in that kind's words: its checks, per method, cell and n.

The report opens with the demonstrations ranked ("which recording should I keep?") and the
variants compared; then, for each variant, the cross-demonstration Tables I and II (every
demonstration's counted instances pooled).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from planner.errors import InvalidInputError
from planner.study.config import ExperimentConfig, config_to_dict, parse_config
from planner.study.figures import (
    figure_by_n,
    figure_demonstrations,
    figure_table_i,
    figure_table_ii,
    figure_tilt,
)
from planner.study.protocol import column_title
from planner.study.report_checks import check_report_lines, cm_range, write_check_figures
from planner.study.report_checks import markdown_table as _markdown_table
from planner.study.results import ResultRow, read_meta, read_results
from planner.study.summary import (
    BASELINE,
    BASELINE_WORSE_DEG,
    CFRAME,
    METHOD_TITLES,
    PAPER_HEAD_TO_HEAD,
    PAPER_TABLE_I,
    PAPER_TABLE_II,
    CellStats,
    HeadToHead,
    StudySummary,
    TransferStats,
    rank_demonstrations,
    summarize,
    transfer_stats,
)

__all__ = ["FIGURES", "report_text", "write_report"]


def _pct(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.0f}"


def _versus(cell: CellStats, counts: Mapping[str, int], methods: Sequence[str]) -> str:
    return " vs ".join(_pct(cell.percent(counts, m)) for m in methods)


def _grid(
    summary: StudySummary, render: Any, corner: str = "passive \\ primary"
) -> tuple[list[str], list[list[str]]]:
    """Rows = passive categories, columns = primary categories present (paper order)."""
    passives, primaries = summary.passives, summary.columns
    header = [corner, *(column_title(q) for q in primaries)]
    body = []
    for p in passives:
        row = [f"**{column_title(p)}**"]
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


def _config_lines(config: ExperimentConfig | None, demonstrations: Sequence[str]) -> list[str]:
    if config is None:
        return ["(no config recorded)"]
    per_unit = len(config.groups) * config.instances_per_group
    lines = [
        f"- Demonstrations: {', '.join(f'`{d}`' for d in demonstrations)}; methods: "
        f"{', '.join(config.methods)}; seed {config.seed}; "
        f"tilt threshold {config.tilt_threshold_deg:g}°; "
        f"region of interest: "
        + (
            f"{config.roi_factor:g} × closest approach"
            if config.roi_factor
            else "none (all guiding poses)"
        )
        + ".",
        f"- n values: {', '.join(f'{n:g}' for n in config.n_values)}; "
        f"{config.instances_per_n} instance(s) per n and group "
        f"({config.instances_per_group} per group, {per_unit} per demonstration and variant); "
        "n pairing: "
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
        "- Variants (product of lip rules × re-routing × candidate search): "
        + ", ".join(f"`{v.label}`" for v in config.variants)
        + "; every demonstration and variant is given the same draws (seeded per group, "
        "instance and attempt).",
    ]
    body = []
    for role in ("primary", "passive"):
        s = getattr(config, role)
        body.append(
            [
                role,
                f"a, b < {100 * s.thin_below_m:g} cm",
                f"h < {100 * s.short_below_m:g} cm",
                cm_range(s.ab_m.thin),
                cm_range(s.ab_m.fat),
                cm_range(s.h_m.short),
                cm_range(s.h_m.tall),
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


FIGURES = {
    "table1": "table1_collision_free.png",
    "table2": "table2_tilt.png",
    "tilt": "tilt_distribution.png",
    "by_n": "by_n.png",
}
DEMONSTRATIONS_FIGURE = "demonstrations.png"


def _paper_sections(summary: StudySummary, figures: Mapping[str, str], suffix: str) -> list[str]:
    """Tables I and II, head to head, pouring in, success and kinematic failures."""
    methods = summary.methods
    pair = tuple(methods) == (CFRAME, BASELINE)
    out = [
        f"## Table I — % collision-free plans (counted instances){suffix}",
        "",
    ]
    out += _markdown_table(*_grid(summary, lambda c: _table_i_cell(c, methods)))
    out += [
        "",
        f"![Table I]({figures['table1']})",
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
        "## Table II — [min, max] of the max tilt outside the rim [deg] "
        f"(collision-free counted){suffix}",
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
    out += [
        "",
        f"![Table II]({figures['table2']})",
        "",
        f"## Head to head (tilt outside rim){suffix}",
        "",
    ]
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
        f"![tilt distribution]({figures['tilt']})",
        "",
        f"## Pouring in — % of counted instances whose contents go in{suffix}",
        "",
    ]
    out += _markdown_table(*_grid(summary, lambda c: _versus(c, c.pours_in, methods)))
    out += [
        "",
        f"## Full success — % collision-free, pouring in and off the table{suffix}",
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
        f"![by n]({figures['by_n']})",
        "",
        f"## Kinematic failures{suffix}",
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
    return out


def _stats_row(s: TransferStats, first: Sequence[str]) -> list[str]:
    tilt = "–" if math.isnan(s.median_tilt_deg) else f"{s.median_tilt_deg:.0f}"
    return [
        *first,
        str(s.plans),
        _pct(s.reach_pct),
        _pct(s.usable_pct),
        f"{_pct(s.collision_free_pct)} ({s.collision_free}/{s.counted})",
        f"{_pct(s.pours_in_pct)} ({s.pours_in}/{s.counted})",
        tilt,
    ]


_STATS_HEADER = [
    "plans",
    "reach %",
    "usable %",
    "collision-free % (counted)",
    "pours in % (counted)",
    "median tilt [deg]",
]


def _demonstration_lines(rows: Sequence[ResultRow], figure: str) -> list[str]:
    ranking = rank_demonstrations(rows)
    several_variants = len({s.variant for s in ranking}) > 1
    method = METHOD_TITLES.get(ranking[0].method, ranking[0].method)
    first = ["rank", "demonstration", *(["variant"] if several_variants else [])]
    body = [
        _stats_row(
            s, [str(k), f"`{s.demonstration}`", *([f"`{s.variant}`"] if several_variants else [])]
        )
        for k, s in enumerate(ranking, start=1)
    ]
    return [
        f"## Demonstrations, best first ({method})",
        "",
        "Which recording should I keep? Per demonstration"
        + (" and variant" if several_variants else "")
        + f", {method} over every attempt: *reach* = % of plans reaching the goal within the "
        "joint limits; *usable* = % of plans that also are collision-free, off the table and "
        "pour in (the chance that a new placement gets a plan one can run; the ranking); "
        "collision-free and pouring in over the counted instances (Table I's definition); "
        "median of the max tilt outside the rim over the counted collision-free plans.",
        "",
        *_markdown_table([*first, *_STATS_HEADER], body),
        "",
        f"![demonstrations]({figure})",
        "",
    ]


def _variant_lines(rows: Sequence[ResultRow]) -> list[str]:
    stats = transfer_stats(rows, by_demonstration=False)
    methods = summarize(rows).methods
    variants = list(dict.fromkeys(r.variant for r in rows))
    table = {(s.variant, s.method): s for s in stats}
    body = [
        _stats_row(table[(v, m)], [f"`{v}`", METHOD_TITLES.get(m, m)])
        for v in variants
        for m in methods
        if (v, m) in table
    ]
    return [
        "## Variants and methods, every demonstration pooled",
        "",
        *_markdown_table(["variant", "method", *_STATS_HEADER], body),
        "",
    ]


def _figure_names(variant: str | None) -> dict[str, str]:
    if variant is None:
        return dict(FIGURES)
    return {k: v.replace(".png", f"_{variant}.png") for k, v in FIGURES.items()}


def report_text(
    rows: Sequence[ResultRow],
    config: ExperimentConfig | None,
    meta: Mapping[str, Any] | None,
    results_name: str,
) -> str:
    """The whole ``REPORT.md``."""
    summary = summarize(rows)
    if rows and rows[0].task != "pour":
        lines = check_report_lines(rows, config, _run_lines(meta, summary), results_name)
        return "\n".join(lines).rstrip("\n") + "\n"
    methods = summary.methods
    vs = " vs ".join(METHOD_TITLES.get(m, m) for m in methods)
    pair = tuple(methods) == (CFRAME, BASELINE)
    title = config.name if config else "study"
    demonstrations = list(dict.fromkeys(r.demonstration for r in rows))
    variants = list(dict.fromkeys(r.variant for r in rows))
    out = [
        f"# Kinematic-simulation study `{title}`",
        "",
        f"Computed from `{results_name}` ({summary.rows} rows) by `planner.study.report`. "
        f"Every cell of Tables I and II reads **{vs}**"
        + (", the paper's value beside it (REFERENCE §2)." if pair else "."),
        "",
        "## Setup",
        "",
        *_config_lines(config, demonstrations),
        "",
        "## Run",
        "",
        *_run_lines(meta, summary),
        "",
        *_demonstration_lines(rows, DEMONSTRATIONS_FIGURE),
        *_variant_lines(rows),
    ]
    for variant in variants:
        several = len(variants) > 1
        part = [r for r in rows if r.variant == variant] if several else list(rows)
        suffix = f" — variant `{variant}`" if several else ""
        if len(demonstrations) > 1:
            suffix += f", {len(demonstrations)} demonstrations pooled"
        out += _paper_sections(summarize(part), _figure_names(variant if several else None), suffix)
        out.append("")
    return "\n".join(out).rstrip("\n") + "\n"


def write_report(
    results_path: str | Path,
    out_dir: str | Path,
    config: ExperimentConfig | None = None,
) -> Path:
    """Write ``REPORT.md``, the PNG figures and ``config.json`` into ``out_dir``.

    Args:
        results_path: CSV written by :func:`planner.study.runner.run_experiment`.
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
            config = parse_config(meta["config"], source=f"{results} metadata")
        except InvalidInputError:
            config = None  # a config of another version; the report still has the numbers
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    variants = list(dict.fromkeys(r.variant for r in rows))
    if rows[0].task != "pour":
        write_check_figures(rows, out)
        variants = []  # the pour's figures are not this kind's
    for variant in variants:
        several = len(variants) > 1
        part = [r for r in rows if r.variant == variant] if several else list(rows)
        names = _figure_names(variant if several else None)
        summary = summarize(part)
        figure_table_i(summary, out / names["table1"])
        figure_table_ii(summary, out / names["table2"])
        figure_tilt(part, summary, out / names["tilt"])
        figure_by_n(summary, out / names["by_n"])
    if variants:
        figure_demonstrations(rank_demonstrations(rows), out / DEMONSTRATIONS_FIGURE)
    if config is not None:
        (out / "config.json").write_text(
            json.dumps(config_to_dict(config), indent=2) + "\n", encoding="utf-8"
        )
    report = out / "REPORT.md"
    report.write_text(report_text(rows, config, meta, results.name), encoding="utf-8")
    return report
