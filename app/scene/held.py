"""What the gripper holds, drawn as one component: a node placed at the held object's pose and
its mesh under it.

One tab has two: the primary of the driving plan (``/primary``, with its C-frame ``Cr``) and
the one held by the second arm when both methods are shown (``/ghost``). Everything that draws
or colours the held object goes through :class:`HeldObject`. A pour holds a container (its
base frame is the node's pose); a scoop holds a tool (:class:`~planner.tools.Tool`: the node
is the tool frame, the bowl's base, and the mesh is the tool's collision mesh).
"""

from __future__ import annotations

import numpy as np
import viser

from app.scene.containers import draw_container
from app.scene.handles import set_pose
from planner.containers import Container
from planner.tools import Tool

__all__ = ["HeldBody", "HeldObject", "held_centre"]

HeldBody = Container | Tool  # what a gripper holds: a pour's container or a scoop's tool


def held_centre(T_world_held: np.ndarray, held: HeldBody) -> np.ndarray:
    """The middle of the held container's axis, or of a tool's bowl (3,) [m] (where the
    start gizmo sits)."""
    h = held.bowl.h if isinstance(held, Tool) else held.h
    return T_world_held[:3, 3] + T_world_held[:3, 2] * (h / 2.0)


class HeldObject:
    """The held object of one arm, drawn under scene node ``root``.

    Args:
        scene: The tab's scene.
        root: The node placed at the held object's base pose (the mesh hangs under it).
        opacity: Of the mesh (``None``: opaque).
        visible: Whether the node starts shown.
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        root: str,
        opacity: float | None = None,
        visible: bool = True,
    ) -> None:
        self._scene = scene
        self._opacity = opacity
        self.node = scene.add_frame(root, show_axes=False, visible=visible)
        self.mesh: viser.MeshHandle | None = None

    def draw(self, held: HeldBody, rgb: tuple[int, int, int]) -> None:
        """(Re)draw the held container or tool [m] in ``rgb``."""
        name = f"{self.node.name}/mesh"
        if isinstance(held, Tool):
            vertices, faces = held.mesh_arrays()  # the mesh the scoop checks collide
            self.mesh = self._scene.add_mesh_simple(
                name, vertices, faces, color=rgb, opacity=self._opacity, side="double"
            )
        else:
            self.mesh = draw_container(self._scene, name, held, rgb, self._opacity)

    def place(self, T_world_held: np.ndarray) -> None:
        """Put the held object's base at ``T_world_held`` (4, 4)."""
        set_pose(self.node, T_world_held)

    def paint(self, rgb: tuple[int, int, int]) -> None:
        if self.mesh is not None:
            self.mesh.color = rgb

    @property
    def visible(self) -> bool:
        return bool(self.node.visible)

    @visible.setter
    def visible(self, shown: bool) -> None:
        self.node.visible = shown
