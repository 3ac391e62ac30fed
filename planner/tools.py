"""Held tools with a tip, for scooping: a spoon or ladle (a small bowl at the end of a
handle) or a container used as a scoop (a cup held by its body).

Frames (all lengths [m]):

* the tool frame is the bowl's base frame — the bottom centre of the bowl, z along the
  bowl's axis (the opening faces +z), +x from the handle towards the tip;
* the tip ``T_tool_tip`` (the paper's scooping C-frame, "the tip of the spoon") is the rim
  point of the bowl farthest from the handle, ``(a, 0, h)``, z along the bowl's axis, x along
  the outward rim normal there (as every C-frame: z the object's axis, x outward);
* the handle is a straight bar of square section at the rim's height, from the bowl's back
  rim ``(−a, 0, h)`` along −x for ``handle_length_m`` (none for a cup);
* ``T_gripper_tool`` places the tool in ``left_gripper`` coordinates:
  ``Trans(grip_offset_m) · RPY(grip_rpy_rad)``. The default grip of a spoon holds the end of
  its handle between the fingers with the handle along the approach axis (gripper +z) and the
  bowl's axis along gripper −x (world up in the lab's start configuration, as the held
  container's axis in the reference grasp); a cup is held as a container is
  (:data:`planner.grasp.REFERENCE_GRASP`). That start is the pours'; the lab's scoops start
  with the last wrist joint a quarter turn away, where the default grip holds the bowl on
  its side, so a scoop holds a tool with the default grip as the demonstration holds its own
  (:func:`held_like`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from planner.containers import Container
from planner.errors import InvalidInputError, parse_choice
from planner.grasp import REFERENCE_GRASP
from planner.lazy import lazy_module

if TYPE_CHECKING:
    import pinocchio as pin
else:  # reading a recording needs none of it (planner.lazy)
    pin = lazy_module("pinocchio", globals())

__all__ = [
    "MAX_HANDLE_M",
    "Tool",
    "ToolShape",
    "cup_tool",
    "held_like",
    "in_default_grip",
    "spoon_tool",
    "with_grip",
]

MAX_HANDLE_M = 0.5  # longest handle accepted [m]
MIN_HANDLE_WIDTH_M = 0.003
MAX_HANDLE_WIDTH_M = 0.05
_GRIP_RPY = (0.0, -math.pi / 2.0, 0.0)  # tool z = gripper −x, tool x = gripper +z


class ToolShape(StrEnum):
    """``spoon``: a bowl at the end of a handle (a spoon or a ladle). ``cup``: a container
    held by its body and used as a scoop."""

    SPOON = "spoon"
    CUP = "cup"

    @classmethod
    def parse(cls, value: ToolShape | str) -> ToolShape:
        return parse_choice(cls, value, "tool shape")


@dataclass(frozen=True)
class Tool:
    """A held tool with a bowl at its tip.

    Attributes:
        shape: Spoon (bowl on a handle) or cup (:class:`ToolShape`).
        bowl: The bowl as a super-ellipse cup in the tool frame (for a cup tool: the cup);
            ``a`` along the handle, ``h`` its depth [m].
        handle_length_m: Handle from the bowl's back rim to its end [m] (0 for a cup).
        handle_width_m: Side of the handle's square section [m].
        grip_offset_m: Translation of ``T_gripper_tool`` in ``left_gripper`` coordinates [m].
        grip_rpy_rad: Its roll, pitch, yaw, applied after the translation [rad].
        estimated: The tool was estimated from a recording, not declared.
        grip_declared: Held at this grip even when it is the default one (a scoop holds a
            tool with the default grip as the demonstration holds its own unless this is
            set: the candidate search's other grip).
        note: Where the numbers come from, for people (the preset's source, or how the
            estimate was made).
    """

    shape: ToolShape
    bowl: Container
    handle_length_m: float = 0.0
    handle_width_m: float = 0.01
    grip_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    grip_rpy_rad: tuple[float, float, float] = _GRIP_RPY
    estimated: bool = False
    note: str = field(default="", compare=False)
    grip_declared: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "shape", ToolShape.parse(self.shape))
        if not isinstance(self.bowl, Container):
            raise InvalidInputError("tool bowl must be a Container")
        length, width = self.handle_length_m, self.handle_width_m
        if not (isinstance(length, int | float) and math.isfinite(length)):
            raise InvalidInputError(f"tool handle_length_m must be a finite number, got {length!r}")
        if not 0.0 <= length <= MAX_HANDLE_M:
            raise InvalidInputError(
                f"tool handle_length_m = {length} m is outside [0, {MAX_HANDLE_M}] m"
            )
        if not (isinstance(width, int | float) and math.isfinite(width)):
            raise InvalidInputError(f"tool handle_width_m must be a finite number, got {width!r}")
        if not MIN_HANDLE_WIDTH_M <= width <= MAX_HANDLE_WIDTH_M:
            raise InvalidInputError(
                f"tool handle_width_m = {width} m is outside "
                f"[{MIN_HANDLE_WIDTH_M}, {MAX_HANDLE_WIDTH_M}] m"
            )
        grip = np.array([*self.grip_offset_m, *self.grip_rpy_rad], dtype=float)
        if grip.shape != (6,) or not np.all(np.isfinite(grip)):
            raise InvalidInputError("tool grip offset_m and rpy_rad need 3 finite numbers each")
        if np.linalg.norm(grip[:3]) > 1.0:
            raise InvalidInputError(
                f"tool grip offset {self.grip_offset_m} m is more than 1 m away"
            )
        object.__setattr__(self, "grip_offset_m", tuple(float(v) for v in grip[:3]))
        object.__setattr__(self, "grip_rpy_rad", tuple(float(v) for v in grip[3:]))

    # ------------------------------------------------------------------ frames

    @property
    def T_gripper_tool(self) -> np.ndarray:
        """Pose of the tool frame in ``left_gripper`` coordinates (4, 4)."""
        T = np.eye(4)
        T[:3, :3] = pin.rpy.rpyToMatrix(*self.grip_rpy_rad)
        T[:3, 3] = self.grip_offset_m
        return T

    @property
    def T_tool_tip(self) -> np.ndarray:
        """The tip frame in the tool frame (4, 4): rim point ``(a, 0, h)``, z the bowl's axis,
        x outward (+x)."""
        T = np.eye(4)
        T[:3, 3] = (self.bowl.a, 0.0, self.bowl.h)
        return T

    @property
    def T_gripper_tip(self) -> np.ndarray:
        return self.T_gripper_tool @ self.T_tool_tip

    @property
    def tip_gripper_m(self) -> np.ndarray:
        """The tip's position in ``left_gripper`` coordinates (3,) [m]."""
        return self.T_gripper_tip[:3, 3].copy()

    # ------------------------------------------------------------------ geometry

    def mesh_arrays(self, sections: int = 48) -> tuple[np.ndarray, np.ndarray]:
        """Vertices (V, 3) [m] and triangles (F, 3) of the tool in the tool frame: the bowl's
        hollow cup mesh and, for a spoon, the handle's box (read-only)."""
        return _tool_mesh(self, int(sections))

    @property
    def bounding_radius_m(self) -> float:
        """Radius of a sphere about the tool frame's origin containing the whole tool [m]."""
        return float(np.max(np.linalg.norm(self.mesh_arrays()[0], axis=1)))

    @property
    def has_default_grip(self) -> bool:
        """Held as :func:`spoon_tool` or :func:`cup_tool` hold it: a preset, or a tool given
        by its sizes alone (no grip declared)."""
        if self.grip_declared:
            return False
        default = in_default_grip(self)
        return bool(np.allclose(self.T_gripper_tool, default.T_gripper_tool, atol=1e-9))

    @property
    def length_m(self) -> float:
        """Overall length from the handle's end to the tip [m]."""
        return 2.0 * self.bowl.a + self.handle_length_m

    def describe(self) -> str:
        """One line for people: shape, sizes in cm, and where they come from."""
        b = self.bowl
        words = (
            f"{self.shape.value}: bowl {200 * b.a:.1f} × {200 * b.b:.1f} cm, "
            f"{100 * b.h:.1f} cm deep"
        )
        if self.handle_length_m > 0.0:
            words += f", handle {100 * self.handle_length_m:.1f} cm"
        tip = 100.0 * self.tip_gripper_m
        words += f"; tip at ({tip[0]:.1f}, {tip[1]:.1f}, {tip[2]:.1f}) cm in the gripper frame"
        if self.estimated:
            words += " (estimated"
            words += f": {self.note})" if self.note else ")"
        elif self.note:
            words += f" ({self.note})"
        return words


def spoon_tool(
    bowl: Container,
    handle_length_m: float,
    handle_width_m: float = 0.01,
    note: str = "",
) -> Tool:
    """A spoon or ladle held at the end of its handle (the default grip in the module
    docstring): the handle's end between the fingers, along the approach axis."""
    # R · (−a − L, 0, h) + offset = 0 with R = RPY(0, −π/2, 0): R · v = (−v_z, v_y, v_x).
    offset = (bowl.h, 0.0, bowl.a + handle_length_m)
    return Tool(
        ToolShape.SPOON,
        bowl,
        handle_length_m,
        handle_width_m,
        grip_offset_m=offset,
        grip_rpy_rad=_GRIP_RPY,
        note=note,
    )


def cup_tool(cup: Container, note: str = "") -> Tool:
    """A container used as a scoop, held as a primary container is (the reference grasp):
    the tip is the rim point opposite the fingers."""
    T = REFERENCE_GRASP.T_gripper_base(cup)
    rpy = tuple(float(v) for v in pin.rpy.matrixToRpy(T[:3, :3]))
    offset = tuple(float(v) for v in T[:3, 3])
    return Tool(ToolShape.CUP, cup, 0.0, 0.01, offset, rpy, note=note)  # type: ignore[arg-type]


def in_default_grip(tool: Tool) -> Tool:
    """``tool`` (its shape and sizes) held in the default grip of :func:`spoon_tool` or
    :func:`cup_tool`."""
    if tool.shape is ToolShape.CUP:
        return cup_tool(tool.bowl, note=tool.note)
    return spoon_tool(tool.bowl, tool.handle_length_m, tool.handle_width_m, note=tool.note)


def with_grip(tool: Tool, T_gripper_tool: np.ndarray, estimated: bool, note: str) -> Tool:
    """``tool`` held at ``T_gripper_tool`` (4, 4) instead."""
    rpy = tuple(float(v) for v in pin.rpy.matrixToRpy(np.asarray(T_gripper_tool)[:3, :3]))
    offset = tuple(float(v) for v in np.asarray(T_gripper_tool)[:3, 3])
    return replace(
        tool,
        grip_offset_m=offset,  # type: ignore[arg-type]
        grip_rpy_rad=rpy,  # type: ignore[arg-type]
        estimated=estimated,
        note=note,
    )


def held_like(tool: Tool, demonstrated: Tool) -> Tool:
    """``tool`` held as the demonstration holds ``demonstrated``: the same rotation of the
    tool frame in the gripper, and the end of the handle (a cup: the back of its rim,
    ``(−a, 0, h)``) where the demonstrated handle's end is — a longer handle puts the bowl
    farther from the fingers, along the same direction."""

    def end(t: Tool) -> np.ndarray:
        return np.array([-t.bowl.a - t.handle_length_m, 0.0, t.bowl.h])

    T = np.array(demonstrated.T_gripper_tool)
    R = T[:3, :3]
    T[:3, 3] = T[:3, 3] + R @ (end(demonstrated) - end(tool))
    note = "held as the demonstration holds its tool"
    return with_grip(tool, T, estimated=False, note=note)


@functools.lru_cache(maxsize=64)
def _tool_mesh(tool: Tool, sections: int) -> tuple[np.ndarray, np.ndarray]:
    vertices, faces = tool.bowl.cup_mesh_arrays(sections)
    if tool.handle_length_m > 0.0:
        # The handle: a box from just inside the bowl's back rim (so the two pieces overlap
        # and leave no gap) to the handle's end, centred on the rim's height.
        a, h, w = tool.bowl.a, tool.bowl.h, tool.handle_width_m
        x0, x1 = -a + tool.bowl.wall_m, -a - tool.handle_length_m
        corners = np.array(
            [[x, y, z] for x in (x1, x0) for y in (-w / 2, w / 2) for z in (h - w / 2, h + w / 2)]
        )
        box_faces = np.array(
            [
                [0, 2, 3], [0, 3, 1],  # x = x1 (−x side)
                [4, 5, 7], [4, 7, 6],  # x = x0
                [0, 1, 5], [0, 5, 4],  # y = −w/2
                [2, 6, 7], [2, 7, 3],  # y = +w/2
                [0, 4, 6], [0, 6, 2],  # z bottom
                [1, 3, 7], [1, 7, 5],  # z top
            ]
        )  # fmt: skip
        faces = np.concatenate([faces, box_faces + len(vertices)])
        vertices = np.concatenate([vertices, corners])
    vertices = np.ascontiguousarray(vertices, dtype=float)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    vertices.flags.writeable = False
    faces.flags.writeable = False
    return vertices, faces
