"""``motion-transfer plan``: transfer a demonstration to new containers; JSON and playback CSV."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.cli.demo import resolve_demo_dir
from app.errors import CliError
from planner.defaults import TILT_THRESHOLD_DEG
from planner.files import write_text_atomic

if TYPE_CHECKING:  # the planner loads pinocchio: import it only when a command plans
    from planner.transfer import Method, Plan

__all__ = ["add_parser", "parse_methods", "report_table"]

BOTH = "both"


def parse_methods(value: str) -> list[Method]:
    """``"cframe"``, ``"baseline"`` or ``"both"`` as the methods to plan with."""
    from planner.errors import InvalidInputError
    from planner.transfer import Method

    if value == BOTH:
        return list(Method)
    try:
        return [Method.parse(value)]
    except InvalidInputError:
        names = ", ".join(m.value for m in Method)
        raise CliError(f"--method must be {names} or {BOTH}, got {value!r}") from None


def _finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise CliError(f"--{name} must be a finite number, got {value}")
    return value


def _write_output(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, text)


def report_table(plans: Sequence[Plan]) -> str:
    """One aligned row per plan: status, collisions, pouring in, tilt, time."""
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

    methods = parse_methods(args.method)
    if args.csv and len(methods) > 1:
        raise CliError("--csv needs a single --method (cframe or baseline)")
    demo = read_demonstration(resolve_demo_dir(args.demo_dir))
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
        lip_rule=args.lip_rule,
        candidate_search=not args.no_search,
        allow_non_pour=args.allow_non_pour,
    )
    prepared = prepare_demonstration(demo, options)
    plans = [plan_transfer(prepared, instance, m, options) for m in methods]
    print(report_table(plans))
    for plan in plans:
        r = plan.report
        if not r.reached_goal:
            print(f"{plan.method.value}: {r.message}")
        if plan.method.value == "cframe":
            changes = [f"lip {r.lip_label} ({r.lip_angle_deg:.0f}°, {r.lip_rule} rule)"]
            if r.passive_heading != "towards_primary":
                changes.append("passive C-frame with the demonstrated heading")
            if r.lift_m > 0:
                changes.append(f"lifted up to {r.lift_m * 100:.1f} cm")
            if r.pour_scale < 1:
                changes.append(f"pour narrowed to {r.pour_scale:.2f}×")
            print(f"cframe: {', '.join(changes)}; {r.candidates_tried} candidate(s) planned")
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


def add_parser(subparsers: Any) -> None:
    """Register ``plan``."""
    plan = subparsers.add_parser("plan", help="plan a demonstration for new containers")
    plan.add_argument("demo_dir", help="demonstration folder (or a shipped demonstration's name)")
    plan.add_argument("--primary", required=True, help="preset name or a,b,n,h in metres")
    plan.add_argument("--passive", required=True, help="preset name or a,b,n,h in metres")
    plan.add_argument("--x", type=float, required=True, help="passive x on the table [m]")
    plan.add_argument("--y", type=float, required=True, help="passive y on the table [m]")
    plan.add_argument("--yaw", type=float, default=0.0, help="passive yaw [rad]")
    plan.add_argument("--method", default="cframe", help=f"cframe | baseline | {BOTH}")
    plan.add_argument(
        "--tilt-threshold", type=float, default=TILT_THRESHOLD_DEG, help="pouring tilt [deg]"
    )
    plan.add_argument(
        "--no-reroute",
        action="store_true",
        help="fail instead of re-routing the approach to the first guiding pose through "
        "another arm configuration when the screws cannot be followed",
    )
    plan.add_argument(
        "--lip-rule",
        choices=("demonstration", "paper"),
        default="demonstration",
        help="the new primary's lip: the valid lip placed like the demonstrated one "
        "(default) or the paper's rule",
    )
    plan.add_argument(
        "--no-search",
        action="store_true",
        help="plan only the first C-frame candidate (no other lips, headings, lifts, narrowing)",
    )
    plan.add_argument(
        "--allow-non-pour",
        action="store_true",
        help="plan even if the demonstration does not look like a pour into its passive",
    )
    plan.add_argument("--out", help="write the plan as JSON here")
    plan.add_argument("--csv", help="write a Baxter playback CSV here")
    plan.set_defaults(func=_cmd_plan)
