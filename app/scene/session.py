"""One browser tab of the 3D scene: its state, its controls' callbacks, its drawing.

Each tab that connects gets a :class:`SceneSession` with its own Baxter, containers, gizmos
and panel (viser's per-client ``client.scene`` / ``client.gui``) and an immutable
:class:`~app.scene.state.ClientState` snapshot that is replaced on every change. Plans go
through the same :class:`~app.service.PlanningService` as the REST routes and are stored like
theirs.

Threading: viser runs callbacks in a thread pool, possibly out of order, so every callback
takes the session's lock; planning runs without it (and a result whose instance was edited
meanwhile is dropped); the replay is one daemon thread per tab (:mod:`app.scene.replay`).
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

from app.options import PlanningOptions
from app.scene.containers import (
    CUSTOM_CHOICE,
    DEMO_CHOICE,
    ContainerControls,
    draw_container,
)
from app.scene.handles import assign, set_pose, wxyz
from app.scene.ik import StartSolution, solve_start
from app.scene.page_query import read_page_query
from app.scene.panel import Panel
from app.scene.plan_view import PlanView
from app.scene.plot import tilt_plot
from app.scene.replay import Replay
from app.scene.robot import RobotDrawing
from app.scene.state import (
    LIP_CHOICES,
    METHOD_CHOICES,
    ClientState,
    clamp_to_workspace,
)
from app.scene.style import (
    COLLISION_RGB,
    DEMO_RGB,
    METHOD_RGB,
    PASSIVE_RGB,
    PRIMARY_RGB,
)
from app.scene.verdict import verdict_markdown
from app.service import DemonstrationRecord, PlanningService, ServiceError
from planner.cframes import LipRule
from planner.containers import Container
from planner.errors import PlannerError
from planner.presets import load_presets
from planner.robot import BaxterLeftArm
from planner.se3 import invert, yaw_of
from planner.transfer import Method, transfer_guiding_poses

__all__ = ["SceneSession"]

log = logging.getLogger(__name__)

AUTO_REPLAN_DELAY_S = 0.6
URL_QUERY_TIMEOUT_S = 5.0
GHOST_RGB = METHOD_RGB["baseline"]


class SceneSession:
    """The scene of one browser tab.

    Args:
        client: The tab.
        service: The planning service shared with the REST routes.
        open_plan_from_url: Open the plan named by the tab's ``?plan=<id>`` on start.
        connected: Whether the tab is still connected (the replay stops drawing as soon as it
            is not, before the disconnect callback closes the session).
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        service: PlanningService,
        open_plan_from_url: bool = True,
        connected: Callable[[], bool] = lambda: True,
    ) -> None:
        self.client = client
        self._service = service
        self._connected = connected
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

    def close(self) -> None:
        """Stop the replay and any pending replan; the tab is gone (idempotent)."""
        self._closed.set()
        with self._lock:
            if self._replan_timer is not None:
                self._replan_timer.cancel()
        self._replay.join()

    def plan(self) -> None:
        """Plan the current instance with the selected method(s) (blocking)."""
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
                options = PlanningOptions(lip_rule=LipRule(LIP_CHOICES[self._panel.lip.value]))
                if len(state.methods) == 2:
                    pair = self._service.compare(state.demonstration_id, instance, options)
                    records = [pair[m] for m in state.methods]
                else:
                    records = [
                        self._service.plan(
                            state.demonstration_id, instance, state.methods[0], options
                        )
                    ]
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
                views = {r.method: PlanView.from_record(r, self._arm) for r in records}
                self._show_plans(views)
                # Demonstrations uploaded through the API since the tab opened appear now.
                self._refresh_demo_choices(self._demo_record)
                self._set_status(
                    "Planned "
                    + ", ".join(f"{v.title} → plan {v.plan_id}" for v in views.values())
                    + ". Press **Play** or drag **Replay step**."
                )
        finally:
            with self._lock:
                self._planning = False
                self._panel.plan.disabled = False
                again = self._replan_pending and not self._closed.is_set()
            if again:
                self._schedule_replan()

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
            self._refresh_demo_choices(demo)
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

    def scrub(self, step: int) -> None:
        """Show row ``step`` of the driving plan."""
        with self._lock:
            view = self._state.driving_plan
            if view is None:
                return
            step = int(np.clip(step, 0, view.steps - 1))
            self._replay_clock_s = float(view.time_s[step])
            self._show_step(step)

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
        self._start_gizmo.on_update(self._wrap_drag(self._on_start_drag))
        self._passive_gizmo.on_update(self._wrap_drag(self._on_passive_drag))

    def _build_gui(self, demos: list[DemonstrationRecord]) -> None:
        self._demo_ids = {r.name: r.id for r in demos}
        self._panel = Panel(self.client.gui, [r.name for r in demos], self._presets)

        self._on(
            self._panel.demo, lambda: self._select_demo(self._demo_ids[self._panel.demo.value])
        )
        self._on(self._panel.method, self._on_method)
        self._panel.plan.on_click(lambda _: self._guarded(self.plan))
        self._panel.replay.on_click(
            lambda e: self._guarded(lambda: self._on_replay(e.target.value))
        )
        self._on(self._panel.step, lambda: self.scrub(int(self._panel.step.value)))
        self._panel.csv.on_click(lambda _: self._guarded(self._download_csv))
        self._panel.open.on_click(
            lambda _: self._guarded(lambda: self.open_plan(self._panel.plan_id.value))
        )
        self._panel.reset_start.on_click(lambda _: self._guarded(self._reset_start))
        for controls, role in ((self._panel.passive, "passive"), (self._panel.primary, "primary")):
            self._on(controls.preset, functools.partial(self._on_preset, controls, role))
            for slider in controls.sliders.values():
                self._on(slider, functools.partial(self._on_container_sliders, controls, role))
        for slider in (self._panel.x, self._panel.y, self._panel.yaw):
            self._on(slider, self._on_pose_sliders)
        for box in (self._panel.show_guiding, self._panel.show_frames, self._panel.show_path):
            self._on(box, self._apply_visibility)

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
        self.move_passive(
            x,
            y,
            yaw_of(vtf.SO3(np.asarray(gizmo.wxyz, dtype=float)).as_matrix()),
            dragging=not released,
        )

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

    def _download_csv(self) -> None:
        for view in self._state.plans.values():
            if view.export_refusal is not None:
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
        self._state = replace(self._state, passive_xy_yaw=(x, y, yaw))
        if not from_gizmo:
            set_pose(self._passive_gizmo, self._state.T_world_passive)
        self._show_pose_sliders()
        self._edited()

    def _edited(self, move_start_gizmo: bool = True) -> None:
        """The instance changed: drop the stale plans, preview the new transfer."""
        self._invalidate()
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

    def _refresh_demo_choices(self, current: DemonstrationRecord) -> None:
        demos = self._service.list_demonstrations()
        self._demo_ids = {r.name: r.id for r in demos}
        self._panel.demo.options = tuple(self._demo_ids)
        assign(self._panel.demo, current.name)

    # ------------------------------------------------------------------ drawing

    def _T_gripper_primary(self, primary: Container) -> np.ndarray:
        return self._demo_record.demonstration.task.grasp.T_gripper_base(primary)

    def _T_world_primary(self, q: np.ndarray, primary: Container) -> np.ndarray:
        return self._arm.fk(q) @ self._T_gripper_primary(primary)

    @staticmethod
    def _start_gizmo_center(T_world_primary: np.ndarray, state: ClientState) -> np.ndarray:
        """The start gizmo sits at the middle of the held container's axis."""
        return T_world_primary[:3, 3] + T_world_primary[:3, 2] * (state.primary.h / 2.0)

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
        if role == "primary":
            # The held primary, and its translucent twin that follows the baseline.
            draw_container(self.client.scene, "/primary/mesh", container, PRIMARY_RGB)
            draw_container(self.client.scene, "/ghost/mesh", container, GHOST_RGB, 0.45)
        else:
            draw_container(self.client.scene, "/passive/mesh", container, PASSIVE_RGB)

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
            visible=bool(self._panel.show_guiding.value),
        )
        sc.add_point_cloud(
            f"{name}/origins",
            points=T[:, :3, 3],
            colors=rgb,
            point_size=length_m * 0.3,
            point_shape="circle",
        )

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

    def _apply_visibility(self) -> None:
        show_frames = bool(self._panel.show_frames.value)
        self._primary_cframe.visible = show_frames
        self._passive_cframe.visible = show_frames
        for guiding in self._guiding_nodes.values():
            guiding.visible = bool(self._panel.show_guiding.value)
        for path in self._path_nodes.values():
            path.visible = bool(self._panel.show_path.value)

    def _show_plans(self, views: Mapping[str, PlanView]) -> None:
        """Show ``views``: paths, verdict, plot, their C-frames, the robot at their start."""
        self._draw_plans(views)
        self._show_frames()

    def _draw_plans(self, views: Mapping[str, PlanView]) -> None:
        """Draw paths, verdict and plot of ``views`` (empty: clear them)."""
        sc = self.client.scene
        for node in self._path_nodes.values():
            node.remove()
        self._path_nodes = {}
        self._state = replace(self._state, plans=dict(views), replay_step=0, playing=False)
        for method, view in views.items():
            p = view.T_world_gripper[:, :3, 3]
            if len(p) < 2:
                continue
            colors = np.tile(np.array(METHOD_RGB[method], dtype=np.uint8), (len(p) - 1, 2, 1))
            hits = [s - 1 for s in view.colliding_steps if 1 <= s < len(p)]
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
        with self.client.atomic():
            series, data = tilt_plot(views)
            self._panel.plot.series = series
            self._panel.plot.data = data
        main = self._state.driving_plan
        self._ghost_node.visible = (
            "baseline" in views and main is not None and main.method != "baseline"
        )
        self._panel.step.max = max(1, main.steps - 1) if main is not None else 1
        self._panel.step.disabled = main is None
        assign(self._panel.step, 0)
        refused = {v.title: v.export_refusal for v in views.values() if v.export_refusal}
        self._panel.csv.disabled = len(refused) == len(views)
        self._panel.csv_note.content = "\n\n".join(
            f"⚠ No CSV for {title}: {reason}." for title, reason in refused.items()
        )
        self._replay_clock_s = 0.0
        if main is not None:
            self._show_step(0)

    def _show_step(self, step: int) -> None:
        """Robot, held container and ghost at row ``step`` of the driving plan."""
        state = self._state
        view = state.driving_plan
        if view is None:
            return
        with self.client.atomic():
            self._robot.show(view.q[step])
            set_pose(self._primary_node, view.T_world_primary(step))
            ghost = state.plans.get("baseline")
            if ghost is not None and ghost is not view:
                j = ghost.step_at(float(view.time_s[step]))
                set_pose(self._ghost_node, ghost.T_world_primary(j))
            assign(self._panel.step, step)
            self._start_gizmo.visible = step == 0  # it marks the start, not the replayed pose
        self._state = replace(state, replay_step=step, q_shown=view.q[step].copy())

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
