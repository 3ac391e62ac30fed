"""``motion-transfer demo inspect | synthesize``: look at a demonstration, regenerate ours."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from app.errors import CliError
from planner.data import DEMONSTRATIONS_DIR

if TYPE_CHECKING:  # the planner loads pinocchio: import it only when a command runs
    from planner.tasks import TaskKind
    from planner.tasks.recognise import TaskRecognition
    from planner.transfer import PreparedDemonstration

__all__ = ["add_parser", "parse_task", "resolve_demo_dir"]


def resolve_demo_dir(value: str) -> Path:
    """A demonstration folder: ``value`` as a path, or the shipped demonstration of that name."""
    path = Path(value)
    if not path.exists() and (DEMONSTRATIONS_DIR / value).is_dir():
        return DEMONSTRATIONS_DIR / value
    return path


def _cmd_inspect(args: argparse.Namespace) -> int:
    from planner.cframes import heading_rad
    from planner.defaults import TILT_THRESHOLD_DEG
    from planner.demonstration import read_demonstration
    from planner.prepared_cache import prepare_cached
    from planner.segmentation import SegmentationOptions, guiding_poses
    from planner.tasks.scoop import ScoopChecks
    from planner.transfer import ROI_FACTOR

    demo = read_demonstration(resolve_demo_dir(args.path))
    rec = demo.recording
    prepared = prepare_cached(demo, task=parse_task(args.task))
    T = prepared.T_world_gripper
    T_passive = np.asarray(demo.T_world_passive)
    every = guiding_poses(T, T_passive, SegmentationOptions())
    roi_rows = prepared.guiding.rows
    checks = prepared.recorded
    tilt = checks.tilt_deg
    pouring = np.flatnonzero(prepared.pour_rows)
    length = float(np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1).sum())
    p, c = demo.task.primary, demo.task.passive
    x, y, z = T_passive[:3, 3]

    def yes(flag: bool) -> str:
        return "yes" if flag else "NO"

    recognition = prepared.recognition
    assert recognition is not None
    lines = [
        f"demonstration   {demo.name}  ({demo.source_dir})",
        f"task            {_task_line(recognition)}",
        f"rows            {rec.n_rows}",
        f"duration        {rec.duration_s:.2f} s  (t = {rec.time_s[0]:.3f} … {rec.time_s[-1]:.3f})",
        f"rate            {rec.rate_hz:.1f} Hz",
        f"tool path       {length:.3f} m",
        f"max tilt        {tilt.max():.1f}° from vertical (row {int(tilt.argmax())})",
        f"segments        {every.n_segments} constant-screw segments",
        f"guiding poses   {len(every)} (rows {', '.join(str(r) for r in every.rows)})",
        f"  transferred   {len(roi_rows)} (rows {', '.join(str(r) for r in roi_rows)}): "
        f"within {ROI_FACTOR:g}× the closest approach, and the whole {prepared.kind.value}",
    ]
    if isinstance(checks, ScoopChecks):
        assert prepared.tool is not None
        lines += [
            "scoop           "
            + (
                f"rows {pouring[0]}–{pouring[-1]} with the tip over the opening, low enough"
                if len(pouring)
                else "none (the tip never comes down over the opening)"
            ),
            f"tool            {prepared.tool.describe()}",
            f"recorded path   tip enters: {yes(checks.tip_enters)} "
            f"({checks.tip_depth_m * 100:.1f} cm below the rim), tool clear of the passive: "
            f"{yes(checks.collision_free)}, table clear: {yes(checks.table_collision_free)}, "
            f"carried level: {yes(checks.carried_level)} (max {checks.max_carry_tilt_deg:.0f}°, "
            f"within {checks.level_tolerance_deg:.0f}°)",
        ]
    else:
        lines += [
            "pour            "
            + (
                f"rows {pouring[0]}–{pouring[-1]} tilted past {TILT_THRESHOLD_DEG:g}° near the "
                "passive"
                if len(pouring)
                else "none (never tilted past the threshold near the passive)"
            ),
            f"lip             {np.degrees(heading_rad(prepared.cframes.T_primary_cframe)):.0f}° "
            "about the primary's axis from the fingers' direction (lowest at row "
            f"{prepared.cframes.lowest_row} of the replay)",
            f"recorded path   pours in: {yes(checks.pours_in)}, collision-free: "
            f"{yes(checks.collision_free)}, table clear: {yes(checks.table_collision_free)}, "
            f"max tilt outside the rim {checks.max_tilt_outside_deg:.1f}°",
        ]
    lines += [
        f"primary         a={p.a * 100:.2f} b={p.b * 100:.2f} n={p.n:g} h={p.h * 100:.2f} cm",
        f"passive         a={c.a * 100:.2f} b={c.b * 100:.2f} n={c.n:g} h={c.h * 100:.2f} cm"
        f"  at ({x:.3f}, {y:.3f}, {z:.3f}) m",
    ]
    lines += [f"WARNING         {w}" for w in prepared.warnings]
    if not args.no_quality:
        lines += _quality_lines(prepared, task=parse_task(args.task))
    print("\n".join(lines))
    return 0


def _quality_lines(prepared: PreparedDemonstration, task: TaskKind | None) -> list[str]:
    """The recording's grade from its probe of transfers, with the reasons (cached by content
    like the preparation: a second look plans nothing, so the kernels are never loaded)."""
    from planner.prepared_cache import derived_cached
    from planner.quality import RecordingQuality, recording_quality

    q = derived_cached(
        "quality",
        RecordingQuality,
        lambda: recording_quality(prepared),
        prepared.demo,
        task=task,
    )
    head = f"quality         {q.grade.value}"
    if q.probes:
        head += (
            f": {q.passed} of {q.probes} probe transfers pass (probe {q.probe_time_s:.2f} s CPU)"
        )
    return [head, *(f"  why           {r}" for r in q.reasons)]


def _task_line(recognition: TaskRecognition) -> str:
    """``scoop (detected: …)``, ``pour (declared; …)`` or ``unclear (…); declare it …`` (the
    warning of a contradicted declaration is printed with the others)."""
    if recognition.ambiguous:
        return f'unclear ({recognition.evidence}); declare it: --task or "task" in task.json'
    return recognition.describe(with_warning=False)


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
