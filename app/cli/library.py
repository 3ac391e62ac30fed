"""``motion-transfer library evaluate | report``: where a library of demonstrations works
(:mod:`planner.library`)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.cli.demo import resolve_demo_dir
from app.errors import CliError

if TYPE_CHECKING:  # the planner loads pinocchio: import it only when a command plans
    from planner.library.config import EvaluationConfig

__all__ = ["DEFAULTS", "add_budget_arguments", "add_parser", "library_folders", "parse_pair"]

# The planner's defaults, written out so that building the parser loads no planner (pinocchio);
# tests/test_cli_library.py holds them equal to planner.library's.
DEFAULTS: dict[str, Any] = {
    "confidence": 0.95,
    "bound": "clopper-pearson",
    "bounds": ("clopper-pearson", "hoeffding"),
    "size_spread": 0.15,
    "yaw_range_deg": (-15.0, 15.0),
    "max_recordings": 4,
    "max_plans": 32,
}


def parse_pair(name: str, text: str) -> tuple[float, float]:
    """``"-15,15"`` → (-15.0, 15.0); a one-line error naming ``--name`` otherwise."""
    parts = text.split(",")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise CliError(f"--{name} must be LOW,HIGH (two numbers), got {text!r}") from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise CliError(f"--{name} must be finite numbers, got {text!r}")
    return low, high


def library_folders(patterns: list[str]) -> list[Path]:
    """The folders of a library: paths, shipped demonstration names or quoted globs."""
    from planner.library import find_demonstration_folders

    return find_demonstration_folders([str(resolve_demo_dir(p)) for p in patterns])


def _config(args: argparse.Namespace) -> EvaluationConfig:
    from planner.library import LibraryBudget, RegionGrid
    from planner.library.config import EvaluationConfig, sources_of
    from planner.library.sampling import InstanceDistribution
    from planner.presets import parse_container

    folders = library_folders(args.demonstrations)
    distribution = InstanceDistribution(
        parse_container(args.primary),
        parse_container(args.passive),
        size_spread=args.size_spread,
        yaw_range_deg=parse_pair("yaw-range", args.yaw_range),
    )
    return EvaluationConfig(
        demonstrations=sources_of(folders),
        distribution=distribution,
        grid=RegionGrid.parse(args.regions),
        instances_per_region=args.instances_per_region,
        seed=args.seed,
        confidence=args.confidence,
        bound=args.bound,
        budget=LibraryBudget(args.max_recordings, args.max_plans),
        name=args.name or Path(args.out).name,
    )


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from planner.library.evaluate import run_evaluation
    from planner.library.report import write_library_report
    from planner.library.results import read_rows, run_totals

    config = _config(args)
    run = run_evaluation(
        config,
        args.out,
        workers=args.workers,
        resume=not args.no_resume,
        progress=not args.quiet,
        backend=args.backend,
        address=args.address,
        stop_after=args.stop_after,
    )
    print(
        f"{run.written} instances in {run.wall_s:.1f} s with {run.workers} {run.backend} "
        f"worker(s); {run.already_done + run.written}/{run.total} done → {run.rows_path}"
    )
    if run.interrupted:
        print(f"interrupted: run the same command again to resume {run.rows_path}")
        return 130
    rows = read_rows(run.rows_path)
    report = write_library_report(config, rows, args.out, run_totals(run.rows_path))
    print(f"report written to {report}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from planner.library.evaluate import ROWS_FILE
    from planner.library.report import write_library_report
    from planner.library.results import config_from_meta, read_rows, run_totals

    rows_path = Path(args.folder) / ROWS_FILE
    if not rows_path.is_file():
        raise CliError(f"{rows_path} not found: run 'motion-transfer library evaluate' first")
    config = config_from_meta(rows_path, args.confidence, args.bound)
    out = args.out or args.folder
    report = write_library_report(config, read_rows(rows_path), out, run_totals(rows_path))
    print(f"report written to {report}")
    return 0


def add_budget_arguments(parser: argparse.ArgumentParser) -> None:
    """``--max-recordings`` and ``--max-plans`` (a library plan's budget)."""
    parser.add_argument(
        "--max-recordings",
        type=int,
        default=DEFAULTS["max_recordings"],
        help=f"recordings a library plan may try (default {DEFAULTS['max_recordings']})",
    )
    parser.add_argument(
        "--max-plans",
        type=int,
        default=DEFAULTS["max_plans"],
        help=f"candidate plans a library plan may compute (default {DEFAULTS['max_plans']})",
    )


def add_parser(subparsers: Any) -> None:
    """Register ``library evaluate`` and ``library report``."""
    parser = subparsers.add_parser(
        "library", help="where a library of demonstrations works, and where to record next"
    )
    sub = parser.add_subparsers(dest="library_command", required=True)
    ev = sub.add_parser(
        "evaluate",
        help="plan instances in every region of the workspace from the library; write "
        "coverage.json, REPORT.md and figures",
    )
    ev.add_argument(
        "demonstrations",
        nargs="+",
        help="demonstration folders, shipped names or quoted globs ('recordings/*')",
    )
    ev.add_argument("--primary", required=True, help="preset name or a,b,n,h in metres")
    ev.add_argument("--passive", required=True, help="preset name or a,b,n,h in metres")
    ev.add_argument("--regions", default="4x4", help="regions along x and y (default 4x4)")
    ev.add_argument(
        "--instances-per-region", type=int, default=8, help="instances drawn per region"
    )
    ev.add_argument(
        "--confidence",
        type=float,
        default=DEFAULTS["confidence"],
        help=f"of the lower bounds (default {DEFAULTS['confidence']})",
    )
    ev.add_argument(
        "--bound",
        choices=DEFAULTS["bounds"],
        default=DEFAULTS["bound"],
        help="lower bound: exact Clopper–Pearson (default) or Hoeffding",
    )
    ev.add_argument("--seed", type=int, default=0, help="root seed of the draws")
    ev.add_argument(
        "--size-spread",
        type=float,
        default=DEFAULTS["size_spread"],
        help="a, b, h of both containers scaled by U[1-s, 1+s] each "
        f"(default {DEFAULTS['size_spread']}; 0 = exactly the given ones)",
    )
    lo, hi = DEFAULTS["yaw_range_deg"]
    ev.add_argument(
        "--yaw-range",
        default=f"{lo:g},{hi:g}",
        help=f"LOW,HIGH of the passive's yaw [deg] (default {lo:g},{hi:g})",
    )
    add_budget_arguments(ev)
    ev.add_argument("--workers", type=int, default=None, help="processes or Ray actors")
    ev.add_argument("--backend", choices=("local", "ray"), default="local")
    ev.add_argument("--address", default=None, help="Ray cluster to join (ray only)")
    ev.add_argument("--out", required=True, help="output folder (rows.jsonl, report, figures)")
    ev.add_argument("--name", default=None, help="title of the report (default: the folder)")
    ev.add_argument(
        "--no-resume", action="store_true", help="start over instead of resuming OUT/rows.jsonl"
    )
    ev.add_argument("--stop-after", type=int, default=None, help="stop after N new instances")
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=_cmd_evaluate)
    rep = sub.add_parser(
        "report",
        help="write coverage.json, REPORT.md and figures again from an evaluation's rows "
        "(e.g. at another confidence; no planning)",
    )
    rep.add_argument("folder", help="an evaluation's --out folder (holds rows.jsonl)")
    rep.add_argument("--confidence", type=float, default=None, help="default: the evaluation's")
    rep.add_argument("--bound", choices=DEFAULTS["bounds"], default=None)
    rep.add_argument("--out", default=None, help="output folder (default: the same folder)")
    rep.set_defaults(func=_cmd_report)
