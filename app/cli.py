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
    rows = [
        ("method", "status", "collision-free", "table-free", "pours in", "max tilt out", "time")
    ]
    for plan in plans:
        r = plan.report
        rows.append(
            (
                plan.method.value,
                f"{r.status} (re-routed)" if r.rerouted else r.status,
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
    from planner.export import plan_to_csv, plan_to_dict
    from planner.motion import MotionOptions
    from planner.presets import parse_container
    from planner.transfer import TaskInstance, TransferOptions, plan_transfer, prepare_demonstration

    methods = _parse_methods(args.method)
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
    for plan in plans:
        if not plan.report.reached_goal:
            print(f"{plan.method.value}: {plan.report.message}")
    if args.out:
        if len(plans) == 1:
            doc: dict[str, object] = plan_to_dict(plans[0])
        else:
            doc = {"plans": [plan_to_dict(p) for p in plans]}
            doc["report"] = {p.method.value: plan_to_dict(p, False)["report"] for p in plans}
        doc["demonstration"] = demo.name
        _write_output(Path(args.out), json.dumps(doc, indent=1))
        print(f"wrote {args.out}")
    if args.csv:
        _write_output(Path(args.csv), plan_to_csv(plans[0], demo.recording))
        print(f"wrote {args.csv}")
    return 0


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
    plan.add_argument("--out", help="write the plan as JSON here")
    plan.add_argument("--csv", help="write a Baxter playback CSV here")
    plan.set_defaults(func=_cmd_plan)

    serve = sub.add_parser("serve", help="run the REST API and the 3D scene")
    serve.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="API port (default 8000)")
    serve.add_argument("--viser-port", type=int, default=None, help="scene port (default 8080)")
    serve.add_argument("--data-dir", default=None, help="where the SQLite database lives")
    serve.set_defaults(func=_cmd_serve)

    _add_experiment_commands(sub)
    return parser


# ------------------------------------------------------------- experiment run | report | schema


def _cmd_experiment_run(args: argparse.Namespace) -> int:
    from planner.study import load_study, run_experiment

    summary = run_experiment(
        load_study(args.config),
        args.out,
        workers=args.workers,
        resume=not args.no_resume,
        progress=not args.quiet,
        stop_after=args.stop_after,
        backend=args.backend,
        address=args.address,
    )
    print(
        f"{summary.written} instances ({summary.plans} plans) in {summary.wall_s:.1f} s "
        f"with {summary.workers} {summary.backend} workers, {summary.plans_per_s:.1f} plans/s; "
        f"{summary.already_done + summary.written}/{summary.total_instances} done → "
        f"{summary.results_path}"
    )
    return 130 if summary.interrupted else 0


def _cmd_experiment_report(args: argparse.Namespace) -> int:
    from planner.study import load_study
    from planner.study.report import write_report

    config = load_study(args.config).config if args.config else None
    print(f"report written to {write_report(args.results, args.out, config)}")
    return 0


def _cmd_experiment_schema(args: argparse.Namespace) -> int:
    from planner.study import config_json_schema

    text = json.dumps(config_json_schema(), indent=2, ensure_ascii=False) + "\n"
    if args.out:
        write_text_atomic(Path(args.out), text)
        print(f"schema written to {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def _add_experiment_commands(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``experiment run | report | schema`` (the study package, :mod:`planner.study`)."""
    parser = sub.add_parser(
        "experiment", help="run the paper's kinematic-simulation study and report it"
    )
    exp = parser.add_subparsers(dest="experiment_command", required=True)
    run = exp.add_parser("run", help="run or resume a study from a config file")
    run.add_argument("config", help="experiment config JSON (e.g. assets/experiments/paper.json)")
    run.add_argument("--out", required=True, help="results CSV (metadata beside it)")
    run.add_argument(
        "--workers", type=int, default=None, help="processes or Ray actors (default: all CPUs)"
    )
    run.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local: a process pool on this machine (default); ray: Ray actors",
    )
    run.add_argument(
        "--address",
        default=None,
        help="Ray cluster to join (e.g. auto, ray://head:10001); default: start a local Ray",
    )
    run.add_argument(
        "--no-resume", action="store_true", help="overwrite the results file instead of resuming"
    )
    run.add_argument("--stop-after", type=int, default=None, help="stop after N new instances")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_experiment_run)
    report = exp.add_parser("report", help="write REPORT.md and figures from a results file")
    report.add_argument("results", help="results CSV written by 'experiment run'")
    report.add_argument("--out", required=True, help="output folder")
    report.add_argument(
        "--config", default=None, help="config to describe (default: the one in the metadata)"
    )
    report.set_defaults(func=_cmd_experiment_report)
    schema = exp.add_parser("schema", help="print the config file's JSON schema (for editors)")
    schema.add_argument("--out", default=None, help="write it here instead of stdout")
    schema.set_defaults(func=_cmd_experiment_schema)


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
