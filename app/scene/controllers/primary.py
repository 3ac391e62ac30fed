"""The primary folder: the held container's shape, and the start pose (the start gizmo
moves the held container's centre; the arm follows by IK)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import viser

from app.scene.controllers.containers import bind_container
from app.scene.held import held_centre
from app.scene.ik import StartSolution, solve_start
from app.scene.panel import PrimaryFolder
from app.scene.state import ClientState
from app.scene.tab import Tab
from planner.se3 import invert

__all__ = ["PrimaryController", "bind"]


class PrimaryController:
    def __init__(self, folder: PrimaryFolder, tab: Tab) -> None:
        self._folder = folder
        self._tab = tab

    def move_start(self, center: np.ndarray, dragging: bool = False) -> StartSolution:
        """Move the held primary's centre to ``center`` (3,) [m]; the arm follows by IK.

        An unreachable start (outside the joint limits or the arm's reach) keeps the last
        reachable one and says so; the returned solution tells which happened.
        """
        tab = self._tab
        with tab.lock:
            state = tab.state
            T_primary = tab.T_world_primary(state.q_start)
            T_goal = T_primary.copy()
            T_goal[:3, 3] += np.asarray(center, dtype=float) - held_centre(T_primary, state.held)
            T_gripper_goal = T_goal @ invert(tab.T_gripper_primary())
            solution = solve_start(tab.arm, state.q_start, T_gripper_goal)
            if solution.reached:
                tab.state = replace(tab.state, q_start=solution.q)
                tab.edited(move_start_gizmo=not dragging)
            else:
                tab.set_status(
                    f"⚠ That start is out of reach ({solution.position_error_m * 1000:.0f} mm "
                    "off within the joint limits): keeping the last reachable one."
                )
                if not dragging:
                    self.place_start_gizmo()
            return solution

    def place_start_gizmo(self) -> None:
        """The start gizmo at the held container's centre in the start configuration."""
        state = self._tab.state
        gizmo = self._tab.drawing.start_gizmo
        gizmo.position = held_centre(self._tab.T_world_primary(state.q_start), state.held)
        gizmo.visible = True

    def show(self, state: ClientState) -> None:
        """The container controls as ``state`` says (after a load), without triggering edits."""
        task = self._tab.demo_record.demonstration.task
        self._folder.container.show(state.primary, task.primary)
        tool = state.tool
        self._folder.held_note.content = (
            ""
            if tool is None
            else f"A scoop: the gripper holds its tool, {tool.describe()}. The container "
            "below is not held."
        )

    def _reset_start(self) -> None:
        tab = self._tab
        with tab.lock:
            prepared = tab.service.prepared(tab.state.demonstration_id)
            tab.state = replace(tab.state, q_start=np.asarray(prepared.q_start).copy())
            tab.edited(move_start_gizmo=True)

    def _on_drag(self, gizmo: viser.TransformControlsHandle, released: bool) -> None:
        self.move_start(np.asarray(gizmo.position, dtype=float), dragging=not released)


def bind(folder: PrimaryFolder, tab: Tab) -> PrimaryController:
    controller = PrimaryController(folder, tab)
    bind_container(folder.container, "primary", tab)
    folder.reset_start.on_click(lambda _: tab.guarded(controller._reset_start))
    tab.on_drag(tab.drawing.start_gizmo, controller._on_drag)
    return controller
