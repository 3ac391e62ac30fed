"""One browser tab of the 3D scene: what ties its panel's controllers and its drawing together.

Each tab that connects gets a :class:`SceneSession` with its own Baxter, containers, gizmos
and panel (viser's per-client ``client.scene`` / ``client.gui``) and an immutable
:class:`~app.scene.state.ClientState` snapshot that is replaced on every change. The session
builds the drawing (:class:`~app.scene.drawing.TabDrawing`) and the panel
(:class:`~app.scene.panel.Panel`), binds one controller to each folder
(:mod:`app.scene.controllers`), and keeps the steps that span folders: loading a
demonstration, an edit of the task (:meth:`SceneSession.edited`), showing plans
(:meth:`SceneSession.show_plans`), colouring what collides.

Threading: viser runs callbacks in a thread pool, possibly out of order, so every callback
takes the session's lock; planning runs without it (and a result whose instance was edited
meanwhile is dropped); the replay is one daemon thread per tab (:mod:`app.scene.replay`), the
feasibility map one job in the pool and a watcher thread that redraws it, the wait for the
page's ``?plan=`` one daemon thread per tab until its page answers or the tab goes.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import viser

from app.feasibility import FeasibilityJob
from app.options import PlanningOptions
from app.scene.camera import DEFAULT_VIEW, frame
from app.scene.controllers import (
    coverage,
    feasibility_map,
    open_plan,
    passive,
    primary,
    replay,
    task,
    upload,
    verdict,
    view,
)
from app.scene.coverage import CoverageDrawing, CoverageView
from app.scene.drawing import SECOND, TabDrawing, body_colours, collision_badge
from app.scene.feasibility_map import MapDrawing
from app.scene.handles import set_pose
from app.scene.ik import StartSolution
from app.scene.page_query import read_page_query
from app.scene.panel import Panel
from app.scene.paths import DEMO_GUIDING
from app.scene.plan_view import PlanView
from app.scene.preview import shown_frames
from app.scene.state import ClientState, clamp_to_workspace, task_and_tool
from app.scene.style import DEMO_RGB, METHOD_RGB
from app.service import DemonstrationRecord, EvaluationJob, PlanningService, ServiceError
from planner.errors import PlannerError
from planner.presets import load_presets
from planner.robot import BaxterLeftArm
from planner.se3 import invert, yaw_of

__all__ = ["SceneSession"]

log = logging.getLogger(__name__)


class SceneSession:
    """The scene of one browser tab (it is the :class:`~app.scene.tab.Tab` of its controllers).

    Args:
        client: The tab.
        service: The planning service shared with the REST routes.
        open_plan_from_url: Open the plan named by the tab's ``?plan=<id>`` once its page
            tells it (a thread waits for the page's answer while the tab is open).
        connected: Whether the tab is still connected (the replay stops drawing as soon as it
            is not, before the disconnect callback closes the session).
        demonstrations_changed: Called after this tab stored a new demonstration (every tab's
            picker then lists it).
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        service: PlanningService,
        open_plan_from_url: bool = True,
        connected: Callable[[], bool] = lambda: True,
        demonstrations_changed: Callable[[], None] = lambda: None,
    ) -> None:
        self.client = client
        self.service = service
        self._connected = connected
        self._demonstrations_changed = demonstrations_changed
        self.arm = BaxterLeftArm()  # not thread-safe: used under self.lock only
        self.lock = threading.RLock()
        self.closed = threading.Event()
        self._generation = 0  # bumped by every edit of the instance

        demos = service.list_demonstrations()
        if not demos:
            raise ServiceError("no demonstrations are stored; the scene has nothing to transfer")
        record = demos[0]
        self.demo_record = record
        with self.lock:  # callbacks of the half-built GUI wait until it is complete
            self._state = self._state_for_demo(record, "cframe")
            self.drawing = TabDrawing(client, record.demonstration.recording, self._guiding_visible)
            frame(client.camera, DEFAULT_VIEW)
            panel = Panel(
                client.gui,
                [r.name for r in demos],
                load_presets(),
                shipped_coverage=coverage.SHIPPED_COVERAGE.is_file(),
            )
            self._verdict = verdict.bind(panel.verdict, self)
            self._view = view.bind(panel.view, self)
            self._map = feasibility_map.bind(panel.map, self)
            self._coverage = coverage.bind(panel.coverage, self)
            self._task = task.bind(panel.task, self, self._verdict, self._map, demos)
            self._replay = replay.bind(panel.replay, self, self._verdict, self._view)
            self._passive = passive.bind(panel.passive, self)
            self._primary = primary.bind(panel.primary, self)
            self.upload = upload.bind(panel.upload, self)
            self._open_plan = open_plan.bind(panel.open_plan, self, self._task)
            self.show_instance(record)
            self.set_status(
                "Drag the passive on the table or the held container, edit the shapes, "
                "press **Plan**."
            )
        self._verdict.enable_click_to_seek()
        if open_plan_from_url:
            # Not waited for here: the session is complete without it, and viser's callback
            # pool, which builds every tab, must not wait on one page.
            threading.Thread(
                target=lambda: self.guarded(self._open_plan_from_url),
                name=f"scene-page-query-{client.client_id}",
                daemon=True,
            ).start()

    # ------------------------------------------------------------------ public API

    @property
    def state(self) -> ClientState:
        return self._state

    @state.setter
    def state(self, state: ClientState) -> None:
        self._state = state

    @property
    def generation(self) -> int:
        return self._generation

    @property
    def replaying(self) -> bool:
        return self._replay.running

    @property
    def map(self) -> MapDrawing:
        return self._map.drawing

    def close(self) -> None:
        """Stop the replay, the map and any pending replan; the tab is gone (idempotent)."""
        self.closed.set()
        with self.lock:
            self._task.close()
            self._map.drawing.cancel()
            self._coverage.cancel()
        self._replay.join()

    def plan(self) -> None:
        """Plan the current instance with the selected method(s) in the pool (blocking)."""
        self._task.plan()

    def save(self) -> list[int]:
        """Store the shown plans (once); returns their ids."""
        return self._task.save()

    def open_plan(self, plan_id: int | str) -> None:
        """Show a stored plan (e.g. made through the API): its task, path and verdict."""
        self._open_plan.open(plan_id)

    def scrub(self, step: int, from_user: bool = False) -> None:
        """Show row ``step`` of the driving plan (a user's move pauses the replay)."""
        self._replay.scrub(step, from_user)

    def play(self) -> None:
        self._replay.play()

    def pause(self) -> None:
        self._replay.pause()

    def move_passive(self, x: float, y: float, yaw: float, dragging: bool = False) -> None:
        """Stand the passive at (x, y) [m] turned by ``yaw`` [rad], kept inside the workspace.

        While ``dragging`` the gizmo (the user's hand) is not moved back by the server.
        """
        self._passive.move(x, y, yaw, dragging)

    def move_start(self, center: np.ndarray, dragging: bool = False) -> StartSolution:
        """Move the held primary's centre to ``center`` (3,) [m]; the arm follows by IK."""
        return self._primary.move_start(center, dragging)

    def show_map(self, show: bool = True) -> FeasibilityJob | None:
        """Compute and draw the feasibility map of the current task (or take it away)."""
        return self._map.show(show)

    @property
    def coverage(self) -> CoverageDrawing:
        return self._coverage.drawing

    def open_coverage(self, text: str | bytes, source: str = "coverage.json") -> CoverageView:
        """Draw a library's coverage (a ``coverage.json``'s text) on the table."""
        return self._coverage.open_text(text, source)

    def evaluate_library(self) -> EvaluationJob:
        """Evaluate the stored recordings of the task's kind; the map fills in as it goes."""
        return self._coverage.evaluate()

    def refresh_demonstrations(self, current: DemonstrationRecord | None = None) -> None:
        """List every stored demonstration in the picker (keeping the selected one)."""
        with self.lock:
            self._task.refresh_demonstrations(current or self.demo_record)

    # ------------------------------------------------------------------ callbacks

    def gone(self) -> bool:
        """The tab is closed, or disconnected and about to be closed."""
        return self.closed.is_set() or not self._connected()

    def guarded(self, fn: Callable[[], None]) -> None:
        """Run a user action; planner and service errors become the status line."""
        if self.gone():
            return
        try:
            fn()
        except (PlannerError, ServiceError) as exc:
            with self.lock:
                self.set_status(f"⚠ {exc}")
        except Exception:
            if self.closed.is_set():  # the tab went away mid-action: nothing to tell
                return
            log.exception("scene action failed (client %s)", self.client.client_id)
            with self.lock:
                self.set_status("⚠ internal error (see the server log)")

    def on(self, handle: Any, fn: Callable[[], None]) -> None:
        """Call ``fn`` under the lock when the user (not the server) changes ``handle``."""

        def callback(event: viser.GuiEvent) -> None:
            if event.client is None:  # the server set the value: not an edit
                return

            def locked() -> None:
                with self.lock:
                    fn()

            self.guarded(locked)

        handle.on_update(callback)

    def on_drag(
        self,
        gizmo: viser.TransformControlsHandle,
        fn: Callable[[viser.TransformControlsHandle, bool], None],
    ) -> None:
        """Call ``fn(gizmo, released)`` under the lock while the user drags ``gizmo``."""

        def callback(event: viser.TransformControlsEvent) -> None:
            def locked() -> None:
                with self.lock:
                    fn(event.target, event.phase == "end")

            self.guarded(locked)

        gizmo.on_update(callback)

    def demonstrations_changed(self) -> None:
        self._demonstrations_changed()

    # ------------------------------------------------------------------ what spans folders

    def set_status(self, text: str) -> None:
        self._state = replace(self._state, status=text)
        self._task.show_status(text)

    def options(self) -> PlanningOptions:
        return self._task.options()

    def select_demo(self, demo_id: int) -> None:
        """Load the demonstration's own task (its containers, passive pose and start)."""
        record = self.service.get_demonstration(demo_id)
        self.invalidate()
        self.demo_record = record
        self._state = self._state_for_demo(record, self._state.method)
        self.drawing.hold(record.demonstration.recording)
        self.show_instance(record)
        self._task.replan_if_auto()

    def edited(self, move_start_gizmo: bool = True, keep_map: bool = False) -> None:
        """The instance changed: drop the stale plans, preview the new transfer.

        A map stays when only the passive moved (its cells are placements of the passive);
        any other edit makes it stale and takes it away.
        """
        self.invalidate()
        if not keep_map:
            self._map.take_away()
        self.show_q(self._state.q_start)
        if move_start_gizmo:
            self._primary.place_start_gizmo()
        self._show_frames()
        self._task.replan_if_auto()

    def invalidate(self) -> None:
        """Forget the plans of the previous instance (and any plan still being computed)."""
        self._generation += 1
        self._state = replace(self._state, playing=False)
        if self._state.plans:
            self._draw_plans({})
            self.set_status("Edited: press **Plan** (or tick **Auto-replan**).")

    def show_instance(self, record: DemonstrationRecord) -> None:
        """Put every control and drawing in line with the state (after a load)."""
        state = self._state
        self._task.show_demonstration(record)
        self._primary.show(state)
        self._passive.show(state)
        self.drawing.draw_container("primary", state.held, state.body_rgb)
        self.drawing.draw_container("passive", state.passive, state.body_rgb)
        self.drawing.label_cframes(state.task)
        prepared = self.service.prepared(record.id)
        self.drawing.paths.draw_guiding(
            DEMO_GUIDING, prepared.guiding.T_world_gripper, DEMO_RGB, 0.02
        )
        self.show_q(state.q_start)
        self._primary.place_start_gizmo()
        self._show_frames()

    def show_plans(self, views: Mapping[str, PlanView]) -> None:
        """Show ``views``: paths, verdict, plot, their C-frames, the robot at their start."""
        self._draw_plans(views)
        self._show_frames()

    def paint_bodies(self, colliding: tuple[str, ...]) -> None:
        """Colour the bodies colliding now red (the others their own colour); state follows."""
        rgb = body_colours(colliding)
        if self._state.body_rgb != rgb or self._state.colliding != colliding:
            self.drawing.paint(rgb)
            self._replay.show_badge(collision_badge(colliding))
        self._state = replace(self._state, body_rgb=rgb, colliding=colliding)

    def update_legend(self) -> None:
        self._view.show_legend(self._state.methods, self._map.drawing.shown)

    def T_gripper_primary(self) -> np.ndarray:
        """The grasp of the demonstration, for the held primary of the state (4, 4); a scoop's
        tool frame in the gripper (its grip)."""
        if self._state.tool is not None:
            return self._state.tool.T_gripper_tool
        return self.demo_record.demonstration.task.grasp.T_gripper_base(self._state.primary)

    def T_world_primary(self, q: np.ndarray) -> np.ndarray:
        """The held primary's base in configuration ``q`` (7,) [rad] (4, 4)."""
        return self.arm.fk(q) @ self.T_gripper_primary()

    def show_q(self, q: np.ndarray) -> None:
        """The robot and the held primary at ``q`` (7,) [rad]."""
        self.drawing.robot.show(q)
        self.drawing.held.place(self.T_world_primary(q))
        self._state = replace(self._state, q_shown=np.asarray(q, dtype=float).copy())

    # ------------------------------------------------------------------ internals

    def _state_for_demo(self, record: DemonstrationRecord, method: str) -> ClientState:
        """The demonstration's own task: its containers, its passive pose, its start."""
        demo = record.demonstration
        prepared = self.service.prepared(record.id)
        T = np.asarray(demo.T_world_passive)
        x, y = clamp_to_workspace(float(T[0, 3]), float(T[1, 3]))
        q = np.asarray(prepared.q_start, dtype=float).copy()
        task, tool = task_and_tool(prepared)
        return ClientState(
            client_id=self.client.client_id,
            demonstration_id=record.id,
            method=method,
            primary=demo.task.primary,
            passive=demo.task.passive,
            passive_xy_yaw=(x, y, yaw_of(T)),
            q_start=q,
            q_shown=q,
            task=task,
            tool=tool,
        )

    def _open_plan_from_url(self) -> None:
        """Open the plan of the tab's ``?plan=<id>``, however long its page takes to say it."""
        plan = read_page_query(self.client, "plan", keep_waiting=lambda: not self.gone())
        if plan is not None:
            self.open_plan(plan)

    def _guiding_visible(self, name: str) -> bool:
        return self._view.guiding_visible(name)

    def _show_frames(self) -> None:
        """C-frames and transferred guiding poses: of the plans, else a live preview."""
        state = self._state
        frames = shown_frames(state, self.service.prepared, self.arm)
        set_pose(self.drawing.primary_cframe, frames.T_primary_cframe)
        set_pose(
            self.drawing.passive_cframe,
            invert(state.T_world_passive) @ frames.T_world_passive_cframe,
        )
        for method in ("cframe", "baseline"):
            T = frames.guiding.get(method, np.zeros((0, 4, 4)))
            self.drawing.paths.draw_guiding(f"/guiding/{method}", T, METHOD_RGB[method], 0.03)
        self._view.apply_visibility()
        self.update_legend()

    def _draw_plans(self, views: Mapping[str, PlanView]) -> None:
        """Draw paths, verdict and plot of ``views`` (empty: clear them)."""
        self.drawing.paths.draw_tool_paths(views, self._view.paths_visible)
        self._state = replace(
            self._state, plans=dict(views), replay_step=0, playing=False, q_second=None
        )
        self._task.plans_shown(views)
        self._verdict.show(views)
        main = self._state.driving_plan
        second = views.get(SECOND)
        two_arms = second is not None and main is not None and main is not second
        self.drawing.show_second_arm(two_arms, self.demo_record.demonstration.recording)
        self._replay.show(main, list(views.values()))
        self.drawing.nearest_label.visible = False
        if main is not None:
            self._replay.show_step(0, force=True)
        else:
            self.paint_bodies(())
