"""``motion-transfer demo inspect | synthesize``: look at a demonstration, regenerate ours."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.cli.startup import preload_numba_blas
from app.errors import CliError
from planner.data import DEMONSTRATIONS_DIR

if TYPE_CHECKING:  # the planner loads pinocchio: import it only when a command runs
    from planner.inspection import QualitySummary, RecordingSummary
    from planner.tasks import TaskKind

__all__ = ["add_parser", "parse_task", "resolve_demo_dir"]


def resolve_demo_dir(value: str) -> Path:
    """A demonstration folder: ``value`` as a path, or the shipped demonstration of that name."""
    path = Path(value)
    if not path.exists() and (DEMONSTRATIONS_DIR / value).is_dir():
        return DEMONSTRATIONS_DIR / value
    return path


def _cmd_inspect(args: argparse.Namespace) -> int:
    from planner.demonstration import read_demonstration
    from planner.inspection import inspect_cached

    demo = read_demonstration(resolve_demo_dir(args.path))
    # Cached by content: a second look reads the values shown, and loads no kinematics.
    task, quality = parse_task(args.task), not args.no_quality
    s, graded = inspect_cached(demo, task, quality=quality, before_computing=preload_numba_blas)
    rec = demo.recording
    p, c = demo.task.primary, demo.task.passive
    x, y, z = (float(v) for v in demo.T_world_passive[:3, 3])

    def yes(flag: bool) -> str:
        return "yes" if flag else "NO"

    lines = [
        f"demonstration   {demo.name}  ({demo.source_dir})",
        f"task            {_task_line(s)}",
        f"rows            {rec.n_rows}",
        f"duration        {rec.duration_s:.2f} s  (t = {rec.time_s[0]:.3f} … {rec.time_s[-1]:.3f})",
        f"rate            {rec.rate_hz:.1f} Hz",
        f"tool path       {s.tool_path_m:.3f} m",
        f"max tilt        {s.max_tilt_deg:.1f}° from vertical (row {s.max_tilt_row})",
        f"segments        {s.n_segments} constant-screw segments",
        f"guiding poses   {len(s.guiding_rows)} (rows {', '.join(map(str, s.guiding_rows))})",
        f"  transferred   {len(s.transferred_rows)} "
        f"(rows {', '.join(map(str, s.transferred_rows))}): "
        f"within {s.roi_factor:g}× the closest approach, and the whole {s.kind}",
    ]
    if s.scoop is not None:
        sc = s.scoop
        lines += [
            "scoop           "
            + (
                f"rows {s.task_rows[0]}–{s.task_rows[1]} with the tip over the opening, low enough"
                if s.task_rows
                else "none (the tip never comes down over the opening)"
            ),
            f"tool            {sc.tool}",
            f"recorded path   tip enters: {yes(sc.tip_enters)} "
            f"({sc.tip_depth_m * 100:.1f} cm below the rim), tool clear of the passive: "
            f"{yes(s.collision_free)}, table clear: {yes(s.table_collision_free)}, "
            f"carried level: {yes(sc.carried_level)} (max {sc.max_carry_tilt_deg:.0f}°, "
            f"within {sc.level_tolerance_deg:.0f}°)",
        ]
    elif s.pour is not None:
        po = s.pour
        lines += [
            "pour            "
            + (
                f"rows {s.task_rows[0]}–{s.task_rows[1]} tilted past "
                f"{po.tilt_threshold_deg:g}° near the passive"
                if s.task_rows
                else "none (never tilted past the threshold near the passive)"
            ),
            f"lip             {po.lip_heading_deg:.0f}° "
            "about the primary's axis from the fingers' direction (lowest at row "
            f"{po.lowest_row} of the replay)",
            f"recorded path   pours in: {yes(po.pours_in)}, collision-free: "
            f"{yes(s.collision_free)}, table clear: {yes(s.table_collision_free)}, "
            f"max tilt outside the rim {po.max_tilt_outside_deg:.1f}°",
        ]
    lines += [
        f"primary         a={p.a * 100:.2f} b={p.b * 100:.2f} n={p.n:g} h={p.h * 100:.2f} cm",
        f"passive         a={c.a * 100:.2f} b={c.b * 100:.2f} n={c.n:g} h={c.h * 100:.2f} cm"
        f"  at ({x:.3f}, {y:.3f}, {z:.3f}) m",
    ]
    lines += [f"WARNING         {w}" for w in s.warnings]
    if graded is not None:
        lines += _quality_lines(graded)
    print("\n".join(lines))
    return 0


def _quality_lines(q: QualitySummary) -> list[str]:
    """The recording's grade from its probe of transfers, with the reasons."""
    head = f"quality         {q.grade}"
    if q.probes:
        head += (
            f": {q.passed} of {q.probes} probe transfers pass (probe {q.probe_time_s:.2f} s CPU)"
        )
    return [head, *(f"  why           {r}" for r in q.reasons)]


def _task_line(s: RecordingSummary) -> str:
    """``scoop (detected: …)``, ``pour (declared; …)`` or ``unclear (…); declare it …`` (the
    warning of a contradicted declaration is printed with the others)."""
    if s.task_ambiguous:
        return f'unclear ({s.task_evidence}); declare it: --task or "task" in task.json'
    return s.task_words


def parse_task(value: str | None) -> TaskKind | None:
    """The ``--task`` value as a task kind (``None`` when not given)."""
    from planner.errors import InvalidInputError
    from planner.tasks import TaskKind

    if value is None:
        return None
    try:
        return TaskKind.parse(value)
    except InvalidInputError as exc:
        raise CliError(f"--task: {exc}") from None


def _cmd_synthesize(args: argparse.Namespace) -> int:
    from planner.demonstration import write_demonstration
    from planner.synthetic import SHIPPED_SPECS, synthesize_demonstration

    names = args.name or sorted(SHIPPED_SPECS)
    unknown = [n for n in names if n not in SHIPPED_SPECS]
    if unknown:
        raise CliError(f"unknown demonstration {unknown[0]!r}; choose from {sorted(SHIPPED_SPECS)}")
    out = Path(args.out)
    for name in names:
        demo = synthesize_demonstration(SHIPPED_SPECS[name])
        write_demonstration(out / name, demo)
        print(
            f"wrote {out / name}  ({demo.recording.n_rows} rows, {demo.recording.duration_s:.1f} s)"
        )
    return 0


def add_parser(subparsers: Any) -> None:
    """Register ``demo inspect`` and ``demo synthesize``."""
    demo = subparsers.add_parser("demo", help="inspect or generate demonstrations")
    sub = demo.add_subparsers(dest="demo_command", required=True)
    inspect = sub.add_parser("inspect", help="one-screen summary of a demonstration folder")
    inspect.add_argument("path", help="folder with joint_angles.csv, object_poses.csv [task.json]")
    inspect.add_argument(
        "--task", help="declare the task: pour | scoop (default: task.json, else recognised)"
    )
    inspect.add_argument(
        "--no-quality",
        action="store_true",
        help="skip the quality grade (a probe of transfers, ~0.1 s)",
    )
    inspect.set_defaults(func=_cmd_inspect)
    synth = sub.add_parser("synthesize", help="regenerate the shipped synthetic demonstrations")
    synth.add_argument("--out", default=str(DEMONSTRATIONS_DIR), help="output folder")
    synth.add_argument("--name", action="append", help="only this demonstration (repeatable)")
    synth.set_defaults(func=_cmd_synthesize)
