"""What every tab shares: the table, the floor, the passive's workspace, the lights and the
first camera view (broadcast on the server's scene, so tabs that connect later get it too)."""

from __future__ import annotations

import numpy as np
import viser

from app.scene.camera import DEFAULT_VIEW, frame
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M

__all__ = ["FLOOR_Z_M", "TABLE_X_M", "TABLE_Y_M", "add_shared_geometry", "floor_grid_segments"]

FLOOR_Z_M = -0.924  # bottom of Baxter's pedestal in base [m]
TABLE_X_M = (0.45, 1.30)
TABLE_Y_M = (-0.50, 1.05)
TABLE_THICKNESS_M = 0.04
TABLE_RGB = (214, 190, 160)
LEG_RGB = (120, 104, 88)
WORKSPACE_RGB = (150, 120, 90)
FLOOR_HALF_WIDTH_M = 3.0
FLOOR_CELL_M = 0.5
FLOOR_CELL_RGB = (210, 210, 210)
FLOOR_SECTION_RGB = (180, 180, 180)


def floor_grid_segments(
    half_width_m: float = FLOOR_HALF_WIDTH_M, cell_m: float = FLOOR_CELL_M
) -> tuple[np.ndarray, np.ndarray]:
    """The floor's grid lines: points (N, 2, 3) [m] and colours (N, 2, 3) (0–255), a line
    every ``cell_m`` across a square of ``2 * half_width_m``, every second one darker."""
    n = round(half_width_m / cell_m)
    ticks = np.arange(-n, n + 1) * cell_m
    lo, hi = -n * cell_m, n * cell_m
    along_x = [((lo, t), (hi, t)) for t in ticks]
    along_y = [((t, lo), (t, hi)) for t in ticks]
    xy = np.array(along_x + along_y, dtype=float)  # (N, 2, 2)
    points = np.concatenate([xy, np.full((*xy.shape[:2], 1), FLOOR_Z_M)], axis=2)
    section = np.concatenate([np.arange(-n, n + 1) % 2 == 0] * 2)
    colours = np.where(section[:, None, None], FLOOR_SECTION_RGB, FLOOR_CELL_RGB)
    return points, np.broadcast_to(colours, points.shape).astype(np.uint8)


def add_shared_geometry(server: viser.ViserServer) -> None:
    """Table, floor, workspace outline, lights and first camera view, the same for every tab."""
    sc = server.scene
    sc.set_up_direction("+z")
    # No environment map: image-based lighting costs ~50× the frame time under software
    # WebGL (the test browser), and a hemisphere + two directional lights read as well.
    sc.configure_environment_map(None)
    sc.configure_default_lights(enabled=False)
    sc.add_light_hemisphere("/lights/sky", sky_color=(255, 255, 255), ground_color=(90, 80, 70))
    # A directional light shines from its node's position towards the world origin.
    sc.add_light_directional("/lights/key", intensity=2.2, position=(2.0, -2.0, 3.0))
    sc.add_light_directional("/lights/fill", intensity=0.8, position=(-1.0, 2.0, 2.0))
    # The floor's grid as line segments, not viser's grid (a shader evaluated at every pixel
    # of the 6 m floor: about a quarter of a software-rendered frame, bench/scene_bench.py).
    points, colours = floor_grid_segments()
    sc.add_line_segments(
        "/floor", points=points, colors=colours, thickness=1.0, thickness_units="screen"
    )
    (x0, x1), (y0, y1) = TABLE_X_M, TABLE_Y_M
    centre = ((x0 + x1) / 2, (y0 + y1) / 2, TABLE_Z_M - TABLE_THICKNESS_M / 2)
    sc.add_box(
        "/table/top",
        color=TABLE_RGB,
        dimensions=(x1 - x0, y1 - y0, TABLE_THICKNESS_M),
        position=centre,
    )
    leg_h = TABLE_Z_M - TABLE_THICKNESS_M - FLOOR_Z_M
    for i, (lx, ly) in enumerate(
        [
            (x0 + 0.05, y0 + 0.05),
            (x0 + 0.05, y1 - 0.05),
            (x1 - 0.05, y0 + 0.05),
            (x1 - 0.05, y1 - 0.05),
        ]
    ):
        sc.add_box(
            f"/table/leg{i}",
            color=LEG_RGB,
            dimensions=(0.05, 0.05, leg_h),
            position=(lx, ly, FLOOR_Z_M + leg_h / 2),
        )
    # Where the passive may stand (the service rejects anything outside).
    (wx0, wx1), (wy0, wy1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    z = TABLE_Z_M + 0.001
    corners = np.array([[wx0, wy0, z], [wx1, wy0, z], [wx1, wy1, z], [wx0, wy1, z]])
    sc.add_line_segments(
        "/table/workspace",
        points=np.stack([corners, np.roll(corners, -1, axis=0)], axis=1),
        colors=WORKSPACE_RGB,
        thickness=2.0,
        thickness_units="screen",
    )
    frame(server.initial_camera, DEFAULT_VIEW)
