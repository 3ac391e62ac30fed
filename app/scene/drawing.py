"""Everything one tab draws in 3D, besides the shared table and the feasibility map.

:class:`TabDrawing` makes the nodes (the Baxter, the held object and the second arm's, the
passive with its gizmo, the C-frames, the start gizmo, the table's red cover, the "nearest
placement" label, the paths) and colours the bodies; which rows, poses and colours to show is
decided by the session and its controllers.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import viser

from app.scene.containers import draw_container
from app.scene.held import HeldBody, HeldObject
from app.scene.paths import PathDrawing
from app.scene.plan_view import METHOD_TITLES
from app.scene.robot import RobotDrawing
from app.scene.style import (
    COLLISION_RGB,
    METHOD_RGB,
    PASSIVE_RGB,
    PRIMARY_RGB,
    SECOND_ARM_OPACITY,
)
from app.scene.table import TABLE_X_M, TABLE_Y_M
from planner.containers import Container
from planner.demonstration import JointRecording
from planner.robot import TABLE_Z_M

__all__ = ["CFRAME_LABELS", "SECOND", "TabDrawing", "body_colours", "collision_badge"]

SECOND = "baseline"  # the method on the second arm when both are shown
TABLE_RGB = (214, 190, 160)

_COLLISION_WORDS = {
    "passive": "held container in the passive",
    "table": "held container in the table",
    "second_passive": f"{METHOD_TITLES[SECOND]}'s container in the passive",
    "second_table": f"{METHOD_TITLES[SECOND]}'s container in the table",
}


# The C-frames' labels by task kind (held side, passive side): the paper's heuristics, the
# lip of the pouring container and the bowl's opening; the spoon's tip and the cavity.
CFRAME_LABELS: Mapping[str, tuple[str, str]] = {
    "pour": ("Cr", "Cs"),
    "scoop": ("Cr tip", "Cs cavity"),
}


def _rgba(rgb: tuple[int, int, int], alpha: float) -> tuple[float, float, float, float]:
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, alpha)


def _hands(recording: JointRecording) -> tuple[np.ndarray, tuple[float, float]]:
    """The right arm's joints and both grippers' openings at the recording's first row."""
    q_right = np.asarray(recording.q_right[0])
    return q_right, (float(recording.gripper_left[0]), float(recording.gripper_right[0]))


def body_colours(colliding: tuple[str, ...]) -> dict[str, tuple[int, int, int]]:
    """The colour of each body (``ClientState.body_rgb``) while ``colliding`` collide."""
    hit = set(colliding)
    rgb = {
        "primary": COLLISION_RGB if hit & {"passive", "table"} else PRIMARY_RGB,
        "passive": COLLISION_RGB if "passive" in hit else PASSIVE_RGB,
        "second_primary": COLLISION_RGB
        if hit & {"second_passive", "second_table"}
        else METHOD_RGB[SECOND],
        "table": COLLISION_RGB if hit & {"table", "second_table"} else TABLE_RGB,
    }
    if "second_passive" in hit:
        rgb["passive"] = COLLISION_RGB
    return rgb


def collision_badge(colliding: tuple[str, ...]) -> str:
    """The panel's red "colliding" line (empty while nothing collides)."""
    if not colliding:
        return ""
    return '<span style="color:rgb(220, 38, 38)">**● colliding**</span>: ' + ", ".join(
        _COLLISION_WORDS[c] for c in colliding
    )


