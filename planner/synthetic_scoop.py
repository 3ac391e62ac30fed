"""The keyframes and the checks of a synthetic scoop (used by :mod:`planner.synthetic`).

A person's scoop as the lab's real scooping recordings do it (REFERENCE §4): the arm starts
in the pours' configuration with the last wrist joint a quarter turn further (the lab's
scooping start, where gripper +y is world up), a spoon already in the hand with its handle
along the approach axis (gripper +z) and its bowl opening along gripper +y, level. The hand
carries it above the passive, rolls the spoon about its handle so that the bowl's opening
faces sideways (the tool's −x axis then tilts 135–150° from vertical, inside the 97–158° of
the real scoops) and pitches the handle down, dips the tip below the rim inside the wall to
just above the bottom (the gripper itself 5–6 cm above the passive's base and 4–7 cm from
its axis, inside the 4.5–6.7 cm and 3–9 cm of real scoops), rolls the bowl back up
through the contents while drawing it towards the hand, lifts it out level and carries it
back near the start level.

Frames: ``T_world_gripper`` built from a heading ψ (the handle's direction in the x-y plane),
a pitch p (handle below horizontal) and a roll φ about the handle (φ > 0 turns the opening
to the right of the handle) [rad].
"""

from __future__ import annotations

import math
from dataclasses import replace

import fcl
import numpy as np
import pinocchio as pin

from planner.collision import ContainerCollider
from planner.containers import Container
from planner.errors import PlannerError
from planner.robot import START_CONFIGURATION, TABLE_Z_M, load_left_arm
from planner.se3 import exp6, sclerp
from planner.tools import Tool, spoon_tool

__all__ = [
    "SCOOP_SPOON",
    "SCOOP_START_CONFIGURATION",
    "check_scoop_motion",
    "scoop_keyframes",
    "tool_held_opening_up",
]

# The lab's scooping start (its Scoop folder's config.json): the pours' configuration except
# the last wrist joint, a quarter turn further [rad].
SCOOP_START_CONFIGURATION = np.r_[START_CONFIGURATION[:6], 1.0297]

# Clearance of the spoon from the passive's walls and bottom at the deepest point [m].
_BOTTOM_CLEARANCE_M = (0.004, 0.008)
_WALL_MARGIN_M = 0.004  # the gripper origin below the rim stays this far inside the wall [m]


def tool_held_opening_up(tool: Tool) -> Tool:
    """``tool`` held by the end of its handle, handle along gripper +z, bowl opening along
    gripper +y (world up in :data:`SCOOP_START_CONFIGURATION`)."""
    # Tool frame axes in gripper coordinates: x (towards the tip) = +z, z (opening) = +y.
    R = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    a, h, length = tool.bowl.a, tool.bowl.h, tool.handle_length_m
    # The handle's end, tool point (−a − L, 0, h), sits at the gripper origin.
    offset = R @ np.array([a + length, 0.0, -h])
    rpy = pin.rpy.matrixToRpy(R)
    return replace(
        tool,
        grip_offset_m=tuple(float(v) for v in offset),  # type: ignore[arg-type]
        grip_rpy_rad=tuple(float(v) for v in rpy),  # type: ignore[arg-type]
    )


# The shipped scoop's spoon: the spoon preset's bowl (4.4 × 3.2 cm, 1 cm deep), held 4.5 cm
# behind its bowl (only the handle beyond the fingers counts): the tip is 8.9 cm ahead of
# the gripper, short enough for the gripper to come down to the rim as in real scoops.
SCOOP_SPOON = tool_held_opening_up(
    spoon_tool(
        Container(0.022, 0.016, 2.0, 0.01, wall_m=0.0015),
        handle_length_m=0.045,
        handle_width_m=0.012,
        note="a tablespoon held 4.5 cm behind its bowl",
    )
)


