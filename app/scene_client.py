"""One browser tab of the 3D scene: its state, its controls, its drawing and its replay.

Each tab that connects gets a :class:`SceneSession` with its own Baxter, containers, gizmos
and GUI (viser's per-client ``client.scene`` / ``client.gui``) and an immutable
:class:`ClientState` snapshot that is replaced on every change. Plans go through the same
:class:`~app.service.PlanningService` as the REST routes and are stored like theirs.

Threading: viser runs callbacks in a thread pool, possibly out of order, so every callback
takes the session's lock; planning runs without it (and a result whose instance was edited
meanwhile is dropped); the replay is one daemon thread per tab that ends when the replay
ends, is paused, or the tab closes.
"""

from __future__ import annotations

import functools
import json
import logging
import math
import threading
import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import viser
import viser.transforms as vtf
from viser import uplot
from viser._messages import RunJavascriptMessage

from app.options import PlanningOptions
from app.scene_ik import StartSolution, solve_start
from app.scene_plan import METHOD_TITLES, PlanView, verdict_markdown
from app.scene_robot import RobotDrawing
from app.service import (
    PASSIVE_WORKSPACE_X_M,
    PASSIVE_WORKSPACE_Y_M,
    DemonstrationRecord,
    PlanningService,
    ServiceError,
)
from planner.cframes import LipRule
from planner.containers import Container
from planner.errors import PlannerError
from planner.presets import Preset, load_presets
from planner.robot import TABLE_Z_M, BaxterLeftArm
from planner.se3 import invert, pose_from_xyz_yaw
from planner.transfer import Method, TaskInstance, transfer_guiding_poses

__all__ = [
    "METHOD_CHOICES",
    "ClientState",
    "SceneSession",
    "container_slider_bounds_cm",
]

log = logging.getLogger(__name__)

# Lip-rule picker label → planner.cframes.LipRule value.
LIP_CHOICES = {"As demonstrated": "demonstration", "Paper's rule": "paper"}
# Method picker label → methods planned (the first one drives the robot).
METHOD_CHOICES: Mapping[str, tuple[str, ...]] = {
    "C-frame": ("cframe",),
    "Baseline": ("baseline",),
    "Both side by side": ("cframe", "baseline"),
}
DEMO_CHOICE = "Demonstration's"
CUSTOM_CHOICE = "Custom"

REPLAY_HZ = 20.0
AUTO_REPLAN_DELAY_S = 0.6
URL_QUERY_TIMEOUT_S = 5.0

PRIMARY_RGB = (242, 169, 59)
PASSIVE_RGB = (96, 165, 250)
METHOD_RGB: Mapping[str, tuple[int, int, int]] = {
    "cframe": (37, 99, 235),
    "baseline": (234, 88, 12),
}
GHOST_RGB = METHOD_RGB["baseline"]
DEMO_RGB = (120, 120, 120)
COLLISION_RGB = (220, 38, 38)
THRESHOLD_RGB = (120, 120, 120)


def _rgb_css(rgb: tuple[int, int, int]) -> str:
    return f"rgb({rgb[0]}, {rgb[1]}, {rgb[2]})"


# ------------------------------------------------------------------------------- state


@dataclass(frozen=True)
class ClientState:
    """What one tab shows, replaced as a whole on every change (safe to read from any thread).

    Attributes:
        client_id: viser's id of the tab.
        demonstration_id: Demonstration transferred from.
        method: ``"cframe"``, ``"baseline"`` or ``"both"``.
        primary: Held container [m].
        passive: Receiving container [m].
        passive_xy_yaw: Passive base on the table: x, y [m], yaw [rad].
        q_start: Start configuration of the next plan (7,) [rad].
        q_shown: Left-arm joints the drawn robot has now (7,) [rad].
        plans: Last plan of each planned method, by method.
        replay_step: Row of the driving plan shown.
        playing: Replay running.
        status: Last message shown to the user.
    """

    client_id: int
    demonstration_id: int
    method: str
    primary: Container
    passive: Container
    passive_xy_yaw: tuple[float, float, float]
    q_start: np.ndarray
    q_shown: np.ndarray
    plans: Mapping[str, PlanView] = field(default_factory=dict)
    replay_step: int = 0
    playing: bool = False
    status: str = ""

    @property
    def methods(self) -> tuple[str, ...]:
        return ("cframe", "baseline") if self.method == "both" else (self.method,)

    @property
    def driving_plan(self) -> PlanView | None:
        """The plan the robot replays (C-frame when both are shown)."""
        for method in self.methods:
            if method in self.plans:
                return self.plans[method]
        return None

    @property
    def T_world_passive(self) -> np.ndarray:
        x, y, yaw = self.passive_xy_yaw
        return pose_from_xyz_yaw(x, y, TABLE_Z_M, yaw)

    def instance(self) -> TaskInstance:
        x, y, yaw = self.passive_xy_yaw
        return TaskInstance.on_table(self.primary, self.passive, x, y, yaw, q_start=self.q_start)


