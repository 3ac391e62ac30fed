"""One browser tab of the 3D scene: its state, its controls' callbacks, its drawing.

Each tab that connects gets a :class:`SceneSession` with its own Baxter, containers, gizmos
and panel (viser's per-client ``client.scene`` / ``client.gui``) and an immutable
:class:`~app.scene.state.ClientState` snapshot that is replaced on every change. Plans go
through the service's worker pool like the REST routes' (:mod:`app.scene.planning`) and are
stored when **Save** is pressed.

Threading: viser runs callbacks in a thread pool, possibly out of order, so every callback
takes the session's lock; planning runs without it (and a result whose instance was edited
meanwhile is dropped); the replay is one daemon thread per tab (:mod:`app.scene.replay`), the
feasibility map one job in the pool and a watcher thread that redraws it.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import viser
import viser.transforms as vtf
from viser._messages import RunJavascriptMessage

from app.feasibility import FeasibilityJob, FeasibilityRequest, start_feasibility
from app.options import PlanningOptions
from app.scene.camera import DEFAULT_VIEW, PRESETS, follow, frame
from app.scene.containers import CUSTOM_CHOICE, DEMO_CHOICE, ContainerControls, draw_container
from app.scene.feasibility_map import MapDrawing
from app.scene.handles import assign, set_pose, wxyz
from app.scene.ik import StartSolution, solve_start
from app.scene.page_query import read_page_query
from app.scene.panel import MAP_METHODS, Panel
from app.scene.plan_view import METHOD_TITLES, PlanView
from app.scene.planning import document_of, plan_unsaved, save
from app.scene.plot import TiltPlot, tilt_plot
from app.scene.replay import Replay
from app.scene.robot import RobotDrawing
from app.scene.state import LIP_CHOICES, METHOD_CHOICES, ClientState, clamp_to_workspace
from app.scene.style import (
    COLLISION_RGB,
    DEMO_RGB,
    METHOD_RGB,
    PASSIVE_RGB,
    PRIMARY_RGB,
    SECOND_ARM_OPACITY,
    legend_markdown,
)
from app.scene.table import TABLE_X_M, TABLE_Y_M
from app.scene.upload import PendingUpload
from app.scene.verdict import verdict_markdown
from app.service import DemonstrationRecord, PlanningService, ServiceError
from app.worker import PlanDocument
from planner.cframes import LipRule
from planner.containers import Container
from planner.demonstration import JOINT_ANGLES_FILE, OBJECT_POSES_FILE
from planner.errors import PlannerError
from planner.feasibility import Outcome, nearest_cell
from planner.presets import load_presets
from planner.robot import TABLE_Z_M, BaxterLeftArm
from planner.se3 import invert, yaw_of
from planner.transfer import Method, transfer_guiding_poses

__all__ = ["SceneSession"]

log = logging.getLogger(__name__)

AUTO_REPLAN_DELAY_S = 0.6
URL_QUERY_TIMEOUT_S = 5.0
SECOND = "baseline"  # the method on the second arm when both are shown

# A click on the tilt plot seeks the replay: the script finds the fraction of the plot's width
# clicked and types the matching step into the "Replay step" box, as a user would.
SEEK_SCRIPT = """
(() => {
  if (window.__motionTransferSeek) return;
  window.__motionTransferSeek = true;
  document.addEventListener("click", (e) => {
    const over = e.target.closest && e.target.closest(".u-over");
    if (!over) return;
    const label = [...document.querySelectorAll("label")]
      .find((l) => l.textContent.trim() === "Replay step");
    const row = label && label.closest(".mantine-Flex-root");
    const input = row && row.querySelector("input.mantine-NumberInput-input");
    const thumb = row && row.querySelector("[role=slider]");
    if (!input || !thumb || input.disabled) return;
    const r = over.getBoundingClientRect();
    const f = Math.min(1, Math.max(0, (e.clientX - r.left) / r.width));
    const max = Number(thumb.getAttribute("aria-valuemax") || 0);
    const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
    set.call(input, String(Math.round(f * max)));
    input.dispatchEvent(new Event("input", { bubbles: true }));
    input.dispatchEvent(new KeyboardEvent("keydown", { key: "Enter", bubbles: true }));
  }, true);
})();
"""


def _rgba(rgb: tuple[int, int, int], alpha: float) -> tuple[float, float, float, float]:
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, alpha)


class SceneSession:
    """The scene of one browser tab.

    Args:
        client: The tab.
        service: The planning service shared with the REST routes.
        open_plan_from_url: Open the plan named by the tab's ``?plan=<id>`` on start.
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
        self._service = service
        self._connected = connected
        self._demonstrations_changed = demonstrations_changed
        self._arm = BaxterLeftArm()  # not thread-safe: used under self._lock only
        self._lock = threading.RLock()
        self._closed = threading.Event()
        self._replay = Replay(
            self._lock,
            self._closed,
            f"scene-replay-{client.client_id}",
            tick=self._replay_tick,
            ended=lambda: setattr(self, "_state", replace(self._state, playing=False)),
        )
        self._replay_clock_s = 0.0
        self._generation = 0  # bumped by every edit of the instance
        self._planning = False
        self._replan_pending = False
        self._replan_timer: threading.Timer | None = None
        self._presets = load_presets()
        self._path_nodes: dict[str, viser.LineSegmentsHandle] = {}
        self._guiding_nodes: dict[str, viser.SceneNodeHandle] = {}
        self._documents: list[PlanDocument] = []  # of the shown plans, until saved
        self._plot = tilt_plot({})
        self._playhead: int | None = None
        self._second_arm: RobotDrawing | None = None
        self._upload = PendingUpload()
        self._following = False

        demos = service.list_demonstrations()
        if not demos:
            raise ServiceError("no demonstrations are stored; the scene has nothing to transfer")
        record = demos[0]
        self._demo_record = record
        with self._lock:  # callbacks of the half-built GUI wait until it is complete
            self._state = self._state_for_demo(record, "cframe")
            self._build_scene(record)
            self._build_gui(demos)
            self._show_instance(record)
            self._set_status(
                "Drag the passive on the table or the held container, edit the shapes, "
                "press **Plan**."
            )
        self._run_js(SEEK_SCRIPT)
        if open_plan_from_url:
            plan = read_page_query(client, "plan", URL_QUERY_TIMEOUT_S)
            if plan is not None and not self._closed.is_set():
                self._guarded(lambda: self.open_plan(plan))

    # ------------------------------------------------------------------ public API

    @property
    def state(self) -> ClientState:
        return self._state

    @property
    def replaying(self) -> bool:
        return self._replay.running

    @property
    def map(self) -> MapDrawing:
        return self._map

    def close(self) -> None:
        """Stop the replay, the map and any pending replan; the tab is gone (idempotent)."""
        self._closed.set()
        with self._lock:
            if self._replan_timer is not None:
                self._replan_timer.cancel()
            self._map.cancel()
        self._replay.join()

    def plan(self) -> None:
        """Plan the current instance with the selected method(s) in the pool (blocking)."""
        with self._lock:
            if self._planning:
                self._replan_pending = True
                return
            self._planning = True
            self._replan_pending = False
            generation = self._generation
            state = self._state
            self._panel.plan.disabled = True
            self._set_status("Planning…")
        try:
            try:
                instance = state.instance()
                options = self._options()
                documents = plan_unsaved(
                    self._service, state.demonstration_id, instance, state.methods, options
                )
            except (PlannerError, ServiceError) as exc:
                with self._lock:
                    self._set_status(f"⚠ {exc}")
                return
            with self._lock:
                if self._gone():  # the tab closed while planning: draw nothing
                    return
                if generation != self._generation:
                    self._set_status("The task was edited while planning: press **Plan** again.")
                    return
                views = {
                    d.method: PlanView.from_document(
                        document_of(d), state.demonstration_id, self._arm
                    )
                    for d in documents
                }
                self._documents = documents
                self._show_plans(views)
                self._set_status(self._planned_message(views))
        finally:
            with self._lock:
                self._planning = False
                self._panel.plan.disabled = False
                again = self._replan_pending and not self._closed.is_set()
            if again:
                self._schedule_replan()

    def save(self) -> list[int]:
        """Store the shown plans (once); returns their ids."""
        with self._lock:
            state = self._state
            if not state.plans:
                return []
            if all(v.plan_id is not None for v in state.plans.values()):
                return [v.plan_id for v in state.plans.values() if v.plan_id is not None]
            instance = state.instance()
            records = save(
                self._service, state.demonstration_id, instance, self._options(), self._documents
            )
            ids = {r.method: r.stored_id for r in records}
            plans = {m: replace(v, plan_id=ids[m]) for m, v in state.plans.items()}
            self._state = replace(state, plans=plans)
            self._documents = []
            self._panel.save.disabled = True
            self._panel.verdict.content = verdict_markdown(list(plans.values()))
            self._set_status(
                "Saved "
                + ", ".join(f"{v.title} as plan {v.plan_id}" for v in plans.values())
                + " (also at `/api/plans/<id>`)."
            )
            return list(ids.values())

    def open_plan(self, plan_id: int | str) -> None:
        """Show a stored plan (e.g. made through the API): its task, path and verdict."""
        try:
            pid = int(str(plan_id).strip())
        except ValueError:
            with self._lock:
                self._set_status(f"⚠ plan id must be a whole number, got {plan_id!r}")
            return
        record = self._service.get_plan(pid)
        with self._lock:
            view = PlanView.from_record(record, self._arm)
            demo = self._service.get_demonstration(view.demonstration_id)
            self.refresh_demonstrations(demo)
            T = view.T_world_passive
            self._invalidate()
            self._demo_record = demo
            self._state = replace(
                self._state,
                demonstration_id=demo.id,
                method=view.method,
                primary=view.primary,
                passive=view.passive,
                passive_xy_yaw=(float(T[0, 3]), float(T[1, 3]), yaw_of(T)),
                q_start=view.q[0].copy(),
            )
            assign(
                self._panel.method,
                next(label for label, ms in METHOD_CHOICES.items() if ms == (view.method,)),
            )
            self._show_instance(demo)
            self._show_plans({view.method: view})
            self._set_status(f"Opened plan {pid} ({view.title}).")

    def scrub(self, step: int, from_user: bool = False) -> None:
        """Show row ``step`` of the driving plan (a user's move pauses the replay)."""
        with self._lock:
            view = self._state.driving_plan
            if view is None:
                return
            if from_user and self._state.playing:
                self._state = replace(self._state, playing=False)
            step = int(np.clip(step, 0, view.steps - 1))
            self._replay_clock_s = float(view.time_s[step])
            self._show_step(step, echo_slider=not from_user)

    def play(self) -> None:
        with self._lock:
            view = self._state.driving_plan
            if view is None or self._closed.is_set():
                return
            if self._state.replay_step >= view.steps - 1:
                self._replay_clock_s = 0.0
            self._state = replace(self._state, playing=True)
            self._replay.start()

    def pause(self) -> None:
        with self._lock:
            self._state = replace(self._state, playing=False)

    def move_passive(self, x: float, y: float, yaw: float, dragging: bool = False) -> None:
        """Stand the passive at (x, y) [m] turned by ``yaw`` [rad], kept inside the workspace.

        While ``dragging`` the gizmo (the user's hand) is not moved back by the server.
        """
        with self._lock:
            cx, cy = clamp_to_workspace(x, y)
            self._set_passive_pose(cx, cy, yaw, from_gizmo=dragging)
            if (cx, cy) != (x, y):
                self._set_status("The passive stays inside the table workspace.")

    def move_start(self, center: np.ndarray, dragging: bool = False) -> StartSolution:
        """Move the held primary's centre to ``center`` (3,) [m]; the arm follows by IK.

        An unreachable start (outside the joint limits or the arm's reach) keeps the last
        reachable one and says so; the returned solution tells which happened.
        """
        with self._lock:
            state = self._state
            T_primary = self._T_world_primary(state.q_start, state.primary)
            T_goal = T_primary.copy()
            T_goal[:3, 3] += np.asarray(center, dtype=float) - self._start_gizmo_center(
                T_primary, state
            )
            T_gripper_goal = T_goal @ invert(self._T_gripper_primary(state.primary))
            solution = solve_start(self._arm, state.q_start, T_gripper_goal)
            if solution.reached:
                self._state = replace(self._state, q_start=solution.q)
                self._edited(move_start_gizmo=not dragging)
            else:
                self._set_status(
                    f"⚠ That start is out of reach ({solution.position_error_m * 1000:.0f} mm "
                    "off within the joint limits): keeping the last reachable one."
                )
                if not dragging:
                    self._place_start_gizmo()
            return solution

    def show_map(self, show: bool = True) -> FeasibilityJob | None:
        """Compute and draw the feasibility map of the current task (or take it away)."""
        with self._lock:
            self._map.remove()
            if not show:
                self._state = replace(self._state, map_cells=(), map_total=0, map_done=False)
                self._panel.map_progress.content = ""
                self._panel.map_cancel.disabled = True
                self._update_legend()
                return None
            state = self._state
            method = MAP_METHODS[self._panel.map_method.value]
            grid = (int(self._panel.map_nx.value), int(self._panel.map_ny.value))
            request = FeasibilityRequest(
                demonstration_id=state.demonstration_id,
                primary=state.primary,
                passive=state.passive,
                yaw=state.passive_xy_yaw[2],
                method=method,
                grid=grid,
                options=self._options(),
                q_start=state.q_start,
            )
            job = start_feasibility(self._service, request)
            self._map.lay_out(grid)
            self._state = replace(
                state,
                map_cells=(),
                map_total=job.total,
                map_done=False,
                map_method=method,
                map_generation=self._generation,
            )
            self._panel.map_cancel.disabled = False
            self._panel.map_progress.content = f"Planning 0 of {job.total} cells…"
            self._map.watch(job, self._map_progress, self._closed)
            self._update_legend()
            return job

    def refresh_demonstrations(self, current: DemonstrationRecord | None = None) -> None:
        """List every stored demonstration in the picker (keeping the selected one)."""
        with self._lock:
            demos = self._service.list_demonstrations()
            self._demo_ids = {r.name: r.id for r in demos}
            self._panel.demo.options = tuple(self._demo_ids)
            assign(self._panel.demo, (current or self._demo_record).name)

    # ------------------------------------------------------------------ building

    def _state_for_demo(self, record: DemonstrationRecord, method: str) -> ClientState:
        """The demonstration's own task: its containers, its passive pose, its start."""
        demo = record.demonstration
        prepared = self._service.prepared(record.id)
        T = np.asarray(demo.T_world_passive)
        x, y = clamp_to_workspace(float(T[0, 3]), float(T[1, 3]))
        q = np.asarray(prepared.q_start, dtype=float).copy()
        return ClientState(
            client_id=self.client.client_id,
            demonstration_id=record.id,
            method=method,
            primary=demo.task.primary,
            passive=demo.task.passive,
            passive_xy_yaw=(x, y, yaw_of(T)),
            q_start=q,
            q_shown=q,
        )

    def _build_scene(self, record: DemonstrationRecord) -> None:
        sc = self.client.scene
        rec = record.demonstration.recording
        self._robot = RobotDrawing(
            self.client,
            q_right=np.asarray(rec.q_right[0]),
            gripper_open=(float(rec.gripper_left[0]), float(rec.gripper_right[0])),
        )
        self._primary_node = sc.add_frame("/primary", show_axes=False)
        self._primary_cframe = sc.add_frame(
            "/primary/cframe", axes_length=0.06, axes_radius=0.003, origin_radius=0.006
        )
        sc.add_label("/primary/cframe/label", "Cr", position=(0.0, 0.0, 0.02))
        self._start_gizmo = sc.add_transform_controls(
            "/start_gizmo",
            scale=0.16,
            disable_rotations=True,
            depth_test=False,
            opacity=0.85,
        )
        self._passive_gizmo = sc.add_transform_controls(
            "/passive",
            scale=0.22,
            active_axes=(True, True, False),  # x, y arrows, the x-y plane and yaw only
            depth_test=False,
            opacity=0.85,
        )
        self._passive_cframe = sc.add_frame(
            "/passive/cframe", axes_length=0.06, axes_radius=0.003, origin_radius=0.006
        )
        sc.add_label("/passive/cframe/label", "Cs", position=(0.0, 0.0, 0.02))
        self._ghost_node = sc.add_frame("/ghost", show_axes=False, visible=False)
        # The table turns red where the held container goes into it (the top itself is
        # shared by every tab, so each tab has its own red cover).
        (x0, x1), (y0, y1) = TABLE_X_M, TABLE_Y_M
        self._table_hit = sc.add_box(
            "/table_hit",
            color=COLLISION_RGB,
            dimensions=(x1 - x0, y1 - y0, 0.002),
            position=((x0 + x1) / 2, (y0 + y1) / 2, TABLE_Z_M + 0.001),
            opacity=0.55,
            visible=False,
        )
        self._nearest_label = sc.add_label(
            "/nearest", "", position=(0.0, 0.0, TABLE_Z_M), visible=False
        )
        self._map = MapDrawing(sc, self._on_map_pick)
        self._start_gizmo.on_update(self._wrap_drag(self._on_start_drag))
        self._passive_gizmo.on_update(self._wrap_drag(self._on_passive_drag))
        frame(self.client.camera, DEFAULT_VIEW)

    def _build_gui(self, demos: list[DemonstrationRecord]) -> None:
        self._demo_ids = {r.name: r.id for r in demos}
        self._panel = Panel(self.client.gui, [r.name for r in demos], self._presets)
        p = self._panel
        self._on(p.demo, lambda: self._select_demo(self._demo_ids[p.demo.value]))
        self._on(p.method, self._on_method)
        p.plan.on_click(lambda _: self._guarded(self.plan))
        p.save.on_click(lambda _: self._guarded(self._on_save))
        p.replay.on_click(lambda e: self._guarded(lambda: self._on_replay(e.target.value)))
        self._on(p.step, lambda: self.scrub(int(p.step.value), from_user=True))
        p.csv.on_click(lambda _: self._guarded(self._download_csv))
        p.open.on_click(lambda _: self._guarded(lambda: self.open_plan(p.plan_id.value)))
        p.reset_start.on_click(lambda _: self._guarded(self._reset_start))
        for controls, role in ((p.passive, "passive"), (p.primary, "primary")):
            self._on(controls.preset, functools.partial(self._on_preset, controls, role))
            for slider in controls.sliders.values():
                self._on(slider, functools.partial(self._on_container_sliders, controls, role))
        for slider in (p.x, p.y, p.yaw):
            self._on(slider, self._on_pose_sliders)
        for box in (p.show_guiding, p.show_demo_guiding, p.show_frames, p.show_path):
            self._on(box, self._apply_visibility)
        self._on(p.map_show, self._on_map_toggle)
        p.map_cancel.on_click(lambda _: self._guarded(self._map.cancel))
        p.camera.on_click(lambda e: self._guarded(lambda: self._on_camera(e.target.value)))
        p.upload.on_upload(lambda _: self._guarded(self._on_upload))
        p.upload_add.on_click(lambda _: self._guarded(self._add_uploaded))

    # ------------------------------------------------------------------ callbacks

    def _gone(self) -> bool:
        """The tab is closed, or disconnected and about to be closed."""
        return self._closed.is_set() or not self._connected()

    def _guarded(self, fn: Callable[[], None]) -> None:
        """Run a user action; planner and service errors become the status line."""
        if self._gone():
            return
        try:
            fn()
        except (PlannerError, ServiceError) as exc:
            with self._lock:
                self._set_status(f"⚠ {exc}")
        except Exception:
            if self._closed.is_set():  # the tab went away mid-action: nothing to tell
                return
            log.exception("scene action failed (client %s)", self.client.client_id)
            with self._lock:
                self._set_status("⚠ internal error (see the server log)")

    def _on(self, handle: Any, fn: Callable[[], None]) -> None:
        """Call ``fn`` under the lock when the user (not the server) changes ``handle``."""

        def callback(event: viser.GuiEvent) -> None:
            if event.client is None:  # the server set the value: not an edit
                return

            def locked() -> None:
                with self._lock:
                    fn()

            self._guarded(locked)

        handle.on_update(callback)

    def _wrap_drag(
        self, fn: Callable[[viser.TransformControlsHandle, bool], None]
    ) -> Callable[[viser.TransformControlsEvent], None]:
        def callback(event: viser.TransformControlsEvent) -> None:
            def locked() -> None:
                with self._lock:
                    fn(event.target, event.phase == "end")

            self._guarded(locked)

        return callback

    def _run_js(self, source: str) -> None:
        # viser 1.1.1 internals, as in app.scene.page_query.
        self.client._websock_connection.queue_message(RunJavascriptMessage(source=source))

    def _options(self) -> PlanningOptions:
        return PlanningOptions(lip_rule=LipRule(LIP_CHOICES[self._panel.lip.value]))

    def _on_method(self) -> None:
        methods = METHOD_CHOICES[self._panel.method.value]
        method = "both" if len(methods) == 2 else methods[0]
        if method == self._state.method:
            return
        self._state = replace(self._state, method=method)
        self._edited()

    def _on_preset(self, controls: ContainerControls, role: str) -> None:
        choice = controls.preset.value
        demo_task = self._demo_record.demonstration.task
        demo_container = demo_task.primary if role == "primary" else demo_task.passive
        if choice == CUSTOM_CHOICE:
            return
        container = demo_container if choice == DEMO_CHOICE else controls.presets[choice]
        controls.show(container, demo_container)
        self._set_container(role, container)

    def _on_container_sliders(self, controls: ContainerControls, role: str) -> None:
        container = controls.read()
        demo_task = self._demo_record.demonstration.task
        demo_container = demo_task.primary if role == "primary" else demo_task.passive
        assign(controls.preset, controls.choice_for(container, demo_container))
        self._set_container(role, container)

    def _on_pose_sliders(self) -> None:
        yaw = math.radians(self._panel.yaw.value)
        self.move_passive(float(self._panel.x.value), float(self._panel.y.value), yaw)

    def _on_passive_drag(self, gizmo: viser.TransformControlsHandle, released: bool) -> None:
        x, y, _ = (float(v) for v in gizmo.position)
        R = vtf.SO3(np.asarray(gizmo.wxyz, dtype=float)).as_matrix()
        self.move_passive(x, y, yaw_of(R), dragging=not released)

    def _on_start_drag(self, gizmo: viser.TransformControlsHandle, released: bool) -> None:
        self.move_start(np.asarray(gizmo.position, dtype=float), dragging=not released)

    def _on_replay(self, action: str) -> None:
        if action == "Play":
            self.play()
        elif action == "Pause":
            self.pause()
        else:
            self.pause()
            self.scrub(0)

    def _on_save(self) -> None:
        self.save()

    def _on_map_toggle(self) -> None:
        self.show_map(bool(self._panel.map_show.value))

    def _on_camera(self, choice: str) -> None:
        with self._lock:
            self._following = choice == "Follow"
            if self._following:
                follow(self.client.camera, self._primary_centre())
                self._panel.follow_note.content = "Following the held container."
            else:
                frame(self.client.camera, PRESETS[choice])
                self._panel.follow_note.content = ""

    def _on_map_pick(self, x: float, y: float) -> None:
        def pick() -> None:
            with self._lock:
                _, _, yaw = self._state.passive_xy_yaw
                self.move_passive(x, y, yaw)
                self._set_status(f"Passive moved to the map cell at ({x:.3f}, {y:.3f}) m.")

        self._guarded(pick)

    def _map_progress(self, job: FeasibilityJob) -> None:
        """Redraw the map's colours and progress (from the map's watcher thread)."""
        with self._lock:
            if self._closed.is_set() or self._map.job is not job:
                return
            cells = job.cells
            self._map.paint(cells)
            done = job.done
            self._state = replace(
                self._state, map_cells=tuple(cells), map_total=job.total, map_done=done
            )
            counts = {o: sum(c.outcome is o for c in cells) for o in Outcome}
            tally = (
                f"{counts[Outcome.PASSES]} pass · {counts[Outcome.FAILS_CHECKS]} collide or "
                f"spill · {counts[Outcome.UNREACHABLE]} unreachable"
            )
            title = METHOD_TITLES[job.request.method]
            if done:
                self._panel.map_cancel.disabled = True
                try:
                    job.wait(0)
                    head = f"{title} map: {len(cells)} cells"
                except (PlannerError, ServiceError) as exc:
                    head = f"⚠ map stopped: {exc}"
                if job.cancelled:
                    head = f"{title} map cancelled after {len(cells)} of {job.total} cells"
                self._panel.map_progress.content = (
                    f"{head}. {tally}. Click a cell to move the passive there."
                )
                self._point_to_nearest()
            else:
                self._panel.map_progress.content = (
                    f"{title} map: {len(cells)} of {job.total} cells… {tally}"
                )

    def _on_upload(self) -> None:
        upload = self._panel.upload.value
        with self._lock:
            self._upload = self._upload.add(upload.name, upload.content)
            self._panel.upload_files.content = self._upload.summary()
            if not self._panel.upload_name.value:
                assign(self._panel.upload_name, self._upload.suggested_name())
            self._panel.upload_add.disabled = not self._upload.complete

    def _add_uploaded(self) -> None:
        with self._lock:
            pending = self._upload
            name = str(self._panel.upload_name.value).strip()
        if not pending.complete:
            raise ServiceError("add joint_angles.csv and object_poses.csv first")
        record = self._service.add_demonstration(
            pending.files[JOINT_ANGLES_FILE],
            pending.files[OBJECT_POSES_FILE],
            pending.task_json(),
            name,
        )
        with self._lock:
            self._upload = PendingUpload()
            self._panel.upload_files.content = ""
            assign(self._panel.upload_name, "")
            self._panel.upload_add.disabled = True
            self.refresh_demonstrations()
            self._select_demo(record.id)
            self._set_status(f"Added demonstration {record.name!r} (id {record.id}).")
        self._demonstrations_changed()

    def _download_csv(self) -> None:
        if any(v.plan_id is None for v in self._state.plans.values()):
            self.save()  # a CSV that leaves for the robot belongs to a stored plan
        for view in self._state.plans.values():
            if view.export_refusal is not None or view.plan_id is None:
                continue  # only plans that passed their checks leave for the robot
            csv = self._service.plan_csv(view.plan_id)
            self.client.send_file_download(
                f"plan-{view.plan_id}-{view.method}.csv", csv.encode(), save_immediately=True
            )

    def _reset_start(self) -> None:
        with self._lock:
            prepared = self._service.prepared(self._state.demonstration_id)
            self._state = replace(self._state, q_start=np.asarray(prepared.q_start).copy())
            self._edited(move_start_gizmo=True)

    # ------------------------------------------------------------------ edits

    def _select_demo(self, demo_id: int) -> None:
        record = self._service.get_demonstration(demo_id)
        self._invalidate()
        self._demo_record = record
        self._state = self._state_for_demo(record, self._state.method)
        rec = record.demonstration.recording
        self._robot.hold(
            np.asarray(rec.q_right[0]), (float(rec.gripper_left[0]), float(rec.gripper_right[0]))
        )
        self._show_instance(record)
        if self._panel.auto.value:
            self._schedule_replan()

    def _set_container(self, role: str, container: Container) -> None:
        if getattr(self._state, role) == container:
            return
        if role == "primary":
            self._state = replace(self._state, primary=container)
        else:
            self._state = replace(self._state, passive=container)
        self._draw_container(role)
        self._edited(move_start_gizmo=True)

    def _set_passive_pose(self, x: float, y: float, yaw: float, from_gizmo: bool = False) -> None:
        yaw = math.remainder(yaw, 2.0 * math.pi)
        turned = not math.isclose(yaw, self._state.passive_xy_yaw[2], abs_tol=1e-6)
        self._state = replace(self._state, passive_xy_yaw=(x, y, yaw))
        if not from_gizmo:
            set_pose(self._passive_gizmo, self._state.T_world_passive)
        self._show_pose_sliders()
        self._edited(keep_map=not turned)  # the map's cells all have the passive's old yaw

    def _edited(self, move_start_gizmo: bool = True, keep_map: bool = False) -> None:
        """The instance changed: drop the stale plans, preview the new transfer.

        A map stays when only the passive moved (its cells are placements of the passive);
        any other edit makes it stale and takes it away.
        """
        self._invalidate()
        if not keep_map and self._map.shown:
            self._map.remove()
            assign(self._panel.map_show, False)
            self._panel.map_progress.content = "The task changed: show the map again."
            self._state = replace(self._state, map_cells=(), map_total=0, map_done=False)
        self._show_q(self._state.q_start)
        if move_start_gizmo:
            self._place_start_gizmo()
        self._show_frames()
        if self._panel.auto.value:
            self._schedule_replan()

    def _invalidate(self) -> None:
        """Forget the plans of the previous instance (and any plan still being computed)."""
        self._generation += 1
        self._state = replace(self._state, playing=False)
        if self._state.plans:
            self._draw_plans({})
            self._set_status("Edited: press **Plan** (or tick **Auto-replan**).")

    def _schedule_replan(self) -> None:
        with self._lock:
            if self._replan_timer is not None:
                self._replan_timer.cancel()
            if self._closed.is_set():
                return
            self._replan_timer = threading.Timer(
                AUTO_REPLAN_DELAY_S, lambda: self._guarded(self.plan)
            )
            self._replan_timer.daemon = True
            self._replan_timer.start()

    # ------------------------------------------------------------------ drawing

    def _T_gripper_primary(self, primary: Container) -> np.ndarray:
        return self._demo_record.demonstration.task.grasp.T_gripper_base(primary)

    def _T_world_primary(self, q: np.ndarray, primary: Container) -> np.ndarray:
        return self._arm.fk(q) @ self._T_gripper_primary(primary)

    @staticmethod
    def _start_gizmo_center(T_world_primary: np.ndarray, state: ClientState) -> np.ndarray:
        """The start gizmo sits at the middle of the held container's axis."""
        return T_world_primary[:3, 3] + T_world_primary[:3, 2] * (state.primary.h / 2.0)

    def _primary_centre(self) -> np.ndarray:
        T = self._T_world_primary(self._state.q_shown, self._state.primary)
        return self._start_gizmo_center(T, self._state)

    def _place_start_gizmo(self) -> None:
        T = self._T_world_primary(self._state.q_start, self._state.primary)
        self._start_gizmo.position = self._start_gizmo_center(T, self._state)
        self._start_gizmo.visible = True

    def _show_instance(self, record: DemonstrationRecord) -> None:
        """Put every control and drawing in line with the state (after a load)."""
        state = self._state
        task = record.demonstration.task
        assign(self._panel.demo, record.name)
        self._panel.primary.show(state.primary, task.primary)
        self._panel.passive.show(state.passive, task.passive)
        self._show_pose_sliders()
        set_pose(self._passive_gizmo, state.T_world_passive)
        self._draw_container("primary")
        self._draw_container("passive")
        prepared = self._service.prepared(record.id)
        self._draw_guiding("/guiding/demo", prepared.guiding.T_world_gripper, DEMO_RGB, 0.02)
        self._show_q(state.q_start)
        self._place_start_gizmo()
        self._show_frames()

    def _show_pose_sliders(self) -> None:
        x, y, yaw = self._state.passive_xy_yaw
        assign(self._panel.x, round(x, 4))
        assign(self._panel.y, round(y, 4))
        assign(self._panel.yaw, round(math.degrees(yaw), 1))

    def _draw_container(self, role: str) -> None:
        container: Container = getattr(self._state, role)
        sc = self.client.scene
        rgb = self._state.body_rgb  # red stays red while the replayed row collides
        if role == "primary":
            self._primary_mesh = draw_container(
                sc, "/primary/mesh", container, rgb.get("primary", PRIMARY_RGB)
            )
            # The container held by the second arm (the baseline's, when both are shown).
            self._ghost_mesh = draw_container(
                sc,
                "/ghost/mesh",
                container,
                rgb.get("second_primary", METHOD_RGB[SECOND]),
                SECOND_ARM_OPACITY + 0.2,
            )
        else:
            self._passive_mesh = draw_container(
                sc, "/passive/mesh", container, rgb.get("passive", PASSIVE_RGB)
            )

    def _draw_guiding(
        self, name: str, T: np.ndarray, rgb: tuple[int, int, int], length_m: float
    ) -> None:
        sc = self.client.scene
        old = self._guiding_nodes.pop(name, None)
        if old is not None:
            old.remove()
        if len(T) == 0:
            return
        self._guiding_nodes[name] = sc.add_batched_axes(
            name,
            batched_wxyzs=np.array([wxyz(t) for t in T]),
            batched_positions=T[:, :3, 3],
            axes_length=length_m,
            axes_radius=length_m * 0.06,
            visible=self._guiding_visible(name),
        )
        sc.add_point_cloud(
            f"{name}/origins",
            points=T[:, :3, 3],
            colors=rgb,
            point_size=length_m * 0.3,
            point_shape="circle",
        )
        if name == "/guiding/demo":
            sc.add_label(
                f"{name}/label", "demonstration's poses", position=tuple(T[0, :3, 3] + [0, 0, 0.04])
            )

    def _guiding_visible(self, name: str) -> bool:
        # The recorded poses stand where the demonstration's passive stood: once the passive
        # moves they are a second, stale cluster, so they are off unless asked for.
        if name == "/guiding/demo":
            return bool(self._panel.show_demo_guiding.value)
        return bool(self._panel.show_guiding.value)

    def _show_q(self, q: np.ndarray) -> None:
        self._robot.show(q)
        set_pose(self._primary_node, self._T_world_primary(q, self._state.primary))
        self._state = replace(self._state, q_shown=np.asarray(q, dtype=float).copy())

    def _show_frames(self) -> None:
        """C-frames and transferred guiding poses: of the plans, else a live preview."""
        state = self._state
        guiding: dict[str, np.ndarray] = {}
        if state.plans:
            main = state.driving_plan
            assert main is not None
            T_primary_cframe, T_world_cs = main.T_primary_cframe, main.T_world_passive_cframe
            guiding = {m: v.guiding_T_world_gripper for m, v in state.plans.items()}
        else:
            prepared = self._service.prepared(state.demonstration_id)
            instance = state.instance()
            moved = {
                m: transfer_guiding_poses(prepared, instance, Method(m), self._arm)
                for m in state.methods
            }
            # The C-frames of the instance (the baseline uses none; show the method's own).
            frames = moved.get("cframe") or transfer_guiding_poses(
                prepared, instance, Method.CFRAME, self._arm
            )
            T_primary_cframe = frames.T_primary_cframe
            T_world_cs = frames.T_world_passive_cframe
            guiding = {m: t.T_world_gripper for m, t in moved.items()}
        set_pose(self._primary_cframe, T_primary_cframe)
        set_pose(self._passive_cframe, invert(state.T_world_passive) @ T_world_cs)
        for method in ("cframe", "baseline"):
            T = guiding.get(method, np.zeros((0, 4, 4)))
            self._draw_guiding(f"/guiding/{method}", T, METHOD_RGB[method], 0.03)
        self._apply_visibility()
        self._update_legend()

    def _apply_visibility(self) -> None:
        show_frames = bool(self._panel.show_frames.value)
        self._primary_cframe.visible = show_frames
        self._passive_cframe.visible = show_frames
        for name, guiding in self._guiding_nodes.items():
            guiding.visible = self._guiding_visible(name)
        for path in self._path_nodes.values():
            path.visible = bool(self._panel.show_path.value)

    def _update_legend(self) -> None:
        self._panel.legend.content = legend_markdown(self._state.methods, self._map.shown)

    def _show_plans(self, views: Mapping[str, PlanView]) -> None:
        """Show ``views``: paths, verdict, plot, their C-frames, the robot at their start."""
        self._draw_plans(views)
        self._show_frames()

    def _second_arm_drawing(self) -> RobotDrawing:
        if self._second_arm is None:
            rec = self._demo_record.demonstration.recording
            self._second_arm = RobotDrawing(
                self.client,
                q_right=np.asarray(rec.q_right[0]),
                gripper_open=(float(rec.gripper_left[0]), float(rec.gripper_right[0])),
                root="/robot_second",
                rgba=_rgba(METHOD_RGB[SECOND], SECOND_ARM_OPACITY),
                left_arm_only=True,
            )
        return self._second_arm

    def _draw_plans(self, views: Mapping[str, PlanView]) -> None:
        """Draw paths, verdict and plot of ``views`` (empty: clear them)."""
        sc = self.client.scene
        for node in self._path_nodes.values():
            node.remove()
        self._path_nodes = {}
        self._state = replace(
            self._state, plans=dict(views), replay_step=0, playing=False, q_second=None
        )
        if not views:
            self._documents = []
        for method, view in views.items():
            p = view.T_world_gripper[:, :3, 3]
            if len(p) < 2:
                continue
            colors = np.tile(np.array(METHOD_RGB[method], dtype=np.uint8), (len(p) - 1, 2, 1))
            hits = [s - 1 for s in (*view.colliding_steps, *view.table_steps) if 1 <= s < len(p)]
            colors[hits] = COLLISION_RGB
            self._path_nodes[method] = sc.add_line_segments(
                f"/path/{method}",
                points=np.stack([p[:-1], p[1:]], axis=1),
                colors=colors,
                thickness=4.0,
                thickness_units="screen",
                visible=bool(self._panel.show_path.value),
            )
        self._panel.verdict.content = verdict_markdown(list(views.values()))
        self._plot = tilt_plot(views)
        self._playhead = 0 if views else None
        with self.client.atomic():
            # Series, scales and data in one update: the chart is rebuilt with its new y
            # range (see app.scene.plot).
            self._panel.plot.series = self._plot.series
            self._panel.plot.scales = self._plot.scales
            self._panel.plot.data = self._plot.with_playhead(0.0 if views else None)
        main = self._state.driving_plan
        second = views.get(SECOND)
        two_arms = second is not None and main is not None and main is not second
        self._ghost_node.visible = two_arms
        if two_arms:
            self._second_arm_drawing().root.visible = True
        elif self._second_arm is not None:
            self._second_arm.root.visible = False
        self._panel.step.max = max(1, main.steps - 1) if main is not None else 1
        self._panel.step.disabled = main is None
        assign(self._panel.step, 0)
        unsaved = bool(views) and any(v.plan_id is None for v in views.values())
        self._panel.save.disabled = not unsaved
        refused = {v.title: v.export_refusal for v in views.values() if v.export_refusal}
        self._panel.csv.disabled = len(refused) == len(views)
        self._panel.csv_note.content = "\n\n".join(
            f"⚠ No CSV for {title}: {reason}." for title, reason in refused.items()
        )
        self._replay_clock_s = 0.0
        self._nearest_label.visible = False
        if main is not None:
            self._show_step(0, force=True)
        else:
            self._paint_bodies(())

    def _planned_message(self, views: Mapping[str, PlanView]) -> str:
        parts = []
        for view in views.values():
            reasons = view.reasons()
            parts.append(
                f"{view.title}: passes every check"
                if not reasons
                else f"{view.title}: " + "; ".join(reasons)
            )
        text = (
            "Planned. " + ". ".join(parts) + ". Press **Play**, drag **Replay step** or **Save**."
        )
        failed = [v for v in views.values() if not v.passed]
        if failed:
            hint = self._point_to_nearest()
            text += " " + (hint or "Tick **Show feasibility map** to see where it works.")
        return text

    def _point_to_nearest(self) -> str | None:
        """Point from a failed plan to the nearest placement where every check passes."""
        state = self._state
        main = state.driving_plan
        if main is None or main.passed or state.map_method is None:
            return None
        if state.map_method not in state.plans or state.map_generation is None:
            return None
        x, y, _ = state.passive_xy_yaw
        cell = nearest_cell(state.map_cells, x, y, Outcome.PASSES)
        if cell is None:
            return None
        self._nearest_label.text = f"nearest placement that passes ({cell.x:.2f}, {cell.y:.2f})"
        self._nearest_label.position = (cell.x, cell.y, TABLE_Z_M + 0.03)
        self._nearest_label.visible = True
        return (
            f"Nearest placement where every check passes: x = {cell.x:.3f}, y = {cell.y:.3f} m "
            "(labelled on the map; click its cell to move there)."
        )

    def _paint_bodies(self, colliding: tuple[str, ...]) -> None:
        """Colour the bodies colliding now red (the others their own colour); state follows."""
        hit = set(colliding)
        rgb = {
            "primary": COLLISION_RGB if hit & {"passive", "table"} else PRIMARY_RGB,
            "passive": COLLISION_RGB if "passive" in hit else PASSIVE_RGB,
            "second_primary": COLLISION_RGB
            if hit & {"second_passive", "second_table"}
            else METHOD_RGB[SECOND],
            "table": COLLISION_RGB if hit & {"table", "second_table"} else (214, 190, 160),
        }
        if "second_passive" in hit:
            rgb["passive"] = COLLISION_RGB
        if self._state.body_rgb != rgb or self._state.colliding != colliding:
            self._primary_mesh.color = rgb["primary"]
            self._passive_mesh.color = rgb["passive"]
            self._ghost_mesh.color = rgb["second_primary"]
            self._table_hit.visible = rgb["table"] == COLLISION_RGB
            self._panel.badge.content = (
                '<span style="color:rgb(220, 38, 38)">**● colliding**</span>: '
                + ", ".join(_COLLISION_WORDS[c] for c in colliding)
                if colliding
                else ""
            )
        self._state = replace(self._state, body_rgb=rgb, colliding=colliding)

    def _show_step(self, step: int, force: bool = False, echo_slider: bool = True) -> None:
        """Robot(s), held container(s), colours and playhead at row ``step`` of the driving
        plan; nothing is sent when the row is the one shown (unless ``force``)."""
        state = self._state
        view = state.driving_plan
        if view is None or (step == state.replay_step and not force):
            return
        colliding = list(view.colliding_at(step))
        q_second = None
        with self.client.atomic():
            self._robot.show(view.q[step])
            set_pose(self._primary_node, view.T_world_primary(step))
            second = state.plans.get(SECOND)
            if second is not None and second is not view:
                j = second.step_at(float(view.time_s[step]))
                q_second = second.q[j].copy()
                self._second_arm_drawing().show(q_second)
                set_pose(self._ghost_node, second.T_world_primary(j))
                colliding += [f"second_{c}" for c in second.colliding_at(j)]
            if echo_slider:
                assign(self._panel.step, step)
            self._start_gizmo.visible = step == 0  # it marks the start, not the replayed pose
            progress = step / max(1, view.steps - 1)
            sample = TiltPlot.playhead_sample(progress)
            if sample != self._playhead:
                self._playhead = sample
                self._panel.plot.data = self._plot.with_playhead(progress)
            self._paint_bodies(tuple(colliding))
            if self._following:
                follow(self.client.camera, view.T_world_primary(step)[:3, 3])
        self._state = replace(
            self._state, replay_step=step, q_shown=view.q[step].copy(), q_second=q_second
        )

    def _replay_tick(self, dt_s: float) -> bool:
        """Advance the replay clock by ``dt_s`` [s] × speed; False when the replay is over."""
        view = self._state.driving_plan
        if self._gone():
            return False
        if not self._state.playing or view is None:
            return False
        self._replay_clock_s += dt_s * float(self._panel.speed.value)
        step = view.step_at(self._replay_clock_s)
        self._show_step(step)
        return step < view.steps - 1

    def _set_status(self, text: str) -> None:
        self._state = replace(self._state, status=text)
        self._panel.status.content = text


_COLLISION_WORDS = {
    "passive": "held container in the passive",
    "table": "held container in the table",
    "second_passive": f"{METHOD_TITLES[SECOND]}'s container in the passive",
    "second_table": f"{METHOD_TITLES[SECOND]}'s container in the table",
}
