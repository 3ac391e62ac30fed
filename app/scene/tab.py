"""What a panel's controller may use of its tab: :class:`Tab`, met by
:class:`~app.scene.session.SceneSession`.

A controller (:mod:`app.scene.controllers`) binds the widgets of one panel folder and asks
the tab for what spans folders: the state, the lock, the status line, and the steps every
edit goes through (:meth:`Tab.edited`, :meth:`Tab.show_plans`, ...). It is a protocol so that
the controllers never import the session that builds them.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np
import viser

from app.options import PlanningOptions
from app.scene.drawing import TabDrawing
from app.scene.plan_view import PlanView
from app.scene.state import ClientState
from app.service import DemonstrationRecord, PlanningService
from planner.robot import BaxterLeftArm

__all__ = ["Tab"]


class Tab(Protocol):
    """One browser tab, as its controllers see it.

    Attributes:
        client: The tab.
        service: The planning service shared with the REST routes.
        arm: The left arm's kinematics (not thread-safe: use under ``lock`` only).
        lock: Held by every callback (viser runs them in a thread pool).
        closed: Set once the tab is gone.
        drawing: The tab's 3D nodes.
        state: The tab's snapshot, replaced as a whole on every change.
        demo_record: The demonstration shown.
    """

    client: viser.ClientHandle
    service: PlanningService
    arm: BaxterLeftArm
    lock: threading.RLock
    closed: threading.Event
    drawing: TabDrawing
    state: ClientState
    demo_record: DemonstrationRecord

    @property
    def generation(self) -> int:
        """Edits of the instance so far (a plan of an older generation is stale)."""
        ...

    # Callbacks.
    def gone(self) -> bool: ...

    def guarded(self, fn: Callable[[], None]) -> None: ...

    def on(self, handle: Any, fn: Callable[[], None]) -> None: ...

    def on_drag(
        self,
        gizmo: viser.TransformControlsHandle,
        fn: Callable[[viser.TransformControlsHandle, bool], None],
    ) -> None: ...

    # What spans folders.
    def set_status(self, text: str) -> None: ...

    def options(self) -> PlanningOptions: ...

    def edited(self, move_start_gizmo: bool = True, keep_map: bool = False) -> None: ...

    def invalidate(self) -> None: ...

    def select_demo(self, demo_id: int) -> None: ...

    def show_instance(self, record: DemonstrationRecord) -> None: ...

    def show_plans(self, views: Mapping[str, PlanView]) -> None: ...

    def paint_bodies(self, colliding: tuple[str, ...]) -> None: ...

    def update_legend(self) -> None: ...

    def T_gripper_primary(self) -> np.ndarray: ...

    def T_world_primary(self, q: np.ndarray) -> np.ndarray: ...

    def show_q(self, q: np.ndarray) -> None: ...

    def refresh_demonstrations(self, current: DemonstrationRecord | None = None) -> None: ...

    def demonstrations_changed(self) -> None: ...

    def move_passive(self, x: float, y: float, yaw: float, dragging: bool = False) -> None: ...

    def save(self) -> list[int]: ...
