"""``motion-transfer experiment run | report``: the paper's study.

The command group is defined beside the study it drives (``planner.experiment.add_cli``);
this module only mounts it.
"""

from __future__ import annotations

from typing import Any

__all__ = ["add_parser"]


def add_parser(subparsers: Any) -> None:
    """Register ``experiment run`` and ``experiment report``."""
    from planner.experiment import add_cli

    add_cli(subparsers)