def container_slider_bounds_cm(
    presets: Mapping[str, Preset], role: str
) -> dict[str, tuple[float, float]]:
    """Slider ranges [cm] (n unitless) that hold every preset usable in ``role``.

    From half the smallest to 1.25× the largest preset value, on a 0.5 cm grid.
    """
    fitting = [p.container for p in presets.values() if p.role in (role, "either")]
    bounds: dict[str, tuple[float, float]] = {}
    for key in ("a", "b", "h"):
        values = [getattr(c, key) * 100.0 for c in fitting]
        lo = max(1.0, math.floor(min(values) * 0.5 * 2.0) / 2.0)
        hi = math.ceil(max(values) * 1.25 * 2.0) / 2.0
        bounds[key] = (lo, hi)
    bounds["n"] = (0.5, max(10.0, *(c.n for c in fitting)))
    return bounds


def _assign(handle: Any, value: object) -> None:
    """``handle.value = value`` (viser 1.1.1's ``value`` setter is invisible to mypy)."""
    handle.value = value


def _wxyz(T: np.ndarray) -> np.ndarray:
    return vtf.SO3.from_matrix(T[:3, :3]).wxyz


def _set_pose(node: Any, T: np.ndarray) -> None:
    node.wxyz = _wxyz(T)
    node.position = T[:3, 3]


def _yaw(wxyz: np.ndarray) -> float:
    R = vtf.SO3(np.asarray(wxyz, dtype=float)).as_matrix()
    return math.atan2(R[1, 0], R[0, 0])


def _clamp_to_workspace(x: float, y: float) -> tuple[float, float]:
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    return float(np.clip(x, x0, x1)), float(np.clip(y, y0, y1))


def read_page_query(client: viser.ClientHandle, key: str, timeout_s: float) -> str | None:
    """Value of ``?key=`` in the tab's own URL, or ``None``.

    viser does not pass the page URL to the server (its websocket URL drops the query), so a
    one-line script copies the value into the tab's localStorage under a key unique to this
    connection, which the server then reads through viser's localStorage API. Relies on
    viser 1.1.1 internals (the RunJavascript message and the ``viser-user:`` key prefix).
    """
    token = f"motion-transfer-query-{uuid.uuid4().hex}"
    script = (
        "try { localStorage.setItem("
        f"{json.dumps('viser-user:' + token)}, "
        f"new URLSearchParams(window.location.search).get({json.dumps(key)}) ?? ''"
        "); } catch (e) {}"
    )
    client._websock_connection.queue_message(RunJavascriptMessage(source=script))
    try:
        value = client.local_storage.get_item(token, timeout=timeout_s)
    except (RuntimeError, TimeoutError):
        return None
    client.local_storage.remove_item(token)
    return value or None


# ------------------------------------------------------------------------------- controls


