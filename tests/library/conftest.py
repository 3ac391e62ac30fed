"""Shared library fixtures: the shipped demonstrations prepared once, and synthetic rows."""

from __future__ import annotations

import pytest

from planner.data import DEMONSTRATIONS_DIR
from planner.library import DemonstrationLibrary


@pytest.fixture(scope="session")
def shipped_library() -> DemonstrationLibrary:
    """The four shipped pours (demo1–demo4; demo5 is the shipped scoop), prepared with the
    default options."""
    pours = sorted(p for p in DEMONSTRATIONS_DIR.glob("demo[1-4]_*") if p.is_dir())
    assert len(pours) == 4
    return DemonstrationLibrary.read(pours)
