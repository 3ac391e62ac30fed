"""Plans out of the process: a JSON document and a Baxter playback CSV.

The CSV is the recorder layout of REFERENCE §4 (what Rethink's
``joint_trajectory_file_playback.py`` plays): the planned left-arm path, time-parametrised so
that no joint exceeds a fraction of its velocity limit and resampled at 100 Hz, the right arm
and both grippers held at the demonstration's first recorded values.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from planner.defaults import PLAYBACK_RATE_HZ, PLAYBACK_SPEED_FRACTION
from planner.demonstration import JointRecording, container_to_json, format_joint_angles
from planner.robot import VELOCITY_LIMIT
from planner.se3 import quat_wxyz
from planner.transfer import Plan

__all__ = ["plan_recording", "plan_to_csv", "plan_to_dict", "pose_to_dict", "time_parametrize"]


def row_times(q: np.ndarray, speed_fraction: float = PLAYBACK_SPEED_FRACTION) -> np.ndarray:
    """Time of each row (M,) of a joint path (M, 7) [s] when every step lasts as long as its
    slowest joint needs at ``speed_fraction`` of the velocity limit."""
    q = np.asarray(q, dtype=float)
    if len(q) < 2:
        return np.zeros(len(q))
    dt = np.max(np.abs(np.diff(q, axis=0)) / (speed_fraction * VELOCITY_LIMIT), axis=1)
    return np.r_[0.0, np.cumsum(np.maximum(dt, 1e-6))]


def time_parametrize(
    q: np.ndarray,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
    rate_hz: float = PLAYBACK_RATE_HZ,
) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and joints (T, 7) resampled at ``rate_hz`` along the joint path (M, 7).

    The path is paced by :func:`row_times`, so the robot moves at a safe pace whatever the
    planner's step size.
    """
    q = np.asarray(q, dtype=float)
    if len(q) == 1:
        return np.zeros(1), q.copy()
    t_knots = row_times(q, speed_fraction)
    t = np.arange(0.0, t_knots[-1] + 1e-9, 1.0 / rate_hz)
    if t[-1] < t_knots[-1]:
        t = np.r_[t, t_knots[-1]]
    Q = np.column_stack([np.interp(t, t_knots, q[:, j]) for j in range(7)])
    return t, Q


def recording_from_joint_path(
    q: np.ndarray, template: JointRecording, speed_fraction: float = PLAYBACK_SPEED_FRACTION
) -> JointRecording:
    """A joint path (M, 7) as a 100 Hz recording whose right arm and grippers come from
    ``template``'s first row (a single-row path is held for one sample)."""
    t, Q = time_parametrize(q, speed_fraction)
    if len(t) < 2:  # the recorder layout needs two samples
        t, Q = np.array([0.0, 0.01]), np.repeat(Q[:1], 2, axis=0)
    n = len(t)
    return JointRecording(
        time_s=t,
        q_left=Q,
        q_right=np.repeat(np.asarray(template.q_right[:1]), n, axis=0),
        gripper_left=np.full(n, float(template.gripper_left[0])),
        gripper_right=np.full(n, float(template.gripper_right[0])),
    )


def plan_recording(
    plan: Plan, template: JointRecording, speed_fraction: float = PLAYBACK_SPEED_FRACTION
) -> JointRecording:
    """The plan as a recording whose right arm and grippers come from ``template``'s first row."""
    return recording_from_joint_path(plan.q, template, speed_fraction)


def plan_to_csv(
    plan: Plan, template: JointRecording, speed_fraction: float = PLAYBACK_SPEED_FRACTION
) -> str:
    return format_joint_angles(plan_recording(plan, template, speed_fraction))


def pose_to_dict(T: np.ndarray) -> dict[str, list[float]]:
    """``{"position": [x, y, z] [m], "wxyz": [w, x, y, z]}`` of a pose (4, 4)."""
    return {
        "position": [float(v) for v in T[:3, 3]],
        "wxyz": [float(v) for v in quat_wxyz(T[:3, :3])],
    }


def plan_to_dict(plan: Plan, include_path: bool = True) -> dict[str, Any]:
    """JSON-ready document of a plan with a top-level ``report``."""
    r = plan.report
    inst = plan.instance
    doc: dict[str, Any] = {
        "method": plan.method.value,
        "report": {**dataclasses.asdict(r), "colliding_steps": list(r.colliding_steps)},
        "instance": {
            "primary": container_to_json(inst.primary),
            "passive": container_to_json(inst.passive),
            "T_world_passive": np.asarray(inst.T_world_passive).tolist(),
        },
        "T_primary_cframe": plan.T_primary_cframe.tolist(),
        "T_world_passive_cframe": plan.T_world_passive_cframe.tolist(),
        "T_gripper_primary": plan.T_gripper_primary.tolist(),
        "guiding_poses": [pose_to_dict(T) for T in plan.guiding_T_world_gripper],
    }
    if include_path:
        doc["path"] = {
            "q": plan.q.tolist(),
            "gripper_position": plan.T_world_gripper[:, :3, 3].tolist(),
            "cframe_position": plan.T_world_primary_cframe[:, :3, 3].tolist(),
            "tilt_deg": plan.checks.tilt_deg.tolist(),
            "inside_rim": plan.checks.inside_rim.tolist(),
            "segment": plan.segment.tolist(),
        }
    return doc
