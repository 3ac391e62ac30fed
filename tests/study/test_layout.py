"""The study package's modules import each other in one direction (no cycle), and the
optional Ray backend is only imported when asked for."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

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


def _study_imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("planner.study."):
            found.add((node.module or "").split(".")[2])
    return found


def test_every_module_is_placed_and_imports_only_lower_ones() -> None:
    modules = {p.stem for p in STUDY.glob("*.py")} - {"__init__"}
    assert modules == set(ORDER)
    for name in ORDER:
        lower = set(ORDER[: ORDER.index(name)])
        assert _study_imports(STUDY / f"{name}.py") <= lower, name


def test_importing_the_package_does_not_import_ray_or_matplotlib() -> None:
    code = (
        "import sys, planner.study\n"
        "print(','.join(sorted(m for m in ('ray', 'matplotlib') if m in sys.modules)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
