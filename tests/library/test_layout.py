"""The library package's modules import each other in one direction (no cycle)."""

from __future__ import annotations

import ast
from pathlib import Path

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


def _library_imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("planner.library."):
            found.add((node.module or "").split(".")[2])
    return found


def test_every_module_is_placed_and_imports_only_lower_ones() -> None:
    modules = {p.stem for p in LIBRARY.glob("*.py")} - {"__init__"}
    assert modules == set(ORDER)
    for name in ORDER:
        lower = set(ORDER[: ORDER.index(name)])
        assert _library_imports(LIBRARY / f"{name}.py") <= lower, name