class _ContainerControls:
    """Preset picker and a, b, n, h sliders of one container."""

    def __init__(
        self,
        gui: viser.GuiApi,
        title: str,
        role: str,
        presets: Mapping[str, Preset],
    ) -> None:
        self.title = title
        self.presets = {p.display_name: p.container for p in presets.values()}
        bounds = container_slider_bounds_cm(presets, role)
        self.preset = gui.add_dropdown(
            f"{title} preset",
            options=(DEMO_CHOICE, *sorted(self.presets), CUSTOM_CHOICE),
            initial_value=DEMO_CHOICE,
        )
        self.sliders: dict[str, viser.GuiSliderHandle[float]] = {}
        for key in ("a", "b", "n", "h"):
            lo, hi = bounds[key]
            label = f"{title} n" if key == "n" else f"{title} {key} [cm]"
            self.sliders[key] = gui.add_slider(
                label, min=lo, max=hi, step=0.1, initial_value=lo, hint=_HINTS[key]
            )
        self.wall_m = 0.003

    def read(self) -> Container:
        """The container the sliders describe [m] (raises ``ContainerError``)."""
        v = {k: float(s.value) for k, s in self.sliders.items()}
        return Container(
            a=v["a"] / 100.0, b=v["b"] / 100.0, n=v["n"], h=v["h"] / 100.0, wall_m=self.wall_m
        )

    def show(self, container: Container, demo: Container) -> None:
        """Set the sliders (and the picker) to ``container`` without triggering edits."""
        values = {
            "a": container.a * 100,
            "b": container.b * 100,
            "n": container.n,
            "h": container.h * 100,
        }
        for key, value in values.items():
            slider = self.sliders[key]
            # A plan made through the API may hold a container beyond the presets' range.
            if value < slider.min:
                slider.min = math.floor(value * 10.0) / 10.0
            if value > slider.max:
                slider.max = math.ceil(value * 10.0) / 10.0
            _assign(slider, round(value, 2))
        self.wall_m = container.wall_m
        _assign(self.preset, self.choice_for(container, demo))

    def choice_for(self, container: Container, demo: Container) -> str:
        if container == demo:
            return DEMO_CHOICE
        for name, preset in self.presets.items():
            if preset == container:
                return name
        return CUSTOM_CHOICE


_HINTS = {
    "a": "half-width along the container's x axis",
    "b": "half-width along the container's y axis",
    "n": "super-ellipse exponent: 2 ellipse, large box-like, below 1 star-like",
    "h": "height of the rim above the base",
}


