"""The feasibility map on the table of one tab: a grid of cells coloured by plan outcome.

Cells are instanced boxes (:class:`CellGrid`: one scene node for the whole grid, clickable per
instance, kept and reused by every later map of the tab; the library's coverage map,
:mod:`app.scene.coverage`, draws its regions with it too); their colours are sent at most
:data:`REDRAW_HZ` times a second while the map fills in, grey for cells not planned yet. A
click on a cell calls ``on_pick(x, y)``.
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

__all__ = ["REDRAW_HZ", "CellGrid", "MapDrawing", "watch"]

REDRAW_HZ = 3.0
CELL_FILL = 0.9  # fraction of a cell's width drawn (a gap shows the grid)
CELL_THICKNESS_M = 0.002


def watch(
    over: Callable[[], bool],
    update: Callable[[], None],
    closed: threading.Event,
    name: str,
    wait_over: Callable[[float], object] | None = None,
) -> threading.Thread:
    """A daemon thread that calls ``update()`` :data:`REDRAW_HZ` times a second until a job
    is ``over()`` (and once after) or the tab is ``closed``. With ``wait_over(timeout_s)``
    (returns once the job is over or the time is up), the last update follows the job's end
    at once instead of at the next tick (up to a third of a second later)."""

    def loop() -> None:
        while not closed.is_set():
            finished = over()
            update()
            if finished:
                return
            if wait_over is None:
                closed.wait(1.0 / REDRAW_HZ)
            else:
                wait_over(1.0 / REDRAW_HZ)

    thread = threading.Thread(target=loop, name=name, daemon=True)
    thread.start()
    return thread


class CellGrid:
    """Equal boxes lying on the table, one colour each, clickable one by one.

    One scene node, kept once made: taking the cells away hides it, and the next lay-out
    moves, resizes (per-instance scales of one unit box) and recolours the same node. So the
    page keeps its mesh and its compiled shader: a new node's shader took 0.5–1.3 s of the
    page's main thread in software WebGL (SwiftShader), during which nothing else showed.

    Args:
        scene: The tab's scene.
        name: Its scene node.
        on_click: Called with the index of the cell a user clicks.
        lift_m: Height of the boxes' bottom above the table top [m] (maps drawn together
            stay apart).
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        name: str,
        on_click: Callable[[int], None],
        lift_m: float = 0.0005,
    ) -> None:
        self._scene = scene
        self._name = name
        self._on_click = on_click
        self._lift_m = lift_m
        self._handle: viser.BatchedMeshHandle | None = None
        self._visible = False
        self.centres = np.zeros((0, 2))
        self._sent = np.zeros((0, 3), dtype=np.uint8)

    @property
    def shown(self) -> bool:
        return self._visible

    @property
    def node(self) -> viser.BatchedMeshHandle | None:
        """The cells' scene node (``None`` before the first lay-out; hidden when not shown)."""
        return self._handle

    @property
    def colors(self) -> np.ndarray:
        """The cells' colours as last sent (N, 3)."""
        return self._sent.copy()

    def lay_out(self, centres: np.ndarray, size_m: tuple[float, float], rgb: np.ndarray) -> None:
        """Cells at ``centres`` (N, 2) [m], each ``size_m`` = (dx, dy) [m] wide (drawn
        :data:`CELL_FILL` of it), coloured ``rgb`` (N, 3)."""
        self.centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        n = len(self.centres)
        z = np.full((n, 1), TABLE_Z_M + CELL_THICKNESS_M / 2 + self._lift_m)
        positions = np.hstack([self.centres, z])
        scales = np.tile([size_m[0] * CELL_FILL, size_m[1] * CELL_FILL, 1.0], (n, 1))
        wxyzs = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        colors = np.asarray(rgb, dtype=np.uint8).reshape(n, 3)
        if self._handle is None:
            box = trimesh.creation.box(extents=(1.0, 1.0, CELL_THICKNESS_M))
            self._handle = self._scene.add_batched_meshes_simple(
                self._name,
                box.vertices,
                box.faces,
                batched_wxyzs=wxyzs,
                batched_positions=positions,
                batched_scales=scales,
                batched_colors=colors,
                lod="off",
                opacity=0.92,
                cast_shadow=False,
                receive_shadow=False,
            )
            self._handle.on_click(self._clicked)
        else:
            # Per-instance arrays before the positions: the page sizes the instances by the
            # positions' count, and reads the others for as many.
            handle = self._handle
            handle.batched_colors = colors
            handle.batched_scales = scales
            handle.batched_wxyzs = wxyzs
            handle.batched_positions = positions
            handle.visible = True
        self._sent = colors.copy()
        self._visible = True

    def paint(self, rgb: np.ndarray) -> None:
        """Colour the cells ``rgb`` (N, 3); sent only if a colour changed."""
        colors = np.asarray(rgb, dtype=np.uint8)
        if self._handle is not None and self._visible and not np.array_equal(colors, self._sent):
            self._handle.batched_colors = colors.copy()
            self._sent = colors.copy()

    def remove(self) -> None:
        """Take the cells off the table (the node is hidden, kept for the next lay-out)."""
        if self._handle is not None and self._visible:
            self._handle.visible = False
        self._visible = False
        self.centres = np.zeros((0, 2))
        self._sent = np.zeros((0, 3), dtype=np.uint8)

    def _clicked(self, event: viser.SceneNodePointerEvent[viser.BatchedMeshHandle]) -> None:
        i = event.instance_index
        if self._visible and i is not None and 0 <= i < len(self.centres):
            self._on_click(int(i))


