"""``planner/`` is the pure library: importing all of it pulls in no web or scene code."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

PLANNER = Path(__file__).resolve().parents[1] / "planner"


def test_planner_never_imports_app_fastapi_or_viser() -> None:
    modules = sorted(
        ".".join(("planner", *p.relative_to(PLANNER).with_suffix("").parts))
        for p in PLANNER.rglob("*.py")
        if p.stem != "__init__"
    )
    assert "planner.study.runner" in modules  # packages are walked too
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        "web = ('app', 'fastapi', 'viser', 'uvicorn')\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in web)\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"planner imports {out.stdout.strip()}"
