"""``motion-transfer demo inspect | synthesize``: look at a demonstration, regenerate ours."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import CliError
from planner.data import DEMONSTRATIONS_DIR

__all__ = ["add_parser", "resolve_demo_dir"]


def resolve_demo_dir(value: str) -> Path:
    """A demonstration folder: ``value`` as a path, or the shipped demonstration of that name."""
    path = Path(value)
    if not path.exists() and (DEMONSTRATIONS_DIR / value).is_dir():
        return DEMONSTRATIONS_DIR / value
    return path


def _cmd_inspect(args: argparse.Namespace) -> int:
    from planner.demonstration import read_demonstration
    from planner.robot import load_left_arm
    from planner.se3 import axis_tilt_rad
    from planner.segmentation import SegmentationOptions, guiding_poses, region_of_interest
    from planner.transfer import ROI_FACTOR

    demo = read_demonstration(resolve_demo_dir(args.path))
    rec = demo.recording
    arm = load_left_arm()
    T = arm.fk_batch(rec.q_left)
    T_passive = np.asarray(demo.T_world_passive)
    guiding = guiding_poses(T, T_passive, SegmentationOptions())
    roi_rows = region_of_interest(guiding.rows, T, T_passive, ROI_FACTOR, demo.task.passive.h)
    T_primary = T @ demo.task.grasp.T_gripper_base(demo.task.primary)
    tilt = np.degrees(axis_tilt_rad(T_primary))
    length = float(np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1).sum())
    p, c = demo.task.primary, demo.task.passive
    x, y, z = np.asarray(demo.T_world_passive)[:3, 3]
    lines = [
        f"demonstration   {demo.name}  ({demo.source_dir})",
        f"rows            {rec.n_rows}",
        f"duration        {rec.duration_s:.2f} s  (t = {rec.time_s[0]:.3f} … {rec.time_s[-1]:.3f})",
        f"rate            {rec.rate_hz:.1f} Hz",
        f"tool path       {length:.3f} m",
        f"max tilt        {tilt.max():.1f}° from vertical (row {int(tilt.argmax())})",
        f"segments        {guiding.n_segments} constant-screw segments",
        f"guiding poses   {len(guiding)} (rows {', '.join(str(r) for r in guiding.rows)})",
        f"  in ROI {ROI_FACTOR:g}×   {len(roi_rows)} (rows {', '.join(str(r) for r in roi_rows)})",
        f"primary         a={p.a * 100:.2f} b={p.b * 100:.2f} n={p.n:g} h={p.h * 100:.2f} cm",
        f"passive         a={c.a * 100:.2f} b={c.b * 100:.2f} n={c.n:g} h={c.h * 100:.2f} cm"
        f"  at ({x:.3f}, {y:.3f}, {z:.3f}) m",
    ]
    print("\n".join(lines))
    return 0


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
    inspect.set_defaults(func=_cmd_inspect)
    synth = sub.add_parser("synthesize", help="regenerate the shipped synthetic demonstrations")
    synth.add_argument("--out", default=str(DEMONSTRATIONS_DIR), help="output folder")
    synth.add_argument("--name", action="append", help="only this demonstration (repeatable)")
    synth.set_defaults(func=_cmd_synthesize)
