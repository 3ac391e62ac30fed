"""The verdict table of the shown plans: one column per method, one row per check.

The rows are data (one :class:`VerdictRow` each), one tuple per task kind
(:data:`ROWS_BY_TASK`: :data:`VERDICT_ROWS` for pours, :data:`SCOOP_VERDICT_ROWS` for
scoops); :func:`verdict_markdown` takes the rows of the plans' kind. A plan made from the
library adds the recording it used and what it tried (:func:`library_words`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from app.scene.plan_view import PlanView
from app.scene.style import METHOD_RGB, swatch
from planner.cframes import PassiveHeading

__all__ = [
    "NOT_CHECKED",
    "ROWS_BY_TASK",
    "SCOOP_VERDICT_ROWS",
    "VERDICT_ROWS",
    "VerdictRow",
    "failure_words",
    "library_words",
    "rows_for",
    "verdict_markdown",
]

NOT_CHECKED = "—"


def _yes_no(ok: bool, yes: str, no: str) -> str:
    return f"✓ {yes}" if ok else f"✗ {no}"


def _chosen(view: PlanView) -> str:
    """What the C-frame candidate search picked (lip, heading, repairs), for the verdict."""
    r = view.report
    if view.method != "cframe" or not r.lip_label:
        return "—"
    parts = [f"lip {r.lip_label} ({r.lip_angle_deg:.0f}°, {r.lip_rule} rule)"]
    heading = PassiveHeading(r.passive_heading).words
    if heading is not None:
        parts.append(heading)
    if r.approach_poses:
        parts.append("carried upright to above the passive")
    if r.lift_m > 0.0:
        parts.append(f"lifted ≤ {r.lift_m * 100:.1f} cm")
    if r.pour_scale < 1.0:
        parts.append(f"pour narrowed {r.pour_scale:.2f}×")
    parts.append(f"{r.candidates_tried} tried")
    return "; ".join(parts)


@dataclass(frozen=True)
class VerdictRow:
    """One row of the verdict table.

    Attributes:
        label: The row's heading.
        cell: The cell of one plan.
        checked: A check of the task: reads :data:`NOT_CHECKED` for a path that stops short.
        shown: Whether the row is shown for these plans (default: always).
    """

    label: str
    cell: Callable[[PlanView], str]
    checked: bool = False
    shown: Callable[[Sequence[PlanView]], bool] = lambda views: True


def _goal(view: PlanView) -> str:
    r = view.report
    return _yes_no(r.reached_goal, "yes, approach re-routed" if r.rerouted else "yes", "no")


def _collision_free(view: PlanView) -> str:
    r = view.report
    return _yes_no(r.collision_free, "yes", f"no ({len(r.colliding_steps)} steps)")


def library_words(view: PlanView, short: bool = True) -> str:
    """Which recording a library plan used and, briefly, what became of the others."""
    lib = view.library
    if lib is None:
        return "—"
    head = f"{view.used_demonstration} ({len(lib.tried)} of {len(lib.attempts)} tried"
    if short:
        return head + ")"
    others = [f"{a.demonstration}: {a.reason}" for a in lib.attempts if not a.taken]
    return head + ")" + ("; " + "; ".join(others) if others else "")


def _shown_for_library(views: Sequence[PlanView]) -> bool:
    return any(v.library is not None for v in views)


def _carried_level(view: PlanView) -> str:
    r = view.report
    words = f"{r.max_carry_tilt_deg:.1f}° ≤ {r.level_tolerance_deg:.0f}°"
    if r.carried_level:
        return f"✓ {words}"
    if not r.tip_enters:
        return "✗ nothing carried out"
    if r.max_carry_tilt_deg <= r.level_tolerance_deg:
        return "✗ never lifted out"
    return f"✗ {r.max_carry_tilt_deg:.1f}° > {r.level_tolerance_deg:.0f}°"


def _tip_enters(view: PlanView) -> str:
    depth_cm = 100.0 * view.report.tip_depth_m
    return _yes_no(
        view.report.tip_enters, f"{depth_cm:.1f} cm below the rim", f"{depth_cm:.1f} cm deep"
    )


def _table_clear(view: PlanView) -> str:
    """The planner's swept table check (its steps are the ones the plot shades)."""
    steps = len(view.table_steps)
    no = f"no ({steps} steps)" if steps else "no"
    return _yes_no(view.report.table_collision_free, "yes", no)


