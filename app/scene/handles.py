"""Small helpers over viser handles shared by the scene's modules."""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.se3 import quat_wxyz

__all__ = ["assign", "set_pose", "wxyz"]


def assign(handle: Any, value: object) -> None:
    """``handle.value = value`` (viser 1.1.1's ``value`` setter is invisible to mypy)."""
    handle.value = value


def wxyz(T: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of a pose's rotation (4, 4)."""
    return quat_wxyz(np.asarray(T)[:3, :3])


def set_pose(node: Any, T: np.ndarray) -> None:
    """Place a scene node at pose ``T`` (4, 4) in its parent."""
    node.wxyz = wxyz(T)
    node.position = np.asarray(T)[:3, 3]
