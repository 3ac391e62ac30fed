"""Inverse kinematics for the start gizmo: move the held primary, the arm follows.

Uses the planner's own resolved-rate tracker (:func:`planner.motion.track_pose_sequence`,
damped least squares with joint-limit saturation) on a single goal pose, so the start the
scene offers is one the planner can reach within the same limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.motion import track_pose_sequence
from planner.robot import BaxterLeftArm
from planner.se3 import invert, log6

__all__ = ["StartSolution", "solve_start"]

POSITION_TOL_M = 1e-3
ROTATION_TOL_RAD = 1e-2
ITERATIONS = 300


@dataclass(frozen=True)
class StartSolution:
    """Attributes:
    q: Joints reached (7,) [rad], inside the joint limits.
    position_error_m: Distance left to the goal tool position [m].
    rotation_error_rad: Rotation left to the goal tool orientation [rad].
    """

    q: np.ndarray
    position_error_m: float
    rotation_error_rad: float

    @property
    def reached(self) -> bool:
        return (
            self.position_error_m <= POSITION_TOL_M and self.rotation_error_rad <= ROTATION_TOL_RAD
        )


def solve_start(
    arm: BaxterLeftArm, q_seed: np.ndarray, T_world_gripper: np.ndarray
) -> StartSolution:
    """Joints that put the tool at ``T_world_gripper`` (4, 4), starting from ``q_seed`` (7,)."""
    Q, _ = track_pose_sequence(
        arm, q_seed, np.asarray(T_world_gripper)[None], iterations=ITERATIONS
    )
    q = Q[0]
    T_reached = arm.fk(q)
    error = log6(invert(T_reached) @ T_world_gripper)
    return StartSolution(
        q=q,
        position_error_m=float(np.linalg.norm(T_world_gripper[:3, 3] - T_reached[:3, 3])),
        rotation_error_rad=float(np.linalg.norm(error[3:])),
    )
