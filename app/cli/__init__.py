"""The ``motion-transfer`` command line: one module per command group.

=============  =====================================================================
``demo``       :mod:`app.cli.demo`: inspect a demonstration folder, regenerate the shipped ones
``plan``       :mod:`app.cli.plan`: transfer a demonstration to new containers, export it
``experiment`` :mod:`app.cli.experiment`: the paper's study (run, report)
``library``    :mod:`app.cli.library`: where a library of demonstrations works
``serve``      :mod:`app.cli.serve`: the REST API and the 3D scene
=============  =====================================================================

Exit statuses: 0 done; 1 ``plan`` made a plan that failed a check
(:data:`app.cli.plan.EXIT_FAILED_CHECKS`); 2 bad input, which ends in one line on stderr
(argparse's own errors too), never a traceback; 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import NoReturn

from app.cli import demo, experiment, library, plan, serve
from app.cli.startup import single_threaded_blas
from planner.errors import PlannerError

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line (its own would print the usage first); the
    subcommands' parsers are of this class too."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="motion-transfer",
        description="Transfer a kinesthetic pouring demonstration on a Baxter to new containers.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for group in (demo, plan, serve, experiment, library):
        group.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    single_threaded_blas()  # before numpy is imported (app.cli.startup)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except PlannerError as exc:  # CliError and every other error of app/ included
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
