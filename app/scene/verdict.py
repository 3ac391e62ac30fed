"""The verdict table of the shown plans: one column per method, one row per check."""

from __future__ import annotations

from collections.abc import Sequence

from app.scene.plan_view import PlanView
from app.scene.style import METHOD_RGB, swatch

__all__ = ["NOT_CHECKED", "verdict_markdown"]

NOT_CHECKED = "—"


def _yes_no(ok: bool, yes: str, no: str) -> str:
    return f"✓ {yes}" if ok else f"✗ {no}"


def _chosen(view: PlanView) -> str:
    """What the C-frame candidate search picked (lip, heading, repairs), for the verdict."""
    r = view.report
    if view.method != "cframe" or not r.get("lip_label"):
        return "—"
    parts = [f"lip {r['lip_label']} ({r['lip_angle_deg']:.0f}°, {r['lip_rule']} rule)"]
    if r.get("passive_heading") == "demonstration":
        parts.append("demonstrated heading")
    if r.get("lift_m", 0.0) > 0.0:
        parts.append(f"lifted ≤ {r['lift_m'] * 100:.1f} cm")
    if r.get("pour_scale", 1.0) < 1.0:
        parts.append(f"pour narrowed {r['pour_scale']:.2f}×")
    parts.append(f"{r.get('candidates_tried', 1)} tried")
    return "; ".join(parts)


def verdict_markdown(views: Sequence[PlanView]) -> str:
    """A table of the verdicts, one column per plan (headed in the method's colour)."""
    if not views:
        return "No plan yet: press **Plan**."
    rows: list[tuple[str, list[str]]] = [
        ("", [swatch(METHOD_RGB[v.method], f"**{v.title}**") for v in views])
    ]

    def row(label: str, cells: list[str]) -> None:
        rows.append((label, cells))

    reports = [v.report for v in views]
    reached = [bool(r["reached_goal"]) for r in reports]

    def checked(cells: list[str]) -> list[str]:
        # The checks of a path that stops short say nothing about the task: not "✓".
        return [cell if ok else NOT_CHECKED for cell, ok in zip(cells, reached, strict=True)]

    row(
        "Goal reached",
        [
            _yes_no(
                r["reached_goal"],
                "yes, approach re-routed" if r.get("rerouted") else "yes",
                "no",
            )
            for r in reports
        ],
    )
    row(
        "Collision-free",
        checked(
            [
                _yes_no(r["collision_free"], "yes", f"no ({len(r['colliding_steps'])} steps)")
                for r in reports
            ]
        ),
    )
    row("Table clear", checked([_yes_no(r["table_collision_free"], "yes", "no") for r in reports]))
    row("Pours in", checked([_yes_no(r["pours_in"], "yes", "no") for r in reports]))
    row("Max tilt outside rim", checked([f"{r['max_tilt_outside_deg']:.1f}°" for r in reports]))
    row("Why not", ["; ".join(v.reasons()) or "—" for v in views])
    if any(v.method == "cframe" for v in views):
        row("C-frames chosen", [_chosen(v) for v in views])
    row("Robot CSV", [_yes_no(v.export_refusal is None, "passed", "withheld") for v in views])
    row("Steps · duration", [f"{v.steps} · {v.time_s[-1]:.1f} s" for v in views])
    row("Planning time", [f"{r['planning_time_s']:.2f} s" for r in reports])
    row("Plan id", [str(v.plan_id) if v.plan_id is not None else "not saved" for v in views])
    header, *body = rows
    lines = [
        "| " + " | ".join(["", *header[1]]) + " |",
        "|" + "---|" * (len(views) + 1),
    ]
    lines += ["| " + " | ".join([label, *cells]) + " |" for label, cells in body]
    return "\n".join(lines)