def gripper_rotation(heading: float, pitch: float, roll: float) -> np.ndarray:
    """``R_world_gripper`` (3, 3): handle (gripper z) along ``heading``, ``pitch`` below
    horizontal, rolled by ``roll`` about itself from the opening-up attitude [rad]."""
    ch, sh, cp, sp = math.cos(heading), math.sin(heading), math.cos(pitch), math.sin(pitch)
    z = np.array([cp * ch, cp * sh, -sp])
    y0 = np.array([sp * ch, sp * sh, cp])
    x0 = np.cross(y0, z)
    spin = exp6(np.r_[0.0, 0.0, 0.0, roll * z])[:3, :3]
    return spin @ np.column_stack([x0, y0, z])


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def scoop_keyframes(
    tool: Tool,
    passive: Container,
    T_world_passive: np.ndarray,
    q_start: np.ndarray,
    rng: np.random.Generator,
) -> tuple[list[np.ndarray], list[float], list[bool]]:
    """Gripper keyframes (4, 4), the duration into each [s] (the first: a hold), and whether
    the move into each must be straight (inside or just above the passive: no sideways bow,
    no wobble)."""
    arm = load_left_arm()
    T_start = arm.fk(np.asarray(q_start)).copy()
    T_gripper_tip = tool.T_gripper_tip
    reach = float(np.linalg.norm(T_gripper_tip[:3, 3]))
    vertices = tool.mesh_arrays()[0]
    T_gripper_tool = tool.T_gripper_tool
    base = T_world_passive[:3, 3]
    up = np.array([0.0, 0.0, 1.0])
    rim_z = base[2] + passive.h
    bottom_z = base[2] + passive.wall_m

    def lowest_below_tip(R: np.ndarray) -> float:
        """How far the tool's lowest point lies below its tip, held at ``R`` [m]."""
        pts = (R @ (T_gripper_tool[:3, :3] @ vertices.T + T_gripper_tool[:3, 3:4])).T
        tip = R @ T_gripper_tip[:3, 3]
        return float(tip[2] - pts[:, 2].min())

    def with_tip(R: np.ndarray, tip: np.ndarray) -> np.ndarray:
        return _pose(R, tip - R @ T_gripper_tip[:3, 3])

    # The handle points ahead as at the start, the wrist turned a little towards the
    # passive (15–30°, as the sideways pours do; more runs the wrist pitch into its limit).
    heading = math.atan2(T_start[1, 2], T_start[0, 2]) - math.radians(rng.uniform(15.0, 30.0))
    u = np.array([math.cos(heading), math.sin(heading), 0.0])

    # Deepest point: opening turned to the right, handle pitched down, the tip past the
    # centre (the gripper, a reach behind it, stays inside the wall) and the tool's lowest
    # point just above the bottom.
    roll_dip = math.radians(rng.uniform(52.0, 64.0))
    gripper_height = rng.uniform(0.052, 0.062)  # above the passive's base [m]
    clearance = rng.uniform(*_BOTTOM_CLEARANCE_M)
    tip_xy = base + rng.uniform(0.03, 0.04) * u
    pitch = math.radians(30.0)
    for _ in range(6):  # the lowest point depends a little on the pitch: iterate
        R_dip = gripper_rotation(heading, pitch, roll_dip)
        tip_z = bottom_z + clearance + lowest_below_tip(R_dip)
        pitch = math.asin(np.clip((base[2] + gripper_height - tip_z) / reach, 0.05, 0.95))
    R_dip = gripper_rotation(heading, pitch, roll_dip)
    tip_dip = np.r_[tip_xy[:2], bottom_z + clearance + lowest_below_tip(R_dip)]
    T_dip = with_tip(R_dip, tip_dip)

    # Just above: the same attitude with the tool's lowest point 2–4 cm above the rim.
    lift_in = rim_z + rng.uniform(0.02, 0.04) - (tip_dip[2] - lowest_below_tip(R_dip))
    T_tipped = with_tip(R_dip, tip_dip + lift_in * up)
    # Above the passive: level, the tip over the dip point, 6–9 cm above the rim.
    R_level = gripper_rotation(heading, math.radians(rng.uniform(-4.0, 2.0)), 0.0)
    T_above = with_tip(R_level, np.r_[tip_xy[:2], rim_z + rng.uniform(0.06, 0.09)])
    T_approach = sclerp(T_start, T_above, 0.5)
    T_approach[2, 3] += rng.uniform(0.03, 0.05)

    # The scoop: roll the bowl back up through the contents, drawing it towards the hand
    # (the level handle reaches farther back: the tip stays 2 cm or more past the centre).
    pitch_mid = 0.6 * pitch
    R_mid = gripper_rotation(heading, pitch_mid, 0.45 * roll_dip)
    tip_mid = base + rng.uniform(0.025, 0.033) * u
    # The hand rises a little as the bowl turns up (the tool never lower than at the dip).
    tip_mid[2] = max(
        base[2] + gripper_height + rng.uniform(0.003, 0.008) - reach * math.sin(pitch_mid),
        bottom_z + clearance + lowest_below_tip(R_mid),
    )
    T_mid = with_tip(R_mid, tip_mid)
    pitch_end = math.radians(rng.uniform(2.0, 5.0))
    R_end = gripper_rotation(heading, pitch_end, math.radians(rng.uniform(-4.0, 2.0)))
    tip_end = base + rng.uniform(0.02, 0.026) * u
    # The bowl comes up level with its bottom 1–2 cm under the rim (in the contents).
    tip_end[2] = rim_z - rng.uniform(0.01, 0.02) + lowest_below_tip(R_end)
    T_end = with_tip(R_end, tip_end)
    # Lift it out level until its lowest point is 4–6 cm above the rim, then carry it home.
    T_out = T_end.copy()
    T_out[2, 3] += rim_z + rng.uniform(0.04, 0.06) - (tip_end[2] - lowest_below_tip(R_end))
    R_carry = gripper_rotation(
        0.5 * (heading + math.atan2(T_start[1, 2], T_start[0, 2])), math.radians(-2.0), 0.0
    )
    p_carry = 0.5 * (T_out[:3, 3] + T_start[:3, 3]) + rng.uniform(0.04, 0.07) * up
    T_carry = _pose(R_carry, p_carry)
    T_back = T_start.copy()
    T_back[:3, 3] += rng.normal(0.0, 0.01, size=3)
    # Each keyframe with the duration of the move into it [s] and whether that move is
    # straight (inside or just above the passive).
    moves = [
        (T_start, rng.uniform(0.6, 1.2), False),  # hold at the start
        (T_approach, rng.uniform(1.4, 2.0), False),  # carry the spoon towards the passive
        (T_above, rng.uniform(1.2, 1.8), False),  # slow down above it
        (T_tipped, rng.uniform(0.9, 1.3), True),  # bowl on its side, handle pitched down
        (T_dip, rng.uniform(1.0, 1.4), True),  # dip to the bottom
        (T_mid, rng.uniform(0.7, 1.0), True),  # scoop: roll the bowl up through the contents
        (T_end, rng.uniform(0.7, 1.0), True),  # level, at the contents' surface
        (T_out, rng.uniform(0.9, 1.3), True),  # lift out level
        (T_carry, rng.uniform(1.4, 2.0), False),  # carry away level
        (T_back, rng.uniform(1.2, 1.8), False),  # back near the start
        (T_back, rng.uniform(0.5, 1.0), False),  # settle
    ]
    frames, durations, straight = (list(column) for column in zip(*moves, strict=True))
    return frames, durations, straight