def _tool(view: PlanView) -> str:
    tool = view.report.tool
    if not tool:
        return "—"
    head = tool.split(";")[0]  # shape and sizes; the tip's place is in the status line
    return head + (" (estimated)" if view.report.tool_estimated else "")


def failure_words(view: PlanView) -> str:
    """Why the plan does not pass, in the verdict's words for people ("" when it passes)."""
    if view.passed:
        return ""
    return "; ".join(view.reasons()) or str(view.export_refusal)


def _steps_duration(view: PlanView) -> str:
    """Rows and playback time; a path that stops short has no robot playback to time (its
    rows are the solver's attempts, which may wander for minutes at robot speed)."""
    if not view.report.reached_goal:
        return f"{view.steps} · — (stops short of the goal)"
    return f"{view.steps} · {view.time_s[-1]:.1f} s"


_RECORDING_ROW = VerdictRow("Recording used", library_words, shown=_shown_for_library)
_TAIL_ROWS: tuple[VerdictRow, ...] = (
    VerdictRow("Why not", lambda v: failure_words(v) or "—"),
    VerdictRow(
        "C-frames chosen", _chosen, shown=lambda views: any(v.method == "cframe" for v in views)
    ),
    VerdictRow("Robot CSV", lambda v: _yes_no(v.export_refusal is None, "passed", "withheld")),
    VerdictRow("Steps · duration", lambda v: _steps_duration(v)),
    VerdictRow("Planning time", lambda v: f"{v.report.planning_time_s:.2f} s"),
    VerdictRow("Plan id", lambda v: str(v.plan_id) if v.plan_id is not None else "not saved"),
)

# The rows of a scoop, top to bottom (planner.tasks.scoop's checks (a)–(d)).
SCOOP_VERDICT_ROWS: tuple[VerdictRow, ...] = (
    _RECORDING_ROW,
    VerdictRow("Goal reached", _goal),
    VerdictRow("Tip enters the contents", _tip_enters, checked=True),
    # The tool against the passive's wall and bottom (its cavity is free space).
    VerdictRow("Walls and bottom clear", _collision_free, checked=True),
    VerdictRow("Carried level", _carried_level, checked=True),
    VerdictRow(
        "Table clear",
        _table_clear,
        checked=True,
    ),
    VerdictRow("Tool", _tool),
    *_TAIL_ROWS,
)

# The rows of a pour, top to bottom.
VERDICT_ROWS: tuple[VerdictRow, ...] = (
    _RECORDING_ROW,
    VerdictRow("Goal reached", _goal),
    VerdictRow("Collision-free", _collision_free, checked=True),
    VerdictRow(
        "Table clear",
        _table_clear,
        checked=True,
    ),
    VerdictRow("Pours in", lambda v: _yes_no(v.report.pours_in, "yes", "no"), checked=True),
    VerdictRow(
        "Max tilt outside rim", lambda v: f"{v.report.max_tilt_outside_deg:.1f}°", checked=True
    ),
    *_TAIL_ROWS,
)

ROWS_BY_TASK: dict[str, tuple[VerdictRow, ...]] = {
    "pour": VERDICT_ROWS,
    "scoop": SCOOP_VERDICT_ROWS,
}


def rows_for(views: Sequence[PlanView]) -> tuple[VerdictRow, ...]:
    """The rows of the plans' task kind (the shown plans are all of one kind)."""
    kind = views[0].task if views else "pour"
    return ROWS_BY_TASK.get(kind, VERDICT_ROWS)


def verdict_markdown(views: Sequence[PlanView], rows: Sequence[VerdictRow] | None = None) -> str:
    """A table of the verdicts, one column per plan (headed in the method's colour), with
    ``rows`` (default: those of the plans' kind, :func:`rows_for`)."""
    if not views:
        return "No plan yet: press **Plan**."
    rows = rows_for(views) if rows is None else rows
    header = [swatch(METHOD_RGB[v.method], f"**{v.title}**") for v in views]
    lines = [
        "| " + " | ".join(["", *header]) + " |",
        "|" + "---|" * (len(views) + 1),
    ]
    for row in rows:
        if not row.shown(views):
            continue
        # The checks of a path that stops short say nothing about the task: not "✓".
        cells = [
            row.cell(v) if not row.checked or v.report.reached_goal else NOT_CHECKED for v in views
        ]
        lines.append("| " + " | ".join([row.label, *cells]) + " |")
    return "\n".join(lines)
