"""``motion-transfer experiment run | report | schema``: studies (:mod:`planner.study`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from app.cli.runs import add_run_arguments, run_keywords
from planner.files import write_text_atomic

__all__ = ["add_parser"]


def _cmd_run(args: argparse.Namespace) -> int:
    from planner.study import load_study, run_experiment

    summary = run_experiment(load_study(args.config), args.out, **run_keywords(args))
    print(
        f"{summary.written} instances ({summary.plans} plans) in {summary.wall_s:.1f} s "
        f"with {summary.workers} {summary.backend} workers, {summary.plans_per_s:.1f} plans/s; "
        f"{summary.already_done + summary.written}/{summary.total_instances} done → "
        f"{summary.results_path}"
    )
    return 130 if summary.interrupted else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from planner.study import load_study
    from planner.study.report import write_report

    config = load_study(args.config).config if args.config else None
    print(f"report written to {write_report(args.results, args.out, config)}")
    return 0


def _cmd_schema(args: argparse.Namespace) -> int:
    from planner.study import config_json_schema

    text = json.dumps(config_json_schema(), indent=2, ensure_ascii=False) + "\n"
    if args.out:
        write_text_atomic(Path(args.out), text)
        print(f"schema written to {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def add_parser(subparsers: Any) -> None:
    """Register ``experiment run``, ``experiment report`` and ``experiment schema``."""
    parser = subparsers.add_parser(
        "experiment", help="run the paper's kinematic-simulation study and report it"
    )
    exp = parser.add_subparsers(dest="experiment_command", required=True)
    run = exp.add_parser("run", help="run or resume a study from a config file")
    run.add_argument("config", help="experiment config JSON (e.g. assets/experiments/paper.json)")
    run.add_argument("--out", required=True, help="results CSV (metadata beside it)")
    add_run_arguments(run, resume_help="overwrite the results file instead of resuming")
    run.set_defaults(func=_cmd_run)
    report = exp.add_parser("report", help="write REPORT.md and figures from a results file")
    report.add_argument("results", help="results CSV written by 'experiment run'")
    report.add_argument("--out", required=True, help="output folder")
    report.add_argument(
        "--config", default=None, help="config to describe (default: the one in the metadata)"
    )
    report.set_defaults(func=_cmd_report)
    schema = exp.add_parser("schema", help="print the config file's JSON schema (for editors)")
    schema.add_argument("--out", default=None, help="write it here instead of stdout")
    schema.set_defaults(func=_cmd_schema)
