"""``REPORT.md`` of a study whose task kind is not the paper's pour (a scoop): the kind's
checks counted per method, per cell and per n, head to head on the same instances, and, when
the C-frames pass every check less often than the baseline, which check and which instances.

The words come from the kind (:func:`planner.study.tasks.study_task`); every number from the
rows (:func:`planner.study.summary.check_counts`, :func:`~planner.study.summary.summarize`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from planner.study.config import ExperimentConfig, Interval
from planner.study.figures import figure_check_grid, figure_checks, figure_checks_by_n
from planner.study.protocol import column_title
from planner.study.results import ResultRow
from planner.study.summary import (
    BASELINE,
    CFRAME,
    METHOD_TITLES,
    CheckCounts,
    StudySummary,
    check_counts,
    summarize,
)
from planner.study.tasks import StudyTask, study_task

__all__ = [
    "CHECK_FIGURES",
    "check_report_lines",
    "cm_range",
    "markdown_table",
    "write_check_figures",
]

CHECK_FIGURES = {
    "checks": "checks.png",
    "grid": "passed_by_cell.png",
    "by_n": "passed_by_n.png",
}
_LOSSES_LISTED = 12  # instances named where the C-frames fail and the baseline passes


def _title(method: str) -> str:
    return METHOD_TITLES.get(method, method)


def _pct(part: int, whole: int) -> str:
    return "–" if not whole else f"{100.0 * part / whole:.0f}"


def markdown_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in body]


def cm_range(interval: Interval) -> str:
    return f"[{100 * interval.low:.2f}, {100 * interval.high:.2f}) cm"


def _cells(rows: Sequence[ResultRow]) -> dict[tuple[str, str], list[ResultRow]]:
    cells: dict[tuple[str, str], list[ResultRow]] = {}
    for r in rows:
        cells.setdefault((r.passive_category, r.primary_category), []).append(r)
    return cells


def _grid(
    summary: StudySummary,
    cells: Mapping[tuple[str, str], Any],
    render: Callable[[Any], str],
    corner: str,
) -> list[str]:
    header = [corner, *(column_title(q) for q in summary.columns)]
    body = [
        [f"**{column_title(p)}**"]
        + [render(cells[(p, q)]) if (p, q) in cells else "–" for q in summary.columns]
        for p in summary.passives
    ]
    return markdown_table(header, body)


# ------------------------------------------------------------------------------ sections


def _setup_lines(
    config: ExperimentConfig | None, task: StudyTask, demonstrations: Sequence[str]
) -> list[str]:
    if config is None:
        return ["(no config recorded)"]
    c = config
    lines = [
        f'- Task: **{task.gerund}** (`"task": "{task.kind.value}"`). Demonstrations: '
        f"{', '.join(f'`{d}`' for d in demonstrations)}; methods: {', '.join(c.methods)}; "
        f"seed {c.seed}; region of interest: "
        + (f"{c.roi_factor:g} × closest approach" if c.roi_factor else "none")
        + ".",
        f"- Rows of the tables: the passive's size categories; columns: the {task.columns}s "
        f"({', '.join(c.selected_columns)}). n values (the passive's): "
        f"{', '.join(f'{n:g}' for n in c.n_values)}; {c.instances_per_n} instance(s) per n and "
        f"group ({c.instances_per_group} per group, "
        f"{len(c.groups) * c.instances_per_group} per demonstration and variant).",
        f"- Resampling: an instance where any method misses the goal is drawn again, up to "
        f"{c.max_attempts} draws; every draw is in the results (`attempt`, `counted`). Only "
        "counted instances (every method reached the goal on the same draw) enter the checks.",
        f"- Passive base uniform on x ∈ [{c.table.x_m.low}, {c.table.x_m.high}] m, y ∈ "
        f"[{c.table.y_m.low}, {c.table.y_m.high}] m, yaw ∈ [{c.table.yaw_deg.low:g}, "
        f"{c.table.yaw_deg.high:g}]°, on the table.",
        "- Variants: "
        + ", ".join(f"`{v.label}`" for v in c.variants)
        + " (`+search`: the candidate search, C-frames only; the baseline stays the published "
        "one); every variant is given the same draws.",
        "",
        "Passive categories and sampling ranges (a and b drawn independently, uniform):",
        "",
    ]
    s = c.passive
    lines += markdown_table(
        ["container", "thin if", "short if", "thin a, b", "fat a, b", "short h", "tall h"],
        [
            [
                "passive",
                f"a, b < {100 * s.thin_below_m:g} cm",
                f"h < {100 * s.short_below_m:g} cm",
                cm_range(s.ab_m.thin),
                cm_range(s.ab_m.fat),
                cm_range(s.h_m.short),
                cm_range(s.h_m.tall),
            ]
        ],
    )
    if c.tools:
        lines += [
            "",
            "Tools (the columns; bowl a and b drawn independently, uniform; each held as the "
            "demonstration holds its own tool: the same rotation in the gripper, the handle's "
            "end — a cup's back rim — where the demonstrated handle's end is):",
            "",
        ]
        lines += markdown_table(
            ["tool", "shape", "bowl a, b", "bowl depth h", "bowl n", "handle", "source"],
            [
                [
                    f"`{name}`",
                    t.shape,
                    cm_range(t.bowl_ab_m),
                    cm_range(t.bowl_h_m),
                    f"{t.bowl_n:g}",
                    cm_range(t.handle_length_m) if t.handle_length_m else "none",
                    t.source or "–",
                ]
                for name, t in c.tools.items()
            ],
        )
    lines += ["", "The checks (each counted per plan):", ""]
    lines += [f"- **{ch.title}**: {ch.words}." for ch in task.checks]
    lines += [
        "- **passed every check**: reached the goal within the joint limits and every check "
        "above holds (what a plan needs to be exported to the robot)."
    ]
    return lines


def _check_table(counts: CheckCounts, task: StudyTask, methods: Sequence[str]) -> list[str]:
    def cell(count: int, whole: int) -> str:
        return f"{_pct(count, whole)} ({count}/{whole})"

    body = [
        ["reached the goal (% of plans, every attempt)"]
        + [cell(counts.reached[m], counts.plans[m]) for m in methods]
    ]
    body += [
        [f"{ch.title} (% of counted)"]
        + [cell(counts.holds[ch.name][m], counts.counted) for m in methods]
        for ch in task.checks
    ]
    body += [
        ["**passed every check** (% of counted)"]
        + [f"**{cell(counts.passed[m], counts.counted)}**" for m in methods]
    ]
    if len(methods) > 1:
        body += [
            ["passed, the other method not (instances)"]
            + [str(counts.only_passed[m]) for m in methods]
        ]
    return markdown_table(["check", *(_title(m) for m in methods)], body)


def _losses(
    rows: Sequence[ResultRow], task: StudyTask, counts: CheckCounts, methods: Sequence[str]
) -> list[str]:
    """Where the C-frames fail a check the baseline passes, and the instances they lose."""
    if CFRAME not in methods or BASELINE not in methods:
        return []
    out = [
        "Head to head per check (counted instances where one method alone fails it):",
        "",
    ]
    out += markdown_table(
        ["check", "C-frames alone fail", "baseline alone fails"],
        [
            [
                ch.title,
                str(counts.check_disagreements[ch.name][CFRAME]),
                str(counts.check_disagreements[ch.name][BASELINE]),
            ]
            for ch in task.checks
        ],
    )
    by_key: dict[Any, dict[str, ResultRow]] = {}
    for r in rows:
        if r.counted:
            by_key.setdefault(r.key, {})[r.method] = r
    lost = [
        c
        for c in by_key.values()
        if CFRAME in c and BASELINE in c and task.passed(c[BASELINE]) and not task.passed(c[CFRAME])
    ]
    out += [""]
    if counts.passed[CFRAME] >= counts.passed[BASELINE]:
        out += [
            f"C-frames pass every check at least as often as the baseline "
            f"({counts.passed[CFRAME]} vs {counts.passed[BASELINE]} of {counts.counted}); "
            f"the baseline alone passes {len(lost)} instance(s)."
        ]
    else:
        out += [
            f"**C-frames pass every check less often than the baseline** "
            f"({counts.passed[CFRAME]} vs {counts.passed[BASELINE]} of {counts.counted})."
        ]
    if not lost:
        return out
    failed: dict[str, int] = {}
    for c in lost:
        for ch in task.checks:
            if not ch.holds(c[CFRAME]):
                failed[ch.title] = failed.get(ch.title, 0) + 1
    out += [
        f"In the {len(lost)} instance(s) the baseline passes and the C-frames do not, the "
        "C-frame plan fails: "
        + ", ".join(f"{name} in {k}" for name, k in sorted(failed.items(), key=lambda x: -x[1]))
        + ". "
        + ("The first ones:" if len(lost) > _LOSSES_LISTED else "They are:"),
        "",
    ]
    body = []
    for c in lost[:_LOSSES_LISTED]:
        r = c[CFRAME]
        body.append(
            [
                f"{column_title(r.passive_category)} / {r.primary_category}",
                f"{r.instance}.{r.attempt}",
                f"{r.passive_n:g}",
                f"{200 * r.passive_a_m:.1f} × {200 * r.passive_b_m:.1f} × "
                f"{100 * r.passive_h_m:.1f}",
                f"{200 * r.primary_a_m:.1f} × {200 * r.primary_b_m:.1f} × "
                f"{100 * r.primary_h_m:.1f}, handle {100 * r.tool_handle_m:.1f}",
                ", ".join(ch.title for ch in task.checks if not ch.holds(r)),
                f"{100 * r.tip_depth_m:.1f}",
                f"{r.max_carry_tilt_deg:.0f}",
            ]
        )
    out += markdown_table(
        [
            "cell",
            "instance.attempt",
            "n",
            "passive [cm]",
            f"{task.held} bowl [cm]",
            "C-frames fail",
            "tip depth [cm]",
            "carry tilt [deg]",
        ],
        body,
    )
    return out


def _quality_lines(rows: Sequence[ResultRow], methods: Sequence[str]) -> list[str]:
    body = []
    for m in methods:
        entered = [r for r in rows if r.counted and r.method == m and r.tip_enters]
        depth = np.array([r.tip_depth_m for r in entered]) * 100.0
        tilt = np.array([r.max_carry_tilt_deg for r in entered])
        body.append(
            [
                _title(m),
                str(len(entered)),
                "–"
                if not len(depth)
                else f"{np.median(depth):.1f} [{depth.min():.1f}, {depth.max():.1f}]",
                "–"
                if not len(tilt)
                else f"{np.median(tilt):.0f} [{tilt.min():.0f}, {tilt.max():.0f}]",
            ]
        )
    return markdown_table(
        [
            "method",
            "counted plans whose tip reaches the contents",
            "tip depth below the rim, median [min, max] [cm]",
            "largest bowl tilt over the carry, median [min, max] [deg]",
        ],
        body,
    )


def _cell_check_lines(
    summary: StudySummary, rows: Sequence[ResultRow], task: StudyTask, methods: Sequence[str]
) -> list[str]:
    counts = {cell: check_counts(part, task) for cell, part in _cells(rows).items()}
    vs = " vs ".join(_title(m) for m in methods)
    corner = f"passive \\ {task.columns}"
    out = [f"**Passed every check** (% of counted, {vs}):", ""]
    out += _grid(
        summary,
        counts,
        lambda c: " vs ".join(_pct(c.passed[m], c.counted) for m in methods) + f" (of {c.counted})",
        corner,
    )
    for ch in task.checks:

        def holds(c: CheckCounts, name: str = ch.name) -> str:
            return " vs ".join(_pct(c.holds[name][m], c.counted) for m in methods)

        out += ["", f"{ch.title[0].upper()}{ch.title[1:]} (% of counted, {vs}):", ""]
        out += _grid(summary, counts, holds, corner)
    return out


def _column_lines(
    summary: StudySummary, rows: Sequence[ResultRow], task: StudyTask, methods: Sequence[str]
) -> list[str]:
    """Per column (a tool), each check and every check: % of counted, per method."""
    counts = {
        q: check_counts([r for r in rows if r.primary_category == q], task) for q in summary.columns
    }
    body = [
        [f"{ch.title}"]
        + [
            " vs ".join(_pct(counts[q].holds[ch.name][m], counts[q].counted) for m in methods)
            for q in summary.columns
        ]
        for ch in task.checks
    ]
    body.append(
        ["**passed every check**"]
        + [
            " vs ".join(_pct(counts[q].passed[m], counts[q].counted) for m in methods)
            for q in summary.columns
        ]
    )
    body.append(["counted instances"] + [str(counts[q].counted) for q in summary.columns])
    return markdown_table(
        [f"check \\ {task.columns}", *(column_title(q) for q in summary.columns)], body
    )


def _n_lines(rows: Sequence[ResultRow], task: StudyTask, methods: Sequence[str]) -> list[str]:
    ns = sorted({r.passive_n for r in rows})
    body = []
    for n in ns:
        c = check_counts([r for r in rows if r.passive_n == n], task)
        body.append([f"{n:g}", str(c.counted)] + [_pct(c.passed[m], c.counted) for m in methods])
    return markdown_table(
        ["passive n", "counted", *(f"{_title(m)} passed %" for m in methods)], body
    )


def _kinematic_lines(summary: StudySummary, methods: Sequence[str], corner: str) -> list[str]:
    out = [
        "Per cell: counted / instances; attempts; attempts where any method missed the goal "
        f"(then: {', '.join(_title(m) for m in methods)} missed); instances given up.",
        "",
    ]
    out += _grid(
        summary,
        summary.cells,
        lambda c: (
            f"{c.counted}/{c.instances}; {c.attempts}; {c.failed_attempts} ("
            + ", ".join(str(c.method_failures[m]) for m in methods)
            + f"); {c.exhausted}"
        ),
        corner,
    )
    statuses = sorted({s for d in summary.status_counts.values() for s in d})
    out += ["", "Kinematic status of every plan (all attempts):", ""]
    out += markdown_table(
        ["method", *statuses],
        [
            [_title(m), *(str(summary.status_counts[m].get(s, 0)) for s in statuses)]
            for m in methods
        ],
    )
    return out


def _figure_names(variant: str | None) -> dict[str, str]:
    if variant is None:
        return dict(CHECK_FIGURES)
    return {k: v.replace(".png", f"_{variant}.png") for k, v in CHECK_FIGURES.items()}


def _variant_parts(rows: Sequence[ResultRow]) -> list[tuple[str | None, list[ResultRow]]]:
    variants = list(dict.fromkeys(r.variant for r in rows))
    if len(variants) == 1:
        return [(None, list(rows))]
    return [(v, [r for r in rows if r.variant == v]) for v in variants]


def check_report_lines(
    rows: Sequence[ResultRow],
    config: ExperimentConfig | None,
    run_lines: Sequence[str],
    results_name: str,
) -> list[str]:
    """The whole report of a study of ``rows[0].task``, as lines."""
    task = study_task(rows[0].task)
    methods = summarize(rows).methods
    vs = " vs ".join(_title(m) for m in methods)
    title = config.name if config else "study"
    demonstrations = list(dict.fromkeys(r.demonstration for r in rows))
    parts = _variant_parts(rows)
    out = [
        f"# Kinematic-simulation study `{title}` — {task.gerund}",
        "",
        f"Computed from `{results_name}` ({len(rows)} rows) by `planner.study.report`: the "
        f"paper's protocol (REFERENCE §2) for {task.gerund}, both methods planning the same "
        f"instances. Cells read **{vs}**. The paper has no {task.gerund} study, so there are "
        "no paper values beside them.",
        "",
        "## Setup",
        "",
        *_setup_lines(config, task, demonstrations),
        "",
        "## Run",
        "",
        *run_lines,
        "",
    ]
    if len(parts) > 1:
        out += ["## Variants: passed every check", ""]
        body = []
        for variant, part in parts:
            c = check_counts(part, task)
            body.append(
                [f"`{variant}`", str(c.counted)]
                + [f"{_pct(c.passed[m], c.counted)} ({c.passed[m]})" for m in methods]
            )
        out += markdown_table(
            ["variant", "counted", *(f"{_title(m)} % (n)" for m in methods)], body
        )
        out += [""]
    corner = f"passive \\ {task.columns}"
    for variant, part in parts:
        suffix = f" — variant `{variant}`" if variant else ""
        figures = _figure_names(variant)
        summary = summarize(part)
        counts = check_counts(part, task)
        out += [
            f"## The {task.gerund} checks, {vs}{suffix}",
            "",
            *_check_table(counts, task, methods),
            "",
            f"![checks]({figures['checks']})",
            "",
            *_losses(part, task, counts, methods),
            "",
            f"## Per {task.columns}{suffix}",
            "",
            f"Each check per {task.columns}, % of counted instances ({vs}):",
            "",
            *_column_lines(summary, part, task, methods),
            "",
            f"## Per cell{suffix}",
            "",
            *_cell_check_lines(summary, part, task, methods),
            "",
            f"![passed by cell]({figures['grid']})",
            "",
            f"## Depth and carry{suffix}",
            "",
            *_quality_lines(part, methods),
            "",
            f"## By the passive's n{suffix}",
            "",
            *_n_lines(part, task, methods),
            "",
            f"![passed by n]({figures['by_n']})",
            "",
            f"## Kinematic failures{suffix}",
            "",
            *_kinematic_lines(summary, methods, corner),
            "",
        ]
    return out


def write_check_figures(rows: Sequence[ResultRow], out: Path) -> None:
    """The figures :func:`check_report_lines` links, into ``out``."""
    task = study_task(rows[0].task)
    for variant, part in _variant_parts(rows):
        names = _figure_names(variant)
        summary = summarize(part)
        counts = check_counts(part, task)
        cells = {cell: check_counts(p, task) for cell, p in _cells(part).items()}
        ns = sorted({r.passive_n for r in part})
        by_n = {n: check_counts([r for r in part if r.passive_n == n], task) for n in ns}
        title = f" — {variant}" if variant else ""
        figure_checks(counts, task, summary.methods, out / names["checks"], title)
        figure_check_grid(summary, cells, task, out / names["grid"], title)
        figure_checks_by_n(by_n, summary.methods, out / names["by_n"], title)
