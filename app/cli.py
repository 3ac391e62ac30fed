"""The ``motion-transfer`` command line.

Every failure a user can cause ends in one line on stderr and exit status 2; nothing here
prints a traceback for bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from planner.errors import PlannerError
from planner.files import write_text_atomic

if TYPE_CHECKING:  # the planner loads pinocchio: import it only in the commands that plan
    from planner.transfer import Plan

__all__ = ["build_parser", "main"]

SHIPPED_DEMOS_DIR = Path(__file__).resolve().parents[1] / "assets" / "demonstrations"


class CliError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def _resolve_demo_dir(value: str) -> Path:
    path = Path(value)
    if not path.exists() and (SHIPPED_DEMOS_DIR / value).is_dir():
        return SHIPPED_DEMOS_DIR / value  # a shipped demonstration by name
    return path


def _cmd_demo_inspect(args: argparse.Namespace) -> int:
    from planner.demonstration import read_demonstration
    from planner.robot import load_left_arm
    from planner.se3 import axis_tilt_rad
    from planner.segmentation import SegmentationOptions, guiding_poses, region_of_interest
    from planner.transfer import ROI_FACTOR

    demo = read_demonstration(_resolve_demo_dir(args.path))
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


def _cmd_demo_synthesize(args: argparse.Namespace) -> int:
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


def _parse_methods(value: str) -> list[str]:
    if value == "both":
        return ["cframe", "baseline"]
    if value not in ("cframe", "baseline"):
        raise CliError(f"--method must be cframe, baseline or both, got {value!r}")
    return [value]


def _finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise CliError(f"--{name} must be a finite number, got {value}")
    return value


def _write_output(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, text)


def _report_table(plans: Sequence[Plan]) -> str:
    from planner.export import export_refusal

    rows = [
        ("method", "status", "collision-free", "table-free", "pours in", "max tilt out", "time")
    ]
    for plan in plans:
        r = plan.report
        # "converged" only for a plan that passed every check (the one a CSV may be made of)
        status = r.status if export_refusal(r) is None or not r.reached_goal else "failed checks"
        rows.append(
            (
                plan.method.value,
                f"{status} (re-routed)" if r.rerouted else status,
                "yes" if r.collision_free else f"no ({len(r.colliding_steps)} steps)",
                "yes" if r.table_collision_free else "no",
                "yes" if r.pours_in else "no",
                f"{r.max_tilt_outside_deg:.1f}°",
                f"{r.planning_time_s * 1000:.1f} ms",
            )
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in rows
    )


def _cmd_plan(args: argparse.Namespace) -> int:
    from planner.checks import CheckOptions
    from planner.demonstration import read_demonstration
    from planner.export import export_refusal, plan_to_csv, plan_to_dict
    from planner.motion import MotionOptions
    from planner.presets import parse_container
    from planner.timing import DEFAULT_SPEED_FRACTION, scaled_limits
    from planner.transfer import TaskInstance, TransferOptions, plan_transfer, prepare_demonstration

    methods = _parse_methods(args.method)
    speed = DEFAULT_SPEED_FRACTION if args.speed_fraction is None else args.speed_fraction
    scaled_limits(_finite("speed-fraction", speed))  # a bad one fails before any planning
    if args.csv and len(methods) > 1:
        raise CliError("--csv needs a single --method (cframe or baseline)")
    demo = read_demonstration(_resolve_demo_dir(args.demo_dir))
    instance = TaskInstance.on_table(
        parse_container(args.primary),
        parse_container(args.passive),
        _finite("x", args.x),
        _finite("y", args.y),
        _finite("yaw", args.yaw),
    )
    options = TransferOptions(
        motion=MotionOptions(reroute_attempts=0) if args.no_reroute else MotionOptions(),
        checks=CheckOptions(tilt_threshold_deg=args.tilt_threshold),
    )
    prepared = prepare_demonstration(demo, options)
    plans = [plan_transfer(prepared, instance, m, options) for m in methods]
    print(_report_table(plans))
    refusals = [export_refusal(plan.report) for plan in plans]
    for plan, refusal in zip(plans, refusals, strict=True):
        if refusal is not None:
            print(f"{plan.method.value}: {refusal}")
    if args.csv and refusals[0] is not None and not args.force:
        # Nothing is written: a failed plan must not end up on the robot by accident.
        raise CliError(
            f"plan not exportable to the robot: {refusals[0]}; nothing written "
            "(--force writes the CSV anyway, with a .UNCHECKED.txt file beside it)"
        )
    if args.out:
        if len(plans) == 1:
            doc: dict[str, object] = plan_to_dict(plans[0], speed_fraction=speed)
        else:
            docs = [plan_to_dict(p, speed_fraction=speed) for p in plans]
            doc = {"plans": docs}
            doc["report"] = {p.method.value: d["report"] for p, d in zip(plans, docs, strict=True)}
        doc["demonstration"] = demo.name
        _write_output(Path(args.out), json.dumps(doc, indent=1))
        print(f"wrote {args.out}")
    if args.csv:
        csv_path = Path(args.csv)
        _write_output(csv_path, plan_to_csv(plans[0], demo.recording, speed, force=True))
        print(f"wrote {args.csv}")
        # The CSV cannot carry the mark (a comment line breaks Rethink's playback reader).
        marker = unchecked_marker_path(csv_path)
        if refusals[0] is not None:
            _write_output(
                marker,
                f"UNCHECKED: {csv_path.name} was written with --force from a plan that did not "
                f"pass the planner's checks:\n{refusals[0]}\n",
            )
            print(f"wrote {marker} (the plan failed its checks)")
        else:
            marker.unlink(missing_ok=True)  # an old mark must not stay beside a checked file
    return 0


def unchecked_marker_path(csv_path: Path) -> Path:
    """The file marking ``csv_path`` as forced: ``plan.csv`` → ``plan.UNCHECKED.txt``."""
    return csv_path.with_name(f"{csv_path.stem}.UNCHECKED.txt")


def _cmd_serve(args: argparse.Namespace) -> int:
    from app.server import serve

    return serve(host=args.host, port=args.port, viser_port=args.viser_port, data_dir=args.data_dir)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="motion-transfer",
        description="Transfer a kinesthetic pouring demonstration on a Baxter to new containers.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="inspect or generate demonstrations").add_subparsers(
        dest="demo_command", required=True
    )
    inspect = demo.add_parser("inspect", help="one-screen summary of a demonstration folder")
    inspect.add_argument("path", help="folder with joint_angles.csv, object_poses.csv [task.json]")
    inspect.set_defaults(func=_cmd_demo_inspect)
    synth = demo.add_parser("synthesize", help="regenerate the shipped synthetic demonstrations")
    synth.add_argument("--out", default=str(SHIPPED_DEMOS_DIR), help="output folder")
    synth.add_argument("--name", action="append", help="only this demonstration (repeatable)")
    synth.set_defaults(func=_cmd_demo_synthesize)

    plan = sub.add_parser("plan", help="plan a demonstration for new containers")
    plan.add_argument("demo_dir", help="demonstration folder (or a shipped demonstration's name)")
    plan.add_argument("--primary", required=True, help="preset name or a,b,n,h in metres")
    plan.add_argument("--passive", required=True, help="preset name or a,b,n,h in metres")
    plan.add_argument("--x", type=float, required=True, help="passive x on the table [m]")
    plan.add_argument("--y", type=float, required=True, help="passive y on the table [m]")
    plan.add_argument("--yaw", type=float, default=0.0, help="passive yaw [rad]")
    plan.add_argument("--method", default="cframe", help="cframe | baseline | both")
    plan.add_argument("--tilt-threshold", type=float, default=40.0, help="pouring tilt [deg]")
    plan.add_argument(
        "--no-reroute",
        action="store_true",
        help="fail instead of re-routing the approach to the first guiding pose through "
        "another arm configuration when the screws cannot be followed",
    )
    plan.add_argument(
        "--speed-fraction",
        type=float,
        default=None,
        help="playback speed as a fraction of the joint velocity and acceleration limits, "
        "in (0, 1] (default 0.3); the JSON's row times use the same clock",
    )
    plan.add_argument("--out", help="write the plan as JSON here")
    plan.add_argument(
        "--csv",
        help="write a Baxter playback CSV here (only for a plan that passed every check)",
    )
    plan.add_argument(
        "--force",
        action="store_true",
        help="write the CSV even for a plan that failed its checks, marked by a "
        "<name>.UNCHECKED.txt file beside it",
    )
    plan.set_defaults(func=_cmd_plan)

    serve = sub.add_parser("serve", help="run the REST API and the 3D scene")
    serve.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="API port (default 8000)")
    serve.add_argument("--viser-port", type=int, default=None, help="scene port (default 8080)")
    serve.add_argument("--data-dir", default=None, help="where the SQLite database lives")
    serve.set_defaults(func=_cmd_serve)

    from planner.experiment import add_cli

    add_cli(sub)  # experiment run | report
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (PlannerError, CliError) as exc:
        print(f"motion-transfer: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(
            f"motion-transfer: error: {exc.strerror or exc}: {exc.filename or ''}", file=sys.stderr
        )
        return 2
    except KeyboardInterrupt:
        print("motion-transfer: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
