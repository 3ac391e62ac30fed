"""What one tab shows, as one immutable snapshot (:class:`ClientState`), and the pickers'
choices."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from app.scene.plan_view import PlanView
from planner.containers import Container
from planner.feasibility import Cell
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M
from planner.se3 import pose_from_xyz_yaw
from planner.tools import Tool
from planner.transfer import PreparedDemonstration, TaskInstance

__all__ = [
    "LIP_CHOICES",
    "METHOD_CHOICES",
    "ClientState",
    "clamp_to_workspace",
    "task_and_tool",
]

# Lip-rule picker label → planner.cframes.LipRule value.
LIP_CHOICES = {"As demonstrated": "demonstration", "Paper's rule": "paper"}
# Method picker label → methods planned (the first one drives the robot).
METHOD_CHOICES: Mapping[str, tuple[str, ...]] = {
    "C-frame": ("cframe",),
    "Baseline": ("baseline",),
    "Both side by side": ("cframe", "baseline"),
}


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
        q_second: Joints of the second arm (the baseline's, when both are shown) (7,) [rad].
        colliding: What collides at the replayed row: ``"passive"``, ``"table"`` (the held
            primary in them), ``"second_passive"``, ``"second_table"`` (the second arm's).
        body_rgb: Colour each body is drawn in now: ``"primary"``, ``"passive"``,
            ``"second_primary"``, ``"table"`` (red while colliding).
        map_cells: Feasibility-map cells planned so far.
        map_total: Cells of the map being shown (0: no map).
        map_done: The map is complete (or was cancelled).
        map_method: Method of the map.
        map_generation: Edit count of the task the map was made for.
        task: The demonstration's task kind (``"pour"`` or ``"scoop"``).
        tool: A scoop's held tool (the demonstration's, declared or estimated); ``None`` for
            pours (the held object is then ``primary``).
        library: Plan from every stored recording of the task's kind ("any recording"),
            not from ``demonstration_id`` alone (which still sets the task shown).
        coverage_shown: A library coverage map is on the table.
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
    q_second: np.ndarray | None = None
    colliding: tuple[str, ...] = ()
    body_rgb: Mapping[str, tuple[int, int, int]] = field(default_factory=dict)
    map_cells: tuple[Cell, ...] = ()
    map_total: int = 0
    map_done: bool = False
    map_method: str | None = None
    map_generation: int | None = None
    task: str = "pour"
    tool: Tool | None = None
    library: bool = False
    coverage_shown: bool = False

    @property
    def held(self) -> Container | Tool:
        """What the gripper holds: the scoop's tool, else the primary container."""
        return self.tool if self.tool is not None else self.primary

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


def clamp_to_workspace(x: float, y: float) -> tuple[float, float]:
    """(x, y) [m] moved to the nearest point of the passive's workspace."""
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    return float(np.clip(x, x0, x1)), float(np.clip(y, y0, y1))


def task_and_tool(prepared: PreparedDemonstration) -> tuple[str, Tool | None]:
    """The demonstration's task kind and, for a scoop, its tool (``ClientState.task``,
    ``ClientState.tool``)."""
    return prepared.kind.value, prepared.tool
