"""The feasibility-map folder: plan a grid of passive placements in the pool, paint the cells
as they come in, move the passive to a clicked cell, and point a failed plan to the nearest
placement that passes."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import replace

from app.feasibility import FeasibilityJob, FeasibilityRequest, start_feasibility
from app.scene.feasibility_map import MapDrawing
from app.scene.handles import assign
from app.scene.panel import MAP_METHODS, MapFolder
from app.scene.plan_view import METHOD_TITLES
from app.scene.tab import Tab
from app.service import ServiceError
from planner.errors import PlannerError
from planner.feasibility import Outcome, nearest_cell
from planner.robot import TABLE_Z_M

__all__ = ["REDRAW_DELAY_S", "MapController", "bind"]

# A change of the grid or method of a shown map recomputes it once the slider rests this long
# (a dragged slider sends every value it passes).
REDRAW_DELAY_S = 0.5


def _cancelling(title: str, done: int, total: int) -> str:
    """The progress from a click on **Cancel map** until the job's running chunks end."""
    return f"Cancelling the {title} map after {done} of {total} cells…"


class MapController:
    def __init__(self, folder: MapFolder, tab: Tab) -> None:
        self._folder = folder
        self._tab = tab
        self.drawing = MapDrawing(tab.client.scene, self._on_pick)
        # Called (under the lock) once a map is complete; the task folder's status uses it.
        self.finished: Callable[[], None] = lambda: None
        self._redraw_timer: threading.Timer | None = None

    def show(self, show: bool = True) -> FeasibilityJob | None:
        """Compute and draw the feasibility map of the current task (or take it away)."""
        tab, folder = self._tab, self._folder
        with tab.lock:
            self.drawing.remove()
            if not show:
                tab.state = replace(tab.state, map_cells=(), map_total=0, map_done=False)
                folder.progress.content = ""
                folder.cancel.disabled = True
                tab.update_legend()
                return None
            state = tab.state
            method = MAP_METHODS[folder.method.value]
            grid = (int(folder.nx.value), int(folder.ny.value))
            # The first thing the page gets (before the job's checks, its cells, the cells'
            # drawing): what it is doing.
            cells = grid[0] * grid[1]
            folder.progress.content = (
                f"Computing the {METHOD_TITLES[method]} map: 0 of {cells} cells…"
            )
            request = FeasibilityRequest(
                demonstration_id=state.demonstration_id,
                primary=state.primary,
                passive=state.passive,
                yaw=state.passive_xy_yaw[2],
                method=method,
                grid=grid,
                options=tab.options(),
                q_start=state.q_start,
            )
            try:
                job = start_feasibility(tab.service, request)
            except Exception:
                folder.progress.content = ""  # the status line says why
                raise
            self.drawing.lay_out(grid)
            tab.state = replace(
                state,
                map_cells=(),
                map_total=job.total,
                map_done=False,
                map_method=method,
                map_generation=tab.generation,
            )
            folder.cancel.disabled = False
            self.drawing.watch(job, self._progress, tab.closed)
            tab.update_legend()
            return job

    def take_away(self) -> None:
        """The task changed beyond the passive's place: a shown map is stale, remove it."""
        if not self.drawing.shown:
            return
        self.drawing.remove()
        assign(self._folder.show, False)
        self._folder.progress.content = "The task changed: show the map again."
        self._tab.state = replace(self._tab.state, map_cells=(), map_total=0, map_done=False)

    def point_to_nearest(self) -> str | None:
        """Point from a failed plan to the nearest placement where every check passes."""
        tab = self._tab
        state = tab.state
        main = state.driving_plan
        if main is None or main.passed or not self._map_of_shown_plans():
            return None
        x, y, _ = state.passive_xy_yaw
        cell = nearest_cell(state.map_cells, x, y, Outcome.PASSES)
        if cell is None:
            return None
        label = tab.drawing.nearest_label
        label.text = f"nearest placement that passes ({cell.x:.2f}, {cell.y:.2f})"
        label.position = (cell.x, cell.y, TABLE_Z_M + 0.03)
        label.visible = True
        return (
            f"Nearest placement where every check passes: x = {cell.x:.3f}, y = {cell.y:.3f} m "
            "(labelled on the map; click its cell to move there)."
        )

    def no_hint_reason(self) -> str:
        """Why :meth:`point_to_nearest` names no placement, as the status's last sentence."""
        state = self._tab.state
        if not self.drawing.shown or state.map_method is None:
            return "Tick **Show feasibility map** to see where it works."
        if not state.map_done:
            return "The feasibility map will name the nearest placement that passes once done."
        if not self._map_of_shown_plans():
            title = METHOD_TITLES[state.map_method]
            return f"The map shown is of the {title} method: map the method planned to compare."
        return "No cell of the map passes every check."

    def _map_of_shown_plans(self) -> bool:
        state = self._tab.state
        return (
            state.map_method is not None
            and state.map_method in state.plans
            and state.map_generation is not None
        )

    def settings_changed(self) -> None:
        """The grid or method changed: a shown map is recomputed once the sliders rest."""
        tab, folder = self._tab, self._folder
        if not self.drawing.shown:
            return
        job = self.drawing.job
        pending = self._redraw_timer is not None and not self._redraw_timer.finished.is_set()
        if not pending and job is not None and self._asked(job):
            return  # a late event of a value the map already has: nothing changed
        if self._redraw_timer is not None:
            self._redraw_timer.cancel()
        grid = f"{int(folder.nx.value)} × {int(folder.ny.value)}"
        folder.progress.content = f"Recomputing the map ({folder.method.value}, {grid} cells)…"

        def redraw() -> None:
            with tab.lock:
                if tab.closed.is_set() or not self.drawing.shown:
                    return
            self.show(True)

        self._redraw_timer = threading.Timer(REDRAW_DELAY_S, lambda: tab.guarded(redraw))
        self._redraw_timer.daemon = True
        self._redraw_timer.start()

    def _asked(self, job: FeasibilityJob) -> bool:
        """The folder's grid and method are those ``job`` computes."""
        folder = self._folder
        grid = (int(folder.nx.value), int(folder.ny.value))
        return job.request.grid == grid and job.request.method == MAP_METHODS[folder.method.value]

    def _on_pick(self, x: float, y: float) -> None:
        tab = self._tab

        def pick() -> None:
            with tab.lock:
                _, _, yaw = tab.state.passive_xy_yaw
                tab.move_passive(x, y, yaw)
                tab.set_status(f"Passive moved to the map cell at ({x:.3f}, {y:.3f}) m.")

        tab.guarded(pick)

    def _progress(self, job: FeasibilityJob) -> None:
        """Redraw the map's colours and progress (from the map's watcher thread)."""
        tab, folder = self._tab, self._folder
        with tab.lock:
            if tab.closed.is_set() or self.drawing.job is not job:
                return
            cells = job.cells
            done = job.done
            self.drawing.paint(cells, ended=done)
            tab.state = replace(
                tab.state, map_cells=tuple(cells), map_total=job.total, map_done=done
            )
            counts = {o: sum(c.outcome is o for c in cells) for o in Outcome}
            tally = (
                f"{counts[Outcome.PASSES]} pass · {counts[Outcome.FAILS_CHECKS]} collide or "
                f"spill · {counts[Outcome.UNREACHABLE]} unreachable"
            )
            title = METHOD_TITLES[job.request.method]
            if done:
                folder.cancel.disabled = True
                try:
                    job.wait(0)
                    head = f"{title} map: {len(cells)} cells"
                except (PlannerError, ServiceError) as exc:
                    head = f"⚠ map stopped: {exc}"
                if job.cancelled:
                    head = f"{title} map cancelled after {len(cells)} of {job.total} cells"
                folder.progress.content = (
                    f"{head}. {tally}. Click a cell to move the passive there."
                )
                self.point_to_nearest()
                self.finished()
            elif job.cancelled:  # its running chunks are finishing
                folder.progress.content = _cancelling(title, len(cells), job.total)
            else:
                folder.progress.content = f"{title} map: {len(cells)} of {job.total} cells… {tally}"

    def cancel(self) -> None:
        """Stop the map being computed; said at once (its running chunks finish first)."""
        tab, folder = self._tab, self._folder
        with tab.lock:
            job = self.drawing.job
            if self._redraw_timer is not None:  # nor recomputed after the click
                self._redraw_timer.cancel()
            if job is None or job.done:
                return
            self.drawing.cancel()
            folder.cancel.disabled = True
            title = METHOD_TITLES[job.request.method]
            folder.progress.content = _cancelling(title, len(job.cells), job.total)


def bind(folder: MapFolder, tab: Tab) -> MapController:
    controller = MapController(folder, tab)

    def toggle() -> None:
        controller.show(bool(folder.show.value))

    tab.on(folder.show, toggle)
    for control in (folder.method, folder.nx, folder.ny):
        tab.on(control, controller.settings_changed)
    folder.cancel.on_click(lambda _: tab.guarded(controller.cancel))
    return controller
