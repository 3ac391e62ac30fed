"""The passive folder: the receiving container's shape, and where it stands on the table
(x, y, yaw sliders and the gizmo, kept inside the workspace)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import viser
import viser.transforms as vtf

from app.scene.controllers.containers import bind_container
from app.scene.handles import assign, set_pose
from app.scene.panel import PassiveFolder
from app.scene.state import ClientState, clamp_to_workspace
from app.scene.tab import Tab
from planner.se3 import yaw_of

__all__ = ["PassiveController", "bind"]


class PassiveController:
    def __init__(self, folder: PassiveFolder, tab: Tab) -> None:
        self._folder = folder
        self._tab = tab

    def move(self, x: float, y: float, yaw: float, dragging: bool = False) -> None:
        """Stand the passive at (x, y) [m] turned by ``yaw`` [rad], kept inside the workspace.

        While ``dragging`` the gizmo (the user's hand) is not moved back by the server.
        """
        with self._tab.lock:
            cx, cy = clamp_to_workspace(x, y)
            self._set_pose(cx, cy, yaw, from_gizmo=dragging)
            if (cx, cy) != (x, y):
                self._tab.set_status("The passive stays inside the table workspace.")

    def show(self, state: ClientState) -> None:
        """Controls and gizmo as ``state`` says (after a load), without triggering edits."""
        task = self._tab.demo_record.demonstration.task
        self._folder.container.show(state.passive, task.passive)
        self._show_pose_sliders()
        set_pose(self._tab.drawing.passive_gizmo, state.T_world_passive)

    def _set_pose(self, x: float, y: float, yaw: float, from_gizmo: bool = False) -> None:
        tab = self._tab
        yaw = math.remainder(yaw, 2.0 * math.pi)
        turned = not math.isclose(yaw, tab.state.passive_xy_yaw[2], abs_tol=1e-6)
        tab.state = replace(tab.state, passive_xy_yaw=(x, y, yaw))
        if not from_gizmo:
            set_pose(tab.drawing.passive_gizmo, tab.state.T_world_passive)
        self._show_pose_sliders()
        tab.edited(keep_map=not turned)  # the map's cells all have the passive's old yaw

    def _show_pose_sliders(self) -> None:
        x, y, yaw = self._tab.state.passive_xy_yaw
        assign(self._folder.x, round(x, 4))
        assign(self._folder.y, round(y, 4))
        assign(self._folder.yaw, round(math.degrees(yaw), 1))

    def _on_sliders(self) -> None:
        f = self._folder
        self.move(float(f.x.value), float(f.y.value), math.radians(f.yaw.value))

    def _on_drag(self, gizmo: viser.TransformControlsHandle, released: bool) -> None:
        x, y, _ = (float(v) for v in gizmo.position)
        R = vtf.SO3(np.asarray(gizmo.wxyz, dtype=float)).as_matrix()
        self.move(x, y, yaw_of(R), dragging=not released)


def bind(folder: PassiveFolder, tab: Tab) -> PassiveController:
    controller = PassiveController(folder, tab)
    bind_container(folder.container, "passive", tab)
    for slider in (folder.x, folder.y, folder.yaw):
        tab.on(slider, controller._on_sliders)
    tab.on_drag(tab.drawing.passive_gizmo, controller._on_drag)
    return controller