def check_scoop_motion(
    name: str,
    tool: Tool,
    passive: Container,
    T_world_passive: np.ndarray,
    T_world_gripper: np.ndarray,
) -> None:
    """Refuse a generated scoop whose tool touches the passive's walls or bottom or the
    table, or whose gripper goes below the rim outside the opening.

    Raises:
        PlannerError: Naming the demonstration and the first bad row.
    """
    vertices, faces = tool.mesh_arrays()
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(faces))
    model.addSubModel(np.asarray(vertices), np.asarray(faces))
    model.endModel()
    held = fcl.CollisionObject(model, fcl.Transform())
    bowl = ContainerCollider(passive)
    bowl.set_pose(T_world_passive)
    request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
    T_world_tool = T_world_gripper @ tool.T_gripper_tool
    T_passive_world = np.linalg.inv(T_world_passive)
    for i, T in enumerate(T_world_tool):
        held.setTransform(fcl.Transform(T[:3, :3], T[:3, 3]))
        if fcl.collide(held, bowl.object, request, fcl.CollisionResult()) > 0:
            raise PlannerError(f"{name}: the synthetic scoop's tool hits the passive at row {i}")
        lowest = float(np.min(T[2, :3] @ vertices.T) + T[2, 3])
        if lowest <= TABLE_Z_M:
            raise PlannerError(f"{name}: the synthetic scoop's tool reaches the table at row {i}")
        g = T_passive_world @ T_world_gripper[i][:, 3]
        if g[2] < passive.h + _WALL_MARGIN_M:
            inner = Container(
                passive.a - passive.wall_m - _WALL_MARGIN_M,
                passive.b - passive.wall_m - _WALL_MARGIN_M,
                passive.n,
                passive.h,
            )
            if not inner.inside_opening(g[:2]):
                raise PlannerError(
                    f"{name}: the synthetic scoop's gripper goes below the rim outside the "
                    f"opening at row {i}"
                )
