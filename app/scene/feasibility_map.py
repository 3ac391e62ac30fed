"""The feasibility map on the table of one tab: a grid of cells coloured by plan outcome.

Cells are instanced boxes (one scene node for the whole grid, clickable per instance); their
colours are sent at most :data:`REDRAW_HZ` times a second while the map fills in, grey for
cells not planned yet. A click on a cell calls ``on_pick(x, y)``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

import numpy as np
import trimesh
import viser

from app.feasibility import FeasibilityJob
from app.scene.style import MAP_PENDING_RGB, MAP_RGB
from planner.feasibility import Cell, grid_positions
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M

__all__ = ["REDRAW_HZ", "MapDrawing"]

REDRAW_HZ = 3.0
CELL_FILL = 0.9  # fraction of a cell's width drawn (a gap shows the grid)
CELL_THICKNESS_M = 0.002


class MapDrawing:
    """The map of one tab (drawn under ``/map``).

    Args:
        scene: The tab's scene.
        on_pick: Called with the cell centre (x, y) [m] a user clicks.
    """

    def __init__(self, scene: viser.SceneApi, on_pick: Callable[[float, float], None]) -> None:
        self._scene = scene
        self._on_pick = on_pick
        self._handle: viser.BatchedMeshHandle | None = None
        self._positions = np.zeros((0, 2))
        self._index: dict[tuple[float, float], int] = {}
        self._colors = np.zeros((0, 3), dtype=np.uint8)
        self._sent_colors = np.zeros((0, 3), dtype=np.uint8)
        self._watcher: threading.Thread | None = None
        self.job: FeasibilityJob | None = None

    @property
    def colors(self) -> np.ndarray:
        """The cells' colours as last sent (N, 3), in grid order."""
        return self._sent_colors.copy()

    @property
    def positions(self) -> np.ndarray:
        """Cell centres (N, 2) [m], in grid order."""
        return self._positions.copy()

    def lay_out(self, grid: tuple[int, int]) -> None:
        """A grey grid of ``grid`` = (nx, ny) cells over the workspace."""
        self.remove()
        nx, ny = grid
        self._positions = grid_positions(nx, ny)
        self._index = {(float(x), float(y)): i for i, (x, y) in enumerate(self._positions)}
        (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
        box = trimesh.creation.box(
            extents=((x1 - x0) / nx * CELL_FILL, (y1 - y0) / ny * CELL_FILL, CELL_THICKNESS_M)
        )
        n = len(self._positions)
        self._colors = np.tile(np.array(MAP_PENDING_RGB, dtype=np.uint8), (n, 1))
        z = np.full((n, 1), TABLE_Z_M + CELL_THICKNESS_M / 2 + 0.0005)
        self._handle = self._scene.add_batched_meshes_simple(
            "/map",
            box.vertices,
            box.faces,
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
            batched_positions=np.hstack([self._positions, z]),
            batched_colors=self._colors,
            opacity=0.92,
            cast_shadow=False,
            receive_shadow=False,
        )
        self._sent_colors = self._colors.copy()
        self._handle.on_click(self._clicked)

    def paint(self, cells: Sequence[Cell]) -> None:
        """Colour ``cells`` by outcome; sent only if a colour changed."""
        for cell in cells:
            i = self._index.get((cell.x, cell.y))
            if i is not None:
                self._colors[i] = MAP_RGB[cell.outcome.value]
        if self._handle is not None and not np.array_equal(self._colors, self._sent_colors):
            self._handle.batched_colors = self._colors.copy()
            self._sent_colors = self._colors.copy()

    def watch(
        self,
        job: FeasibilityJob,
        update: Callable[[FeasibilityJob], None],
        closed: threading.Event,
    ) -> None:
        """Call ``update(job)`` :data:`REDRAW_HZ` times a second until the job ends (and once
        after)."""
        self.job = job

        def loop() -> None:
            while not closed.is_set():
                finished = job.done
                update(job)
                if finished or job.cancelled:
                    return
                closed.wait(1.0 / REDRAW_HZ)

        self._watcher = threading.Thread(target=loop, name="scene-map", daemon=True)
        self._watcher.start()

    def cancel(self) -> None:
        if self.job is not None:
            self.job.cancel()

    def remove(self) -> None:
        """Cancel any computation and take the map off the table."""
        self.cancel()
        if self._handle is not None:
            self._handle.remove()
            self._handle = None

    @property
    def shown(self) -> bool:
        return self._handle is not None

    def _clicked(self, event: viser.SceneNodePointerEvent[viser.BatchedMeshHandle]) -> None:
        i = event.instance_index
        if i is None or not 0 <= i < len(self._positions):
            return
        x, y = self._positions[i]
        self._on_pick(float(x), float(y))
