"""Helpers shared by the API tests (constants, request bodies, upload parts)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from app.settings import Settings
from planner.data import DEMONSTRATIONS_DIR

DEMO_DIR = DEMONSTRATIONS_DIR
DEMO1 = DEMO_DIR / "demo1_soup_can_bowl"

# A reachable instance near the demonstration's own (passive at (0.82, 0.32) m).
PLAN_BODY: dict[str, Any] = {
    "demonstration_id": 1,
    "primary": {"preset": "tomato_soup_can"},
    "passive": {"preset": "bowl"},
    "passive_pose": {"x": 0.84, "y": 0.30, "yaw": 0.0},
    "method": "cframe",
    "options": {"tilt_threshold_deg": 40.0},
}


def make_settings(data_dir: Path, **overrides: Any) -> Settings:
    """Test settings: no scene; planner threads unless ``executor="process"`` is passed
    (worker processes take a second or two to start, which most tests do not need); the
    ``testserver`` host of Starlette's TestClient (and schemathesis) allowed."""
    values: dict[str, Any] = {
        "data_dir": data_dir,
        "scene_enabled": False,
        "executor": "thread",
        "allowed_hosts": "testserver",
        **overrides,
    }
    return Settings(**values)


def plan_body(**overrides: Any) -> dict[str, Any]:
    """:data:`PLAN_BODY` with top-level keys replaced."""
    body = copy.deepcopy(PLAN_BODY)
    body.update(overrides)
    return body


def demo_files(
    folder: Path = DEMO1, *, with_task: bool = True, **replace: bytes | str
) -> dict[str, tuple[str, bytes | str, str]]:
    """Multipart ``files=`` for an upload of ``folder``; ``replace`` swaps a part's content."""
    parts = {
        "joint_angles": ("joint_angles.csv", "text/csv"),
        "object_poses": ("object_poses.csv", "text/csv"),
    }
    if with_task:
        parts["task"] = ("task.json", "application/json")
    files: dict[str, tuple[str, bytes | str, str]] = {}
    for field, (filename, media) in parts.items():
        content = replace.get(field, (folder / filename).read_bytes())
        files[field] = (filename, content, media)
    return files
