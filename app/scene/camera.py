"""Camera presets: front, side, top, and following the held container.

The default view frames the table and the arm from the front right. A preset moves one tab's
camera (``client.camera``); "Follow held container" keeps looking at the primary while it is
replayed or moved, from where the user put the camera, keeping that offset.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import viser

from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M

__all__ = [
    "DEFAULT_VIEW",
    "FOLLOW",
    "FOLLOW_DISTANCE_M",
    "PRESETS",
    "CameraView",
    "follow",
    "frame",
]


@dataclass(frozen=True)
class CameraView:
    """Attributes:
    position: Camera position in the world [m].
    look_at: Point looked at [m].
    fov_deg: Vertical field of view [deg].
    """

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    fov_deg: float = 50.0


_CENTRE = (
    (PASSIVE_WORKSPACE_X_M[0] + PASSIVE_WORKSPACE_X_M[1]) / 2 - 0.1,
    (PASSIVE_WORKSPACE_Y_M[0] + PASSIVE_WORKSPACE_Y_M[1]) / 2,
    TABLE_Z_M + 0.12,
)
_TOP_SHIFT_M = 0.25
# The work area (table, arm, both containers) fills the canvas left of the panel at 1400 × 900.
DEFAULT_VIEW = CameraView(position=(2.3, -1.25, 0.95), look_at=(0.62, 0.42, -0.12), fov_deg=46.0)
PRESETS: Mapping[str, CameraView] = {
    "Front": DEFAULT_VIEW,
    "Side": CameraView(position=(0.75, -1.55, 0.35), look_at=_CENTRE, fov_deg=46.0),
    # From above, the screen's right is world +y: looking at a point _TOP_SHIFT_M to +y of
    # the workspace puts the table left of the panel, which covers the canvas' right third.
    "Top": CameraView(
        position=(_CENTRE[0] + 0.35, _CENTRE[1] + _TOP_SHIFT_M, 1.85),
        look_at=(_CENTRE[0], _CENTRE[1] + _TOP_SHIFT_M, _CENTRE[2]),
        fov_deg=46.0,
    ),
}
FOLLOW = "Follow held container"
FOLLOW_DISTANCE_M = 0.9  # camera to the followed container at most [m]


def frame(target: viser.CameraHandle | viser.InitialCameraConfig, view: CameraView) -> None:
    """Point a camera (a tab's, or the server's first view) at ``view``."""
    if isinstance(target, viser.CameraHandle):
        target.up_direction = (0.0, 0.0, 1.0)
    else:
        target.up = (0.0, 0.0, 1.0)
    target.position = view.position
    target.look_at = view.look_at
    target.fov = float(np.radians(view.fov_deg))


def follow(camera: viser.CameraHandle, point: np.ndarray) -> None:
    """Look at ``point`` (3,) [m] from the direction the camera looks now, at most
    :data:`FOLLOW_DISTANCE_M` away (so the held container fills the view)."""
    point = np.asarray(point, dtype=float)
    offset = np.asarray(camera.position) - np.asarray(camera.look_at)
    distance = float(np.linalg.norm(offset))
    if distance < 1e-6:
        offset, distance = np.array([1.0, -1.0, 0.6]), float(np.linalg.norm([1.0, -1.0, 0.6]))
    offset *= min(distance, FOLLOW_DISTANCE_M) / distance
    # viser moves the look-at point with the position: position first, then look-at.
    camera.position = point + offset
    camera.look_at = point
