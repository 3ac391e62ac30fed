"""The arguments of a long, resumable run on a backend, shared by ``experiment run`` and
``library evaluate`` (:func:`planner.study.run_experiment`,
:func:`planner.library.evaluate.run_evaluation` take the same keywords)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["BACKENDS", "add_run_arguments", "run_keywords"]

BACKENDS = ("local", "ray")


def add_run_arguments(parser: argparse.ArgumentParser, resume_help: str) -> None:
    """``--workers``, ``--backend``, ``--address``, ``--no-resume`` (``resume_help`` says what
    it starts over), ``--stop-after`` and ``--quiet``."""
    parser.add_argument(
        "--workers", type=int, default=None, help="processes or Ray actors (default: all CPUs)"
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local: a process pool on this machine (default); ray: Ray actors",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="Ray cluster to join (e.g. auto, ray://head:10001); default: start a local Ray",
    )
    parser.add_argument("--no-resume", action="store_true", help=resume_help)
    parser.add_argument("--stop-after", type=int, default=None, help="stop after N new instances")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run_keywords(args: argparse.Namespace) -> dict[str, Any]:
    """The run's keywords from the arguments of :func:`add_run_arguments`."""
    return {
        "workers": args.workers,
        "resume": not args.no_resume,
        "progress": not args.quiet,
        "stop_after": args.stop_after,
        "backend": args.backend,
        "address": args.address,
    }
