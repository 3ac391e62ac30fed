"""A scoop made in the tests: a spoon dipped into a bowl and carried out level, planned
through a few tip poses (no recording of a person; no data from the lab)."""

from __future__ import annotations

import numpy as np

from planner.containers import Container
from planner.demonstration import DEFAULT_TASK, Demonstration, DemonstrationTask, JointRecording
from planner.motion import MotionOptions, plan_through_poses
from planner.presets import get_tool_preset
from planner.robot import START_CONFIGURATION, TABLE_Z_M, BaxterLeftArm
from planner.se3 import invert, pose_from_xyz_yaw
from planner.tools import Tool

RATE_HZ = 100.0


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.eye(4)
    R[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    return R


def scoop_tip_poses(
    tool: Tool, T_world_gripper0: np.ndarray, passive: Container, T_world_passive: np.ndarray
) -> np.ndarray:
    """Tip poses (K, 4, 4) of a scoop: over the bowl, tilted tip-down (handle up over the
    rim), into the contents, along the floor, up out of the bowl levelling it (the handle
    stays above the rim: the bowl 10° from level just above the rim), then away
    level."""
    T_tip0 = T_world_gripper0 @ tool.T_gripper_tip
    forward = T_tip0[:3, 0].copy()
    forward[2] = 0.0
    forward /= np.linalg.norm(forward)
    centre = T_world_passive[:3, 3]
    floor = passive.wall_m + 0.015
    dip = np.radians(50.0)

    def pose(offset: float, z: float, tilt: float) -> np.ndarray:
        T = T_tip0 @ _rot_y(tilt)
        T[:3, 3] = centre + offset * forward + np.array([0.0, 0.0, z])
        return T

    return np.array(
        [
            pose(0.0, passive.h + 0.08, 0.0),
            pose(0.01, passive.h + 0.03, dip),
            pose(0.02, floor, dip),
            pose(-0.02, floor, dip),
            pose(-0.02, passive.h + 0.01, 0.2 * dip),
            pose(-0.08, passive.h + 0.10, 0.0),
        ]
    )


def make_scoop(
    arm: BaxterLeftArm,
    passive_xy: tuple[float, float] = (0.85, 0.35),
    declare_tool: bool = True,
    tool: Tool | None = None,
) -> Demonstration:
    """A demonstration of scooping from the default bowl with the spoon preset."""
    tool = tool or get_tool_preset("spoon").tool
    passive = DEFAULT_TASK.passive
    T_world_passive = pose_from_xyz_yaw(*passive_xy, TABLE_Z_M, 0.0)
    q0 = START_CONFIGURATION
    T0 = arm.fk(q0)
    T_tips = scoop_tip_poses(tool, T0, passive, T_world_passive)
    goals = T_tips @ invert(tool.T_gripper_tip)[None]
    path = plan_through_poses(arm, q0, goals, MotionOptions(reroute_attempts=0))
    assert path.converged, path.message
    Q = path.q
    n = len(Q)
    recording = JointRecording(
        time_s=1000.0 + np.arange(n) / RATE_HZ,
        q_left=Q,
        q_right=np.zeros((n, 7)),
        gripper_left=np.full(n, 0.0),
        gripper_right=np.full(n, 100.0),
    )
    task = DemonstrationTask(
        primary=DEFAULT_TASK.primary,
        passive=passive,
        grasp=DEFAULT_TASK.grasp,
        tool=tool if declare_tool else None,
    )
    return Demonstration(
        name="test_scoop", recording=recording, T_world_passive=T_world_passive, task=task
    )
