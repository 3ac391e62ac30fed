"""The study package's modules import each other in one direction (no cycle), and the
optional Ray backend is only imported when asked for."""

from __future__ import annotations

from pathlib import Path

from helpers import assert_imports_point_down, python_output

STUDY = Path(__file__).resolve().parents[2] / "planner" / "study"
# Lowest first; a module may import only modules before it.
ORDER = (
    "errors",
    "protocol",
    "store",
    "ranges",
    "experiment",
    "resolved",
    "config",
    "sampling",
    "results",
    "tasks",
    "worker",
    "pool",
    "ray_backend",
    "drive",
    "runner",
    "summary",
    "figures",
    "report_checks",
    "report",
)


def test_every_module_is_placed_and_imports_only_lower_ones() -> None:
    assert_imports_point_down(STUDY, "planner.study", ORDER)


def test_importing_the_package_does_not_import_ray_or_matplotlib() -> None:
    code = (
        "import sys, planner.study\n"
        "print(','.join(sorted(m for m in ('ray', 'matplotlib') if m in sys.modules)))\n"
    )
    assert python_output(code) == ""
