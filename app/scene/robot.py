"""The Baxter the 3D scene draws: example-robot-data's URDF with its DAE meshes, via yourdfpy.

The URDF (and its meshes) is loaded once per process and its meshes slimmed for the browser
(:func:`slim_mesh`: a quarter of the triangles, 413k → 109k); every browser tab gets its own
:class:`RobotDrawing` — its own scene nodes — driven by left-arm joints in
:data:`planner.robot.JOINT_NAMES` order. yourdfpy's ``update_cfg`` uses the URDF's
actuated-joint order (head, right arm, left arm, fingers; mimic joints omitted), so joints
are mapped by name.
"""

from __future__ import annotations

import functools
import importlib.metadata
import inspect
import threading

import numpy as np
import trimesh
import viser
import yourdfpy
from viser.extras import ViserUrdf

from app.scene.handles import wxyz
from app.scene.viser_private import urdf_joint_frames, urdf_meshes
from planner.prepared_cache import value_cached
from planner.robot import JOINT_NAMES, baxter_share_dir, baxter_urdf_path

__all__ = [
    "MESH_KEEP",
    "PACKAGE_PREFIX",
    "RobotDrawing",
    "load_baxter_urdf",
    "recorded_normals",
    "resolve_package_uri",
    "slim_mesh",
]

PACKAGE_PREFIX = "package://example-robot-data/"
RIGHT_ARM_NAMES = tuple(name.replace("left_", "right_") for name in JOINT_NAMES)
LEFT_FINGER = "l_gripper_l_finger_joint"
RIGHT_FINGER = "r_gripper_l_finger_joint"

# The share of each mesh's triangles drawn (413k → 109k for the robot; see slim_mesh).
MESH_KEEP = 0.25
MESH_MIN_FACES = 100  # a small part keeps this many triangles (or all it has)
CREASE_DEG = 60.0  # edges sharper than this stay sharp; the rest is shaded smooth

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
    """The Baxter URDF with visual meshes (≈5 s CPU the first time, 3.5 s of it slimming,
    which the disk cache saves from the second start on; then shared)."""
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
    geometry.update(_slimmed(dict(geometry)))
    return urdf


def _slimmed(geometry: dict[str, trimesh.Trimesh]) -> dict[str, trimesh.Trimesh]:
    """Every mesh of ``geometry`` slimmed (:func:`slim_mesh`), from the planner's disk cache
    when the same robot files, slimming code and libraries made them before (a 6 MB entry)."""
    robot_dir = baxter_urdf_path().parent.parent
    files = sorted(
        (str(f.relative_to(robot_dir)), f.stat().st_size, f.stat().st_mtime_ns)
        for f in robot_dir.rglob("*")
        if f.is_file()
    )
    content = (
        inspect.getsource(slim_mesh),
        inspect.getsource(recorded_normals),
        (MESH_KEEP, MESH_MIN_FACES, CREASE_DEG),
        tuple(_version(p) for p in ("trimesh", "fast-simplification", "scipy", "yourdfpy")),
        files,
        sorted(geometry),
    )
    return value_cached(
        "scene-slim-meshes",
        dict,
        lambda: {name: slim_mesh(mesh, MESH_KEEP, CREASE_DEG) for name, mesh in geometry.items()},
        content,
    )


def _version(package: str) -> str:
    try:
        return f"{package} {importlib.metadata.version(package)}"
    except importlib.metadata.PackageNotFoundError:
        return f"{package}: not installed"


def slim_mesh(
    mesh: trimesh.Trimesh, keep: float = MESH_KEEP, crease_deg: float = CREASE_DEG
) -> trimesh.Trimesh:
    """The mesh drawn lighter: its triangles cut to about ``keep`` of them (at least
    :data:`MESH_MIN_FACES`) by quadric edge collapse (trimesh's ``fast_simplification``
    binding), shaded smooth except across edges sharper than ``crease_deg`` [deg] with the
    recorded mesh's normals (:func:`recorded_normals`); its one colour kept.

    The Baxter's DAE meshes come unindexed (every triangle its own three vertices), with
    smooth normals, texture coordinates but no texture image, and one colour each. In a
    software-rendered browser (SwiftShader, 1400 × 900, no multisampling) a frame of the
    scene cost 0.40 core-s with the robot at 206k triangles (vertex clustering in 3 mm
    cubes), 0.26 at 109k (this), 0.21 at 32k, 0.10 without the robot (2026-12-20, load 2–3);
    below ~100k the robot looked faceted. Only the scene's drawing is slimmed: the planner
    never reads these meshes. A mesh of several colours is kept.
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
    # One vertex per position (the DAE's triangles share none), so edges can collapse.
    indexed = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), process=True)
    target = max(int(np.ceil(keep * len(indexed.faces))), min(len(indexed.faces), MESH_MIN_FACES))
    if target >= len(indexed.faces):
        return mesh
    collapsed = indexed.simplify_quadric_decimation(face_count=target)
    if len(collapsed.faces) == 0:  # nothing left of a part: kept as it is
        return mesh
    shaded = trimesh.graph.smooth_shade(collapsed, angle=np.radians(crease_deg))
    out = trimesh.Trimesh(
        shaded.vertices,
        shaded.faces,
        vertex_normals=recorded_normals(mesh, shaded, crease_deg=crease_deg),  # sent with it
        process=False,
        validate=False,
    )
    if slim_visual is None:
        slim_visual = trimesh.visual.ColorVisuals(
            out, vertex_colors=np.tile(colours[0], (len(out.vertices), 1))
        )
    out.visual = slim_visual
    return out


def recorded_normals(
    full: trimesh.Trimesh, slim: trimesh.Trimesh, k: int = 8, crease_deg: float = CREASE_DEG
) -> np.ndarray:
    """Normals (V, 3) for the vertices of ``slim`` taken from the recorded mesh ``full``: of
    the ``k`` recorded vertices nearest to each, the normal closest to the one ``slim``'s
    own faces give it (so a vertex on a crease keeps its side). The collapsed faces alone
    shade a curved cover in visible facets; the recording's normals come from the fine mesh.
    """
    from scipy.spatial import cKDTree

    own = np.asarray(slim.vertex_normals, dtype=float)
    recorded = np.asarray(full.vertex_normals, dtype=float)
    points = np.asarray(full.vertices, dtype=float)
    _, near = cKDTree(points).query(np.asarray(slim.vertices), k=min(k, len(points)))
    near = near.reshape(len(own), -1)
    candidates = recorded[near]  # (V, k, 3)
    best = np.argmax(np.einsum("vkj,vj->vk", candidates, own), axis=1)
    chosen = candidates[np.arange(len(own)), best]
    # A recorded normal far from the face's (the vertex moved off its part): keep the own.
    agree = np.einsum("vj,vj->v", chosen, own) > np.cos(np.radians(crease_deg))
    return np.where(agree[:, None], chosen, own)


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
        self._joints = urdf_joint_frames(self._drawing)
        self._sent: dict[int, np.ndarray] = {}
        if left_arm_only:  # mesh nodes are named by their chain of links from the base
            for mesh in urdf_meshes(self._drawing):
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
