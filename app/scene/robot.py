"""The Baxter the 3D scene draws: example-robot-data's URDF with its DAE meshes, via yourdfpy.

The URDF (and its meshes) is loaded once per process; every browser tab gets its own
:class:`RobotDrawing` — its own scene nodes — driven by left-arm joints in
:data:`planner.robot.JOINT_NAMES` order. yourdfpy's ``update_cfg`` uses the URDF's
actuated-joint order (head, right arm, left arm, fingers; mimic joints omitted), so joints
are mapped by name.
"""

from __future__ import annotations

import functools
import threading

import numpy as np
import viser
import yourdfpy
from viser.extras import ViserUrdf

from planner.robot import JOINT_NAMES, baxter_share_dir, baxter_urdf_path

__all__ = ["PACKAGE_PREFIX", "RobotDrawing", "load_baxter_urdf", "resolve_package_uri"]

PACKAGE_PREFIX = "package://example-robot-data/"
RIGHT_ARM_NAMES = tuple(name.replace("left_", "right_") for name in JOINT_NAMES)
LEFT_FINGER = "l_gripper_l_finger_joint"
RIGHT_FINGER = "r_gripper_l_finger_joint"

# yourdfpy keeps the configuration inside the URDF object (its scene graph), which every
# tab's drawing shares: one update at a time.
_URDF_LOCK = threading.Lock()


def resolve_package_uri(fname: str) -> str:
    """File path of a mesh URI; ``package://example-robot-data/…`` maps to its share folder."""
    if fname.startswith(PACKAGE_PREFIX):
        return str(baxter_share_dir() / fname[len(PACKAGE_PREFIX) :])
    return yourdfpy.filename_handler_magic(fname, dir=str(baxter_urdf_path().parent))


_LOAD_LOCK = threading.Lock()


def load_baxter_urdf() -> yourdfpy.URDF:
    """The Baxter URDF with visual meshes (≈1.5 s the first time, then shared)."""
    with _LOAD_LOCK:  # a start-up warm-up thread and the first tab may ask at once
        return _load_baxter_urdf()


@functools.cache
def _load_baxter_urdf() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(
        str(baxter_urdf_path()),
        filename_handler=resolve_package_uri,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )


class RobotDrawing:
    """One tab's Baxter.

    Args:
        client: The tab (or the server, for a drawing every tab shares).
        q_right: Right-arm joints held fixed (7,) [rad].
        gripper_open: Left and right gripper opening in percent (0 = closed).
        root: Scene node the robot hangs under (Baxter's ``base`` = world).
    """

    def __init__(
        self,
        client: viser.ClientHandle | viser.ViserServer,
        q_right: np.ndarray,
        gripper_open: tuple[float, float] = (100.0, 100.0),
        root: str = "/robot",
    ) -> None:
        self._urdf = load_baxter_urdf()
        self._names = list(self._urdf.actuated_joint_names)
        self._left = np.array([self._names.index(n) for n in JOINT_NAMES])
        self._cfg = np.zeros(len(self._names))
        self.root = client.scene.add_frame(root, show_axes=False)
        self._drawing = ViserUrdf(client, self._urdf, root_node_name=root)
        self.q_left = np.zeros(7)
        self.hold(q_right, gripper_open)

    def hold(self, q_right: np.ndarray, gripper_open: tuple[float, float]) -> None:
        """Set the joints the scene does not plan: right arm (7,) [rad], grippers [% open]."""
        index = self._names.index
        self._cfg[[index(n) for n in RIGHT_ARM_NAMES]] = np.asarray(q_right, dtype=float)
        for finger, percent in zip((LEFT_FINGER, RIGHT_FINGER), gripper_open, strict=True):
            upper = self._urdf.joint_map[finger].limit.upper
            self._cfg[index(finger)] = upper * float(np.clip(percent, 0.0, 100.0)) / 100.0
        self.show(self.q_left)

    def show(self, q_left: np.ndarray) -> None:
        """Pose the drawing at left-arm joints ``q_left`` (7,) [rad]."""
        q = np.asarray(q_left, dtype=float)
        cfg = self._cfg.copy()
        cfg[self._left] = q
        with _URDF_LOCK:
            self._drawing.update_cfg(cfg)
        self.q_left = q.copy()

    def remove(self) -> None:
        self._drawing.remove()
        self.root.remove()