class MapDrawing:
    """The map of one tab (drawn under ``/map``).

    A new map's cells are drawn with its first results (or once it ends), not grey at once:
    the progress words the controller writes first then reach the page a frame before the
    cells (a software renderer spends 0.1–0.3 s on each frame).

    Args:
        scene: The tab's scene.
        on_pick: Called with the cell centre (x, y) [m] a user clicks.
    """

    def __init__(self, scene: viser.SceneApi, on_pick: Callable[[float, float], None]) -> None:
        self._on_pick = on_pick
        self._grid = CellGrid(scene, "/map", self._clicked)
        self._index: dict[tuple[float, float], int] = {}
        self._colors = np.zeros((0, 3), dtype=np.uint8)
        self._positions = np.zeros((0, 2))
        self._size_m = (0.0, 0.0)
        self._shown = False
        self._watcher: threading.Thread | None = None
        self.job: FeasibilityJob | None = None

    @property
    def colors(self) -> np.ndarray:
        """The cells' colours as last sent (N, 3), in grid order."""
        return self._grid.colors

    @property
    def positions(self) -> np.ndarray:
        """Cell centres (N, 2) [m], in grid order."""
        return self._positions.copy()

    @property
    def node(self) -> viser.BatchedMeshHandle | None:
        """The cells' scene node, one for every map of the tab (``None`` before the first)."""
        return self._grid.node

    def lay_out(self, grid: tuple[int, int]) -> None:
        """A grid of ``grid`` = (nx, ny) cells over the workspace, drawn with the first
        :meth:`paint` (grey where not planned yet)."""
        self.remove()
        nx, ny = grid
        positions = grid_positions(nx, ny)
        self._index = {(float(x), float(y)): i for i, (x, y) in enumerate(positions)}
        (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
        self._colors = np.tile(np.array(MAP_PENDING_RGB, dtype=np.uint8), (len(positions), 1))
        self._positions = np.asarray(positions, dtype=float).reshape(-1, 2)
        self._size_m = ((x1 - x0) / nx, (y1 - y0) / ny)
        self._shown = True

    def paint(self, cells: Sequence[Cell], ended: bool = False) -> None:
        """Colour ``cells`` by outcome; sent only if a colour changed. The cells are drawn
        first when some are planned or the map ``ended``."""
        if not self._shown:
            return
        for cell in cells:
            i = self._index.get((cell.x, cell.y))
            if i is not None:
                self._colors[i] = MAP_RGB[cell.outcome.value]
        if self._grid.shown:
            self._grid.paint(self._colors)
        elif cells or ended:
            self._grid.lay_out(self._positions, self._size_m, self._colors)

    def watch(
        self,
        job: FeasibilityJob,
        update: Callable[[FeasibilityJob], None],
        closed: threading.Event,
    ) -> None:
        """Call ``update(job)`` :data:`REDRAW_HZ` times a second until the job ends (and once
        after, as soon as it ends)."""
        self.job = job
        # Until done, not until cancelled: a cancelled job ends a moment later (its running
        # chunks are dropped), and only the update after that says "cancelled".
        self._watcher = watch(
            lambda: job.done, lambda: update(job), closed, "scene-map", job.wait_done
        )

    def cancel(self) -> None:
        if self.job is not None:
            self.job.cancel()

    def remove(self) -> None:
        """Cancel any computation and take the map off the table (its watcher's last update
        then changes nothing: the job is no longer this map's)."""
        self.cancel()
        self.job = None
        self._shown = False
        self._grid.remove()

    @property
    def shown(self) -> bool:
        """A map is on the table (or being laid out: its cells come with its first results)."""
        return self._shown

    def _clicked(self, i: int) -> None:
        x, y = self._grid.centres[i]
        self._on_pick(float(x), float(y))