# ------------------------------------------------------------------------------- session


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
        self._replay_thread: threading.Thread | None = None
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
        thread = self._replay_thread
        return thread is not None and thread.is_alive()

    def close(self) -> None:
        """Stop the replay and any pending replan; the tab is gone (idempotent)."""
        self._closed.set()
        with self._lock:
            if self._replan_timer is not None:
                self._replan_timer.cancel()
            thread = self._replay_thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)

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
            self._gui_plan.disabled = True
            self._set_status("Planning…")
        try:
            try:
                instance = state.instance()
                options = PlanningOptions(lip_rule=LipRule(LIP_CHOICES[self._gui_lip.value]))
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
                self._gui_plan.disabled = False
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
                passive_xy_yaw=(float(T[0, 3]), float(T[1, 3]), math.atan2(T[1, 0], T[0, 0])),
                q_start=view.q[0].copy(),
            )
            _assign(
                self._gui_method,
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
            if self._replay_thread is None:  # the thread clears this, under the lock, as it ends
                self._replay_thread = threading.Thread(
                    target=self._replay_loop,
                    name=f"scene-replay-{self.client.client_id}",
                    daemon=True,
                )
                self._replay_thread.start()

    def pause(self) -> None:
        with self._lock:
            self._state = replace(self._state, playing=False)

    def move_passive(self, x: float, y: float, yaw: float, dragging: bool = False) -> None:
        """Stand the passive at (x, y) [m] turned by ``yaw`` [rad], kept inside the workspace.

        While ``dragging`` the gizmo (the user's hand) is not moved back by the server.
        """
        with self._lock:
            cx, cy = _clamp_to_workspace(x, y)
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
        x, y = _clamp_to_workspace(float(T[0, 3]), float(T[1, 3]))
        q = np.asarray(prepared.q_start, dtype=float).copy()
        return ClientState(
            client_id=self.client.client_id,
            demonstration_id=record.id,
            method=method,
            primary=demo.task.primary,
            passive=demo.task.passive,
            passive_xy_yaw=(x, y, math.atan2(T[1, 0], T[0, 0])),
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
        gui = self.client.gui
        self._demo_ids = {r.name: r.id for r in demos}
        with gui.add_folder("Task"):
            self._gui_demo = gui.add_dropdown(
                "Demonstration", options=tuple(self._demo_ids), initial_value=demos[0].name
            )
            self._gui_method = gui.add_dropdown(
                "Method", options=tuple(METHOD_CHOICES), initial_value="C-frame"
            )
            self._gui_lip = gui.add_dropdown(
                "Lip rule",
                options=tuple(LIP_CHOICES),
                initial_value=next(iter(LIP_CHOICES)),
                hint="where the new primary pours from: placed like the demonstrated lip "
                "(least turn of the grasp), or the paper's rule (the rim point towards the "
                "passive)",
            )
            self._gui_plan = gui.add_button("Plan", color="green", hint="transfer and plan")
            self._gui_auto = gui.add_checkbox("Auto-replan", initial_value=False)
            self._gui_status = gui.add_markdown("")
        with gui.add_folder("Verdict"):
            self._gui_verdict = gui.add_markdown(verdict_markdown([]))
            series, data = self._plot_args({})
            self._gui_plot = gui.add_uplot(
                data,
                series,
                aspect=1.6,
                title="Tilt of the primary over the path",
                scales={"x": uplot.Scale(time=False)},
                axes=(uplot.Axis(label="path [%]"), uplot.Axis(label="tilt [°]")),
                legend=uplot.Legend(show=True, live=False),
            )
        with gui.add_folder("Replay"):
            self._gui_replay = gui.add_button_group("Replay", ("Play", "Pause", "Restart"))
            self._gui_step = gui.add_slider(
                "Replay step", min=0, max=1, step=1, initial_value=0, disabled=True
            )
            self._gui_speed = gui.add_slider(
                "Speed [×]", min=0.25, max=4.0, step=0.25, initial_value=1.0
            )
            self._gui_csv = gui.add_button("Download plan CSV", disabled=True)
            self._gui_csv_note = gui.add_markdown("")
        with gui.add_folder("Passive container (on the table)"):
            self._gui_passive = _ContainerControls(gui, "Passive", "passive", self._presets)
            (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
            self._gui_x = gui.add_slider(
                "Passive x [m]", min=x0, max=x1, step=0.005, initial_value=x0
            )
            self._gui_y = gui.add_slider(
                "Passive y [m]", min=y0, max=y1, step=0.005, initial_value=y0
            )
            self._gui_yaw = gui.add_slider(
                "Passive yaw [°]", min=-180.0, max=180.0, step=1.0, initial_value=0.0
            )
        with gui.add_folder("Primary container (held)"):
            self._gui_primary = _ContainerControls(gui, "Primary", "primary", self._presets)
            self._gui_reset_start = gui.add_button(
                "Reset start pose", hint="back to the demonstration's first configuration"
            )
        with gui.add_folder("Open a plan", expand_by_default=False):
            self._gui_plan_id = gui.add_text("Plan id", initial_value="")
            self._gui_open = gui.add_button("Open plan")
        with gui.add_folder("Show", expand_by_default=False):
            self._gui_show_guiding = gui.add_checkbox("Guiding poses", initial_value=True)
            self._gui_show_frames = gui.add_checkbox("C-frames", initial_value=True)
            self._gui_show_path = gui.add_checkbox("Tool path", initial_value=True)

        self._on(self._gui_demo, lambda: self._select_demo(self._demo_ids[self._gui_demo.value]))
        self._on(self._gui_method, self._on_method)
        self._gui_plan.on_click(lambda _: self._guarded(self.plan))
        self._gui_replay.on_click(lambda e: self._guarded(lambda: self._on_replay(e.target.value)))
        self._on(self._gui_step, lambda: self.scrub(int(self._gui_step.value)))
        self._gui_csv.on_click(lambda _: self._guarded(self._download_csv))
        self._gui_open.on_click(
            lambda _: self._guarded(lambda: self.open_plan(self._gui_plan_id.value))
        )
        self._gui_reset_start.on_click(lambda _: self._guarded(self._reset_start))
        for controls, role in ((self._gui_passive, "passive"), (self._gui_primary, "primary")):
            self._on(controls.preset, functools.partial(self._on_preset, controls, role))
            for slider in controls.sliders.values():
                self._on(slider, functools.partial(self._on_container_sliders, controls, role))
        for slider in (self._gui_x, self._gui_y, self._gui_yaw):
            self._on(slider, self._on_pose_sliders)
        for box in (self._gui_show_guiding, self._gui_show_frames, self._gui_show_path):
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
        methods = METHOD_CHOICES[self._gui_method.value]
        method = "both" if len(methods) == 2 else methods[0]
        if method == self._state.method:
            return
        self._state = replace(self._state, method=method)
        self._edited()

    def _on_preset(self, controls: _ContainerControls, role: str) -> None:
        choice = controls.preset.value
        demo_task = self._demo_record.demonstration.task
        demo_container = demo_task.primary if role == "primary" else demo_task.passive
        if choice == CUSTOM_CHOICE:
            return
        container = demo_container if choice == DEMO_CHOICE else controls.presets[choice]
        controls.show(container, demo_container)
        self._set_container(role, container)

    def _on_container_sliders(self, controls: _ContainerControls, role: str) -> None:
        container = controls.read()
        demo_task = self._demo_record.demonstration.task
        demo_container = demo_task.primary if role == "primary" else demo_task.passive
        _assign(controls.preset, controls.choice_for(container, demo_container))
        self._set_container(role, container)

    def _on_pose_sliders(self) -> None:
        yaw = math.radians(self._gui_yaw.value)
        self.move_passive(float(self._gui_x.value), float(self._gui_y.value), yaw)

    def _on_passive_drag(self, gizmo: viser.TransformControlsHandle, released: bool) -> None:
        x, y, _ = (float(v) for v in gizmo.position)
        self.move_passive(x, y, _yaw(gizmo.wxyz), dragging=not released)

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
        if self._gui_auto.value:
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
            _set_pose(self._passive_gizmo, self._state.T_world_passive)
        self._show_pose_sliders()
        self._edited()

    def _edited(self, move_start_gizmo: bool = True) -> None:
        """The instance changed: drop the stale plans, preview the new transfer."""
        self._invalidate()
        self._show_q(self._state.q_start)
        if move_start_gizmo:
            self._place_start_gizmo()
        self._show_frames()
        if self._gui_auto.value:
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
        self._gui_demo.options = tuple(self._demo_ids)
        _assign(self._gui_demo, current.name)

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
        _assign(self._gui_demo, record.name)
        self._gui_primary.show(state.primary, task.primary)
        self._gui_passive.show(state.passive, task.passive)
        self._show_pose_sliders()
        _set_pose(self._passive_gizmo, state.T_world_passive)
        self._draw_container("primary")
        self._draw_container("passive")
        prepared = self._service.prepared(record.id)
        self._draw_guiding("/guiding/demo", prepared.guiding.T_world_gripper, DEMO_RGB, 0.02)
        self._show_q(state.q_start)
        self._place_start_gizmo()
        self._show_frames()

    def _show_pose_sliders(self) -> None:
        x, y, yaw = self._state.passive_xy_yaw
        _assign(self._gui_x, round(x, 4))
        _assign(self._gui_y, round(y, 4))
        _assign(self._gui_yaw, round(math.degrees(yaw), 1))

    def _draw_container(self, role: str) -> None:
        container: Container = getattr(self._state, role)
        mesh = container.cup_mesh()  # the very mesh the collision check uses
        if role == "primary":
            # The held primary, and its translucent twin that follows the baseline.
            drawings = [("/primary/mesh", PRIMARY_RGB, None), ("/ghost/mesh", GHOST_RGB, 0.45)]
        else:
            drawings = [("/passive/mesh", PASSIVE_RGB, None)]
        for name, rgb, opacity in drawings:
            self.client.scene.add_mesh_simple(
                name, mesh.vertices, mesh.faces, color=rgb, opacity=opacity, side="double"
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
            batched_wxyzs=np.array([_wxyz(t) for t in T]),
            batched_positions=T[:, :3, 3],
            axes_length=length_m,
            axes_radius=length_m * 0.06,
            visible=bool(self._gui_show_guiding.value),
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
        _set_pose(self._primary_node, self._T_world_primary(q, self._state.primary))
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
        _set_pose(self._primary_cframe, T_primary_cframe)
        _set_pose(self._passive_cframe, invert(state.T_world_passive) @ T_world_cs)
        for method in ("cframe", "baseline"):
            T = guiding.get(method, np.zeros((0, 4, 4)))
            self._draw_guiding(f"/guiding/{method}", T, METHOD_RGB[method], 0.03)
        self._apply_visibility()

    def _apply_visibility(self) -> None:
        show_frames = bool(self._gui_show_frames.value)
        self._primary_cframe.visible = show_frames
        self._passive_cframe.visible = show_frames
        for guiding in self._guiding_nodes.values():
            guiding.visible = bool(self._gui_show_guiding.value)
        for path in self._path_nodes.values():
            path.visible = bool(self._gui_show_path.value)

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
                visible=bool(self._gui_show_path.value),
            )
        self._gui_verdict.content = verdict_markdown(list(views.values()))
        with self.client.atomic():
            series, data = self._plot_args(views)
            self._gui_plot.series = series
            self._gui_plot.data = data
        main = self._state.driving_plan
        self._ghost_node.visible = (
            "baseline" in views and main is not None and main.method != "baseline"
        )
        self._gui_step.max = max(1, main.steps - 1) if main is not None else 1
        self._gui_step.disabled = main is None
        _assign(self._gui_step, 0)
        refused = {v.title: v.export_refusal for v in views.values() if v.export_refusal}
        self._gui_csv.disabled = len(refused) == len(views)
        self._gui_csv_note.content = "\n\n".join(
            f"⚠ No CSV for {title}: {reason}." for title, reason in refused.items()
        )
        self._replay_clock_s = 0.0
        if main is not None:
            self._show_step(0)

    @staticmethod
    def _plot_args(
        views: Mapping[str, PlanView],
    ) -> tuple[tuple[uplot.Series, ...], tuple[np.ndarray, ...]]:
        """Tilt of the primary over path progress [%], one line per plan, and the threshold."""
        x = np.linspace(0.0, 100.0, 301)
        series: list[uplot.Series] = [uplot.Series(label="path")]
        data: list[np.ndarray] = [x]
        threshold = 40.0
        for method in ("cframe", "baseline"):
            view = views.get(method)
            if view is not None:
                progress = np.linspace(0.0, 100.0, view.steps)
                data.append(np.interp(x, progress, view.tilt_deg))
                threshold = float(view.report["tilt_threshold_deg"])
            else:
                data.append(np.zeros_like(x))
            series.append(
                uplot.Series(
                    label=f"{METHOD_TITLES[method]} tilt [°]",
                    stroke=_rgb_css(METHOD_RGB[method]),
                    width=2,
                    show=view is not None,
                )
            )
        series.append(
            uplot.Series(
                label="pour threshold", stroke=_rgb_css(THRESHOLD_RGB), width=1, dash=(4.0, 4.0)
            )
        )
        data.append(np.full_like(x, threshold))
        return tuple(series), tuple(data)

    def _show_step(self, step: int) -> None:
        """Robot, held container and ghost at row ``step`` of the driving plan."""
        state = self._state
        view = state.driving_plan
        if view is None:
            return
        with self.client.atomic():
            self._robot.show(view.q[step])
            _set_pose(self._primary_node, view.T_world_primary(step))
            ghost = state.plans.get("baseline")
            if ghost is not None and ghost is not view:
                j = ghost.step_at(float(view.time_s[step]))
                _set_pose(self._ghost_node, ghost.T_world_primary(j))
            _assign(self._gui_step, step)
            self._start_gizmo.visible = step == 0  # it marks the start, not the replayed pose
        self._state = replace(state, replay_step=step, q_shown=view.q[step].copy())

    def _replay_loop(self) -> None:
        last = time.monotonic()
        running = True
        while running:
            self._closed.wait(1.0 / REPLAY_HZ)
            with self._lock:
                now = time.monotonic()
                try:
                    running = self._replay_tick(now - last)
                except Exception:
                    if not self._closed.is_set():
                        log.exception("replay failed (client %s)", self.client.client_id)
                    running = False
                last = now
                if not running:
                    self._replay_thread = None
                    self._state = replace(self._state, playing=False)

    def _replay_tick(self, dt_s: float) -> bool:
        """Advance the replay clock by ``dt_s`` [s] × speed; False when the replay is over."""
        view = self._state.driving_plan
        if self._gone():
            return False
        if not self._state.playing or view is None:
            return False
        self._replay_clock_s += dt_s * float(self._gui_speed.value)
        step = view.step_at(self._replay_clock_s)
        self._show_step(step)
        return step < view.steps - 1

    def _set_status(self, text: str) -> None:
        self._state = replace(self._state, status=text)
        self._gui_status.content = text
