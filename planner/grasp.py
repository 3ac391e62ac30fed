"""How the primary container sits in the left gripper."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planner.containers import Container
from planner.errors import InvalidInputError
from planner.lazy import lazy_module

if TYPE_CHECKING:
    import pinocchio as pin
else:  # reading a recording needs none of it (planner.lazy)
    pin = lazy_module("pinocchio", globals())

__all__ = ["REFERENCE_GRASP", "Grasp"]

HAND_TO_GRIPPER_M = 0.1577  # left_gripper lies this far along the hand's z axis [m]


@dataclass(frozen=True)
class Grasp:
    """Side grasp: ``T_gripper_base = Trans(offset) · RPY(rpy) · Trans(a, 0, 0)``.

    With the reference values the container's axis is the tool's −x axis (world up in the
    demonstrations) and its centre lies between the fingers (REFERENCE §3).

    Attributes:
        offset_m: Translation in ``left_gripper`` coordinates [m].
        rpy_rad: Roll, pitch, yaw applied after the translation [rad].
    """

    offset_m: tuple[float, float, float] = (0.021, 0.0, 0.061 - HAND_TO_GRIPPER_M)
    rpy_rad: tuple[float, float, float] = (0.0, -np.pi / 2, 0.0)

    def __post_init__(self) -> None:
        values = np.array([*self.offset_m, *self.rpy_rad], dtype=float)
        if values.shape != (6,) or not np.all(np.isfinite(values)):
            raise InvalidInputError("grasp offset_m and rpy_rad need 3 finite numbers each")
        if np.linalg.norm(self.offset_m) > 0.5:
            raise InvalidInputError(f"grasp offset {self.offset_m} m is more than 0.5 m away")

    def T_gripper_base(self, primary: Container) -> np.ndarray:
        """Pose (4, 4) of the primary's base frame in ``left_gripper`` coordinates."""
        T = np.eye(4)
        T[:3, :3] = pin.rpy.rpyToMatrix(*self.rpy_rad)
        T[:3, 3] = self.offset_m
        shift = np.eye(4)
        shift[0, 3] = primary.a
        return T @ shift


REFERENCE_GRASP = Grasp()
