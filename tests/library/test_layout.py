"""The library package's modules import each other in one direction (no cycle)."""

from __future__ import annotations

from pathlib import Path

from helpers import assert_imports_point_down

LIBRARY = Path(__file__).resolve().parents[2] / "planner" / "library"
# Lowest first; a module may import only modules before it.
ORDER = (
    "errors",
    "library",
    "regions",
    "outcomes",
    "ranking",
    "plan",
    "document",
    "bounds",
    "sampling",
    "config",
    "results",
    "coverage",
    "selection",
    "figures",
    "report",
    "evaluate",
)


def test_every_module_is_placed_and_imports_only_lower_ones() -> None:
    assert_imports_point_down(LIBRARY, "planner.library", ORDER)
