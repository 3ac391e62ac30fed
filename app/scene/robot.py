"""The Baxter the 3D scene draws: example-robot-data's URDF with its DAE meshes, via yourdfpy.

The URDF (and its meshes) is loaded once per process and its meshes slimmed for the browser
(:func:`slim_mesh`: half the triangles; the robot's share of a tab's first load goes from
7.8 MB on the wire to 3.0 MB); every browser tab gets its own :class:`RobotDrawing` — its own
scene nodes — driven by left-arm joints in :data:`planner.robot.JOINT_NAMES` order. yourdfpy's
``update_cfg`` uses the URDF's actuated-joint order (head, right arm, left arm, fingers;
mimic joints omitted), so joints are mapped by name.
"""

from __future__ import annotations

import functools
import threading

import numpy as np
import trimesh
import viser
import yourdfpy
from viser.extras import ViserUrdf

from app.scene.handles import wxyz
from planner.robot import JOINT_NAMES, baxter_share_dir, baxter_urdf_path

__all__ = [
    "MESH_CELL_M",
    "PACKAGE_PREFIX",
    "RobotDrawing",
    "load_baxter_urdf",
    "resolve_package_uri",
    "slim_mesh",
]

PACKAGE_PREFIX = "package://example-robot-data/"
RIGHT_ARM_NAMES = tuple(name.replace("left_", "right_") for name in JOINT_NAMES)
LEFT_FINGER = "l_gripper_l_finger_joint"
RIGHT_FINGER = "r_gripper_l_finger_joint"

# Vertices of the drawn meshes cluster in cubes this wide [m]: 3 mm is about 2 px at the
# default view's 2 m, and halves the triangles sent to every tab (413k → 206k).
MESH_CELL_M = 0.003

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
    urdf = yourdfpy.URDF.load(
        str(baxter_urdf_path()),
        filename_handler=resolve_package_uri,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )
    geometry = urdf.scene.geometry
    for name in list(geometry):
        geometry[name] = slim_mesh(geometry[name])
    return urdf


def slim_mesh(mesh: trimesh.Trimesh, cell_m: float = MESH_CELL_M) -> trimesh.Trimesh:
    """The mesh drawn lighter by vertex clustering: the vertices in one ``cell_m`` cube [m]
    become one, at their mean position with their mean normal; collapsed and repeated
    triangles dropped; its one colour kept.

    The Baxter's DAE meshes come unindexed (every triangle its own three vertices), with
    smooth normals, texture coordinates but no texture image, and one colour each: as GLB
    they are 18 MB a tab (7.8 MB compressed on the wire); slimmed 3.8 MB (1.3 MB). The
    mean position and the recording's own normals keep curved parts smooth: snapped to the
    grid's corners with normals recomputed from the clustered triangles, they looked
    crumpled and stepped. Only the scene's drawing is slimmed: the planner never reads
    these meshes. A mesh of several colours is kept.
    """
    visual = mesh.visual
    if isinstance(visual, trimesh.visual.ColorVisuals):
        colours = np.unique(np.asarray(visual.face_colors), axis=0)
        if len(colours) > 1:
            return mesh
        slim_visual: trimesh.visual.ColorVisuals | trimesh.visual.TextureVisuals | None = None
    elif isinstance(visual, trimesh.visual.TextureVisuals):
        # No texture image: the material's colour is what is seen.
        slim_visual = trimesh.visual.TextureVisuals(material=visual.material)
    else:
        return mesh
    vertices = np.asarray(mesh.vertices, dtype=float)
    normals = np.asarray(mesh.vertex_normals, dtype=float)
    _, cluster, counts = np.unique(
        np.round(vertices / cell_m).astype(np.int64),
        axis=0,
        return_inverse=True,
        return_counts=True,
    )
    cluster = cluster.reshape(-1)
    n = len(counts)
    mean = np.zeros((n, 3))
    np.add.at(mean, cluster, vertices)
    mean /= counts[:, None]
    normal = np.zeros((n, 3))
    np.add.at(normal, cluster, normals)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 1e-12)
    faces = cluster[np.asarray(mesh.faces)]
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    faces = faces[keep]
    if len(faces) == 0:  # a part smaller than the grid: kept as it is
        return mesh
    # The same triangle from several originals (either winding kept once).
    _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    faces = faces[np.sort(first)]
    used = np.unique(faces)
    index = np.full(n, -1)
    index[used] = np.arange(len(used))
    out = trimesh.Trimesh(
        mean[used], index[faces], vertex_normals=normal[used], process=False, validate=False
    )
    if slim_visual is None:
        slim_visual = trimesh.visual.ColorVisuals(
            out, vertex_colors=np.tile(colours[0], (len(out.vertices), 1))
        )
    out.visual = slim_visual
    return out