class TabDrawing:
    """The 3D nodes of one tab.

    Args:
        client: The tab.
        recording: The demonstration's recording (its right arm and grippers are drawn as
            recorded).
        guiding_visible: Whether the guiding poses of a node name are shown now.
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        recording: JointRecording,
        guiding_visible: Callable[[str], bool],
    ) -> None:
        self._client = client
        sc = client.scene
        q_right, grippers = _hands(recording)
        self.robot = RobotDrawing(client, q_right=q_right, gripper_open=grippers)
        self.held = HeldObject(sc, "/primary")
        self.primary_cframe = sc.add_frame(
            "/primary/cframe", axes_length=0.06, axes_radius=0.003, origin_radius=0.006
        )
        self.primary_cframe_label = sc.add_label(
            "/primary/cframe/label", "Cr", position=(0.0, 0.0, 0.02)
        )
        self.start_gizmo = sc.add_transform_controls(
            "/start_gizmo",
            scale=0.16,
            disable_rotations=True,
            depth_test=False,
            opacity=0.85,
        )
        self.passive_gizmo = sc.add_transform_controls(
            "/passive",
            scale=0.22,
            active_axes=(True, True, False),  # x, y arrows, the x-y plane and yaw only
            depth_test=False,
            opacity=0.85,
        )
        self.passive_cframe = sc.add_frame(
            "/passive/cframe", axes_length=0.06, axes_radius=0.003, origin_radius=0.006
        )
        self.passive_cframe_label = sc.add_label(
            "/passive/cframe/label", "Cs", position=(0.0, 0.0, 0.02)
        )
        self.passive_mesh: viser.MeshHandle | None = None
        # The container held by the second arm (the baseline's, when both are shown).
        self.ghost = HeldObject(sc, "/ghost", opacity=SECOND_ARM_OPACITY + 0.2, visible=False)
        # The table turns red where the held container goes into it (the top itself is
        # shared by every tab, so each tab has its own red cover).
        (x0, x1), (y0, y1) = TABLE_X_M, TABLE_Y_M
        self.table_hit = sc.add_box(
            "/table_hit",
            color=COLLISION_RGB,
            dimensions=(x1 - x0, y1 - y0, 0.002),
            position=((x0 + x1) / 2, (y0 + y1) / 2, TABLE_Z_M + 0.001),
            opacity=0.55,
            visible=False,
        )
        self.nearest_label = sc.add_label(
            "/nearest", "", position=(0.0, 0.0, TABLE_Z_M), visible=False
        )
        self.paths = PathDrawing(sc, guiding_visible)
        self.second_arm: RobotDrawing | None = None  # drawn when first needed

    def hold(self, recording: JointRecording) -> None:
        """The right arm and the grippers as ``recording`` starts (another demonstration)."""
        self.robot.hold(*_hands(recording))

    def label_cframes(self, task: str) -> None:
        """Name the C-frames as the task kind places them (:data:`CFRAME_LABELS`)."""
        held, passive = CFRAME_LABELS.get(task, CFRAME_LABELS["pour"])
        self.primary_cframe_label.text = held
        self.passive_cframe_label.text = passive

    def draw_container(
        self,
        role: str,
        container: HeldBody,
        body_rgb: Mapping[str, tuple[int, int, int]],
    ) -> None:
        """(Re)draw the ``"primary"`` (both held ones: a container, or a scoop's tool) or the
        ``"passive"`` container, in the colours of ``body_rgb`` (red stays red while the
        replayed row collides)."""
        if role == "primary":
            self.held.draw(container, body_rgb.get("primary", PRIMARY_RGB))
            self.ghost.draw(container, body_rgb.get("second_primary", METHOD_RGB[SECOND]))
        else:
            assert isinstance(container, Container), "the passive is a container"
            self.passive_mesh = draw_container(
                self._client.scene,
                "/passive/mesh",
                container,
                body_rgb.get("passive", PASSIVE_RGB),
            )

    def paint(self, rgb: Mapping[str, tuple[int, int, int]]) -> None:
        """Colour the bodies as :func:`body_colours` says."""
        self.held.paint(rgb["primary"])
        if self.passive_mesh is not None:
            self.passive_mesh.color = rgb["passive"]
        self.ghost.paint(rgb["second_primary"])
        self.table_hit.visible = rgb["table"] == COLLISION_RGB

    def second_arm_drawing(self, recording: JointRecording) -> RobotDrawing:
        """The second arm (made on first use, the right arm as ``recording`` starts)."""
        if self.second_arm is None:
            q_right, grippers = _hands(recording)
            self.second_arm = RobotDrawing(
                self._client,
                q_right=q_right,
                gripper_open=grippers,
                root="/robot_second",
                rgba=_rgba(METHOD_RGB[SECOND], SECOND_ARM_OPACITY),
                left_arm_only=True,
            )
        return self.second_arm

    def show_second_arm(self, shown: bool, recording: JointRecording) -> None:
        """Show the second arm and its held object, or hide them."""
        self.ghost.visible = shown
        if shown:
            self.second_arm_drawing(recording).root.visible = True
        elif self.second_arm is not None:
            self.second_arm.root.visible = False
