"""The tool a scoop recording implies when its ``task.json`` declares none (the lab's
recordings): :func:`estimate_tool`."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planner.demonstration import Demonstration
from planner.presets import get_tool_preset
from planner.se3 import invert
from planner.tools import MAX_HANDLE_M, Tool, ToolShape

__all__ = ["ESTIMATE_BOWL_PRESET", "TIP_FLOOR_CLEARANCE_M", "estimate_tool"]

# The estimated tip sits this far above the cavity's floor at the deepest point [m]: a tip on
# the floor itself would count as touching it.
TIP_FLOOR_CLEARANCE_M = 0.01
# The estimated tool's bowl is this preset's (the recordings do not say which tool was held).
ESTIMATE_BOWL_PRESET = "spoon"
# The gripper counts as near the passive (for the deepest point of a scoop) within this
# horizontal distance of its rim [m].
_NEAR_M = 0.15
_ESTIMATE_ROUNDS = 8


def estimate_tool(demo: Demonstration, T_world_gripper: np.ndarray) -> Tool:
    """The tool a scoop recording (N, 4, 4) implies, when ``task.json`` declares none.

    * The tip: the point fixed to the gripper that lies :data:`TIP_FLOOR_CLEARANCE_M` above
      the centre of the passive's cavity floor at the deepest point of the scoop — the row
      where that point is lowest, among the rows with the gripper within :data:`_NEAR_M` of
      the passive's rim (found from the row where the gripper is lowest, a few rounds).
    * The bowl's axis: the gripper-frame direction of world up averaged over the carry (the
      rows after the tip, so placed, is back above the rim) — a person carries a scoop level;
      over the rows before the dip if it never gets out.
    * The bowl: the :data:`ESTIMATE_BOWL_PRESET` preset's; the handle: from the bowl's back
      rim towards the gripper's origin, as long as that is (at most the longest handle).

    The tool says ``estimated`` and how, in its ``note``.
    """
    passive = demo.task.passive
    T_W_Bs = np.asarray(demo.T_world_passive, dtype=float)
    T = np.asarray(T_world_gripper, dtype=float)
    g = (T[:, :, 3] @ invert(T_W_Bs).T)[:, :3]  # gripper origin in the passive frame
    near = np.hypot(g[:, 0], g[:, 1]) <= passive.rim_radius_m + _NEAR_M
    rows = np.flatnonzero(near) if near.any() else np.arange(len(T))
    deepest = int(rows[np.argmin(g[rows, 2])])
    target = T_W_Bs @ np.array([0.0, 0.0, passive.wall_m + TIP_FLOOR_CLEARANCE_M, 1.0])
    # The tip is where the target is at the deepest row; the deepest row is where the tip
    # (not the gripper) is lowest: a few rounds of both settle them.
    for _ in range(_ESTIMATE_ROUNDS):
        tip_gripper = (invert(T[deepest]) @ target)[:3]
        tip_local = ((T @ np.r_[tip_gripper, 1.0]) @ invert(T_W_Bs).T)[:, :3]
        lowest = int(rows[np.argmin(tip_local[rows, 2])])
        if lowest == deepest:
            break
        deepest = lowest
    tip_gripper = (invert(T[deepest]) @ target)[:3]
    tip_local = ((T @ np.r_[tip_gripper, 1.0]) @ invert(T_W_Bs).T)[:, :3]
    out = np.flatnonzero(tip_local[deepest:, 2] >= passive.h)
    carry = np.arange(deepest + int(out[0]), len(T)) if len(out) else np.arange(deepest)
    if len(carry) == 0:
        carry = np.arange(len(T))
    up = T[carry, 2, :3]  # world +Z in gripper coordinates: the rows of R_world_gripper's z
    axis = up.mean(axis=0)
    axis /= np.linalg.norm(axis)

    bowl = get_tool_preset(ESTIMATE_BOWL_PRESET).tool.bowl
    x = tip_gripper - float(tip_gripper @ axis) * axis  # from the grip towards the tip
    if float(np.linalg.norm(x)) < 1e-6:
        x = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(axis, x), axis])
    origin = tip_gripper - R @ np.array([bowl.a, 0.0, bowl.h])
    back = origin + R @ np.array([-bowl.a, 0.0, bowl.h])
    handle = float(np.clip(back @ x, 0.0, MAX_HANDLE_M))
    t = np.asarray(demo.recording.time_s, dtype=float)
    note = (
        f"tip {100 * np.linalg.norm(tip_gripper):.1f} cm from the fingers, put "
        f"{100 * TIP_FLOOR_CLEARANCE_M:.0f} cm above the centre of the passive's floor at the "
        f"deepest point ({t[deepest] - t[0]:.1f} s); bowl level as carried after the scoop "
        f"({len(carry)} rows); bowl of the '{ESTIMATE_BOWL_PRESET}' preset"
    )
    rpy = tuple(float(v) for v in pin.rpy.matrixToRpy(R))
    return Tool(
        ToolShape.SPOON,
        bowl,
        handle,
        get_tool_preset(ESTIMATE_BOWL_PRESET).tool.handle_width_m,
        grip_offset_m=tuple(float(v) for v in origin),  # type: ignore[arg-type]
        grip_rpy_rad=rpy,  # type: ignore[arg-type]
        estimated=True,
        note=note,
    )