class RobotDrawing:
    """One tab's Baxter.

    Args:
        client: The tab (or the server, for a drawing every tab shares).
        q_right: Right-arm joints held fixed (7,) [rad].
        gripper_open: Left and right gripper opening in percent (0 = closed).
        root: Scene node the robot hangs under (Baxter's ``base`` = world).
        rgba: One colour (0–1 floats, with opacity) for every mesh instead of the URDF's
            (a second, translucent arm); ``None`` keeps the URDF's.
        left_arm_only: Draw only the left arm's links (a second arm over the first robot).
    """

    def __init__(
        self,
        client: viser.ClientHandle | viser.ViserServer,
        q_right: np.ndarray,
        gripper_open: tuple[float, float] = (100.0, 100.0),
        root: str = "/robot",
        rgba: tuple[float, float, float, float] | None = None,
        left_arm_only: bool = False,
    ) -> None:
        self._urdf = load_baxter_urdf()
        self._names = list(self._urdf.actuated_joint_names)
        self._left = np.array([self._names.index(n) for n in JOINT_NAMES])
        self._cfg = np.zeros(len(self._names))
        self.root = client.scene.add_frame(root, show_axes=False)
        # ViserUrdf reads the shared URDF's scene graph while it adds the meshes, which
        # another tab's update_cfg rewrites: build it under the same lock.
        with _URDF_LOCK:
            self._drawing = ViserUrdf(
                client, self._urdf, root_node_name=root, mesh_color_override=rgba
            )
        # viser 1.1.1 internals: the joint frames in URDF joint order, to send only the
        # frames that moved (update_cfg sends every frame of the robot on every call).
        self._joints = list(
            zip(self._drawing._joint_map_values, self._drawing._joint_frames, strict=True)
        )
        self._sent: dict[int, np.ndarray] = {}
        if left_arm_only:  # mesh nodes are named by their chain of links from the base
            for mesh in self._drawing._meshes:
                if "left_" not in mesh.name and "l_gripper" not in mesh.name:
                    mesh.visible = False
        self.q_left = np.zeros(7)
        self.hold(q_right, gripper_open)

    def hold(self, q_right: np.ndarray, gripper_open: tuple[float, float]) -> None:
        """Set the joints the scene does not plan: right arm (7,) [rad], grippers [% open]."""
        index = self._names.index
        self._cfg[[index(n) for n in RIGHT_ARM_NAMES]] = np.asarray(q_right, dtype=float)
        self._sent.clear()  # the right arm and the fingers move: send every frame once
        for finger, percent in zip((LEFT_FINGER, RIGHT_FINGER), gripper_open, strict=True):
            upper = self._urdf.joint_map[finger].limit.upper
            self._cfg[index(finger)] = upper * float(np.clip(percent, 0.0, 100.0)) / 100.0
        self.show(self.q_left)

    def show(self, q_left: np.ndarray) -> None:
        """Pose the drawing at left-arm joints ``q_left`` (7,) [rad].

        Only the joint frames whose pose changed are sent (nothing when ``q_left`` is the
        pose shown): a replay step moves the seven left-arm frames, not the forty of the robot.
        """
        q = np.asarray(q_left, dtype=float)
        if np.array_equal(q, self.q_left) and self._sent:
            return
        cfg = self._cfg.copy()
        cfg[self._left] = q
        with _URDF_LOCK:
            self._urdf.update_cfg(cfg)
            poses = [
                self._urdf.get_transform(joint.child, joint.parent) for joint, _ in self._joints
            ]
        for i, ((_, frame), T) in enumerate(zip(self._joints, poses, strict=True)):
            last = self._sent.get(i)
            if last is not None and np.array_equal(last, T):
                continue
            frame.wxyz = wxyz(T)
            frame.position = T[:3, 3]
            self._sent[i] = T.copy()
        self.q_left = q.copy()

    def remove(self) -> None:
        self._drawing.remove()
        self.root.remove()
