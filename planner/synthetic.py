"""Synthetic kinesthetic pouring demonstrations in the Rethink recorder format.

The project has no recordings of its own, so it ships demonstrations generated here. Each is
built like a person's pour (REFERENCE §4): the container is already in the hand (side grasp,
tool z horizontal); the hand accelerates towards the passive container over a slight arc,
slows down above it, tilts the container until its lip hangs over the opening (95–115° from
vertical), pauses while pouring, tilts back and returns near the start. Timing follows
minimum-jerk profiles with randomised durations; a small smooth tremor (≈1 mm, ≈0.3°) rides
on top. The tool trajectory is sampled at 100 Hz and turned into joints by the project's own
resolved-rate tracker, then checked against the joint limits. Everything is reproducible
from the seed.

A scoop (``task=TaskKind.SCOOP``) is built the same way from the keyframes of
:mod:`planner.synthetic_scoop`: approach above the passive, dip the spoon's tip to its bottom,
roll the bowl up through the contents, lift it out level and carry it back level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from planner.collision import PairChecker
from planner.containers import Container
from planner.demonstration import Demonstration, DemonstrationTask, JointRecording
from planner.errors import PlannerError
from planner.grasp import REFERENCE_GRASP, Grasp
from planner.motion import MotionOptions, track_pose_sequence
from planner.robot import START_CONFIGURATION, TABLE_Z_M, load_left_arm
from planner.se3 import exp6, invert, log6, pose_from_xyz_yaw, sclerp
from planner.synthetic_scoop import (
    SCOOP_SPOON,
    SCOOP_START_CONFIGURATION,
    check_scoop_motion,
    scoop_keyframes,
)
from planner.tasks import TaskKind
from planner.tools import Tool

__all__ = ["SHIPPED_SPECS", "SyntheticSpec", "synthesize_demonstration"]

# Inverse kinematics settings of the generator, fixed here so that tuning the planner's
# defaults does not change the shipped demonstrations.
SYNTHESIS_MOTION = MotionOptions(
    gain=1.0,
    damping=0.02,
    limit_margin_rad=0.01,
    nullspace_gain=0.05,
    nullspace_max_rad=0.01,
    nullspace_power=4.0,
)

# Right arm parked where Baxter's tuck pose leaves it [rad]; held constant in the recording.
RIGHT_ARM_PARKED = np.array([-0.0809, -0.9948, 1.1857, 1.9404, -0.6699, 1.0304, 0.4988])


@dataclass(frozen=True)
class SyntheticSpec:
    """What to demonstrate.

    Attributes:
        name: Folder name of the demonstration.
        primary: Held container.
        passive: Receiving container.
        passive_xy_yaw: Passive base pose on the table (x [m], y [m], yaw [rad]).
        seed: Seed of every random choice.
        description: One line for ``task.json``.
        grasp: How the primary is held.
        q_start: Start configuration [rad].
        gripper_left: Constant left-gripper reading (% open) while holding.
        lip_clearance_m: Range of the lip's height above the passive's rim at full tilt [m].
        lip_offset_m: Range of the lip's offset from the opening's centre towards the
            robot at full tilt [m].
        pour_side: ``None``: roll the wrist so that the lip swings towards the passive (the
            first two demonstrations). ``+1`` / ``−1``: the passive stands ahead of the
            hand and the person rolls the wrist to the left / right, pouring from the side
            of the container, a quarter turn from the fingers (as in real recordings,
            REFERENCE §4), after a quick approach that starts tilting before the lip is over
            the opening.
        task: Pour (``primary`` poured into ``passive``) or scoop (``tool`` scooped
            through ``passive``; ``primary`` is then unused but kept in ``task.json``).
        tool: The scooping tool (scoops only).
        wobble_deg: Spread of the wrist's wander on long moves [deg] (a scoop carries its
            bowl level, so it wanders less).
    """

    name: str
    primary: Container
    passive: Container
    passive_xy_yaw: tuple[float, float, float]
    seed: int
    description: str = ""
    grasp: Grasp = REFERENCE_GRASP
    q_start: tuple[float, ...] = tuple(START_CONFIGURATION)
    gripper_left: float = 31.5
    lip_clearance_m: tuple[float, float] = (0.04, 0.07)
    lip_offset_m: tuple[float, float] = (0.015, 0.045)
    pour_side: int | None = None
    task: TaskKind = TaskKind.POUR
    tool: Tool | None = None
    wobble_deg: float = 6.0

    def __post_init__(self) -> None:
        if self.pour_side not in (None, 1, -1):
            raise PlannerError(f"pour_side must be None, 1 or -1, got {self.pour_side!r}")
        if (self.task is TaskKind.SCOOP) != (self.tool is not None):
            raise PlannerError("a scoop needs a tool, and only a scoop has one")


# The containers of most shipped demonstrations: a tomato soup can poured into a bowl [m].
SOUP_CAN = Container(0.0325, 0.0325, 2.0, 0.10)
BOWL = Container(0.08, 0.08, 2.0, 0.055)


def _shipped(
    number: int, slug: str, passive_xy_yaw: tuple[float, float, float], what: str
) -> SyntheticSpec:
    """Shipped demonstration ``demo<number>_<slug>``: the soup can and the bowl, seeded with
    its number, described as "Synthetic demonstration #<number>: <what>"."""
    return SyntheticSpec(
        name=f"demo{number}_{slug}",
        primary=SOUP_CAN,
        passive=BOWL,
        passive_xy_yaw=passive_xy_yaw,
        seed=number,
        description=f"Synthetic demonstration #{number}: {what}",
    )


def _poured_sideways(
    number: int, side: int, passive_xy_yaw: tuple[float, float, float]
) -> SyntheticSpec:
    """The soup can into a bowl ahead of the hand, the wrist rolled left (``side`` +1) or
    right (−1)."""
    roll = "left" if side == 1 else "right"
    what = (
        "soup can into a bowl ahead of the hand, poured sideways "
        f"(wrist rolled {roll}) after a quick approach"
    )
    spec = _shipped(number, f"soup_can_bowl_side_{roll}", passive_xy_yaw, what)
    return replace(spec, lip_clearance_m=(0.025, 0.06), pour_side=side)


SHIPPED_SPECS: dict[str, SyntheticSpec] = {
    spec.name: spec
    for spec in (
        _shipped(1, "soup_can_bowl", (0.82, 0.32, 0.0), "tomato soup can poured into a bowl"),
        replace(
            _shipped(2, "cracker_box_plate", (0.86, 0.22, 0.3), "cracker box poured onto a plate"),
            primary=Container(0.036, 0.082, 8.0, 0.214),
            passive=Container(0.129, 0.129, 2.0, 0.024),
            lip_clearance_m=(0.05, 0.08),
            lip_offset_m=(0.02, 0.06),
        ),
        _poured_sideways(3, 1, (1.02, 0.08, 0.0)),
        _poured_sideways(4, -1, (0.96, 0.3, 0.4)),
        replace(
            _shipped(
                5,
                "spoon_bowl_scoop",
                (0.92, 0.28, 0.0),
                "a spoon scooped through a bowl (dip to the bottom, roll the bowl up through "
                "the contents, lift it out and carry it away level)",
            ),
            q_start=tuple(SCOOP_START_CONFIGURATION),
            task=TaskKind.SCOOP,
            tool=SCOOP_SPOON,
            gripper_left=10.0,  # nearly closed on the spoon's 1.2 cm handle
            wobble_deg=2.0,
        ),
    )
}


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def _tremor(rng: np.random.Generator, t: np.ndarray, amplitude: float) -> np.ndarray:
    """Smooth band-limited noise (a few sines between 0.3 and 8 Hz) of RMS ≈ amplitude."""
    out = np.zeros_like(t)
    freqs = rng.uniform(0.3, 8.0, size=6)
    for f in freqs:
        out += np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) / math.sqrt(1.0 + f)
    return amplitude * out / max(1e-12, float(np.std(out)))


def _pour_scene(
    spec: SyntheticSpec,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What every pour's keyframes start from: the grasp ``T_gripper_primary``, the start
    pose ``T_world_gripper`` (4, 4 each), the passive's pose and the centre of its rim (3,)
    [m]."""
    grasp_T = spec.grasp.T_gripper_base(spec.primary)
    T_start = load_left_arm().fk(np.asarray(spec.q_start)).copy()
    x, y, yaw = spec.passive_xy_yaw
    T_world_passive = pose_from_xyz_yaw(x, y, TABLE_Z_M, yaw)
    rim_centre = T_world_passive[:3, 3] + np.array([0.0, 0.0, spec.passive.h])
    return grasp_T, T_start, T_world_passive, rim_centre


def _near(T_start: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The pose a hand returns to: ``T_start`` moved by about a centimetre."""
    T_back = T_start.copy()
    T_back[:3, 3] += rng.normal(0.0, 0.01, size=3)
    return T_back


def _keyframes(
    spec: SyntheticSpec, rng: np.random.Generator
) -> tuple[list[np.ndarray], list[float], list[bool]]:
    """Tool keyframes, the duration of the motion into each (the first has a hold), and
    whether the move into each must stay straight (no sideways bow, no wobble)."""
    if spec.tool is not None:
        x, y, yaw = spec.passive_xy_yaw
        T_world_passive = pose_from_xyz_yaw(x, y, TABLE_Z_M, yaw)
        return scoop_keyframes(
            spec.tool, spec.passive, T_world_passive, np.asarray(spec.q_start), rng
        )
    if spec.pour_side is not None:
        frames, durations = _sideways_keyframes(spec, rng, spec.pour_side)
        return frames, durations, [False] * len(frames)
    grasp_T, T_start, T_world_passive, rim_centre = _pour_scene(spec)
    T_world_primary0 = T_start @ grasp_T
    # Pour by rolling the wrist about the horizontal approach axis (tool z).
    u = T_start[:3, 2].copy()
    u[2] = 0.0
    u /= np.linalg.norm(u)
    tilt = math.radians(rng.uniform(95.0, 115.0))
    # Roll so that the lip swings towards the passive, as a person pours.
    to_passive = T_world_passive[:3, 3] - T_world_primary0[:3, 3]
    towards = np.cross(u, [0.0, 0.0, 1.0])
    side = 1.0 if towards @ to_passive > 0 else -1.0
    towards *= side
    R0 = T_world_primary0[:3, :3]
    # The lip is the rim point facing the passive, fixed on the object.
    lip_dir_local = R0.T @ towards
    lip_dir_local[2] = 0.0
    lip_dir_local /= np.linalg.norm(lip_dir_local)
    radius = _rim_radius_along(spec.primary, lip_dir_local)
    lip_local = np.r_[radius * lip_dir_local[:2], spec.primary.h]

    def pose_with_lip_at(alpha: float, lip_world: np.ndarray) -> np.ndarray:
        """Tool pose with the container tilted by ``alpha`` and its lip at ``lip_world``."""
        R = exp6(np.r_[0.0, 0.0, 0.0, side * alpha * u])[:3, :3] @ R0
        T_world_primary = np.eye(4)
        T_world_primary[:3, :3] = R
        T_world_primary[:3, 3] = lip_world - R @ lip_local
        return T_world_primary @ invert(grasp_T)

    # Lip target: above the opening, a little off-centre towards the robot, clear of the rim.
    toward_robot = -T_world_passive[:3, 3].copy()
    toward_robot[2] = 0.0
    toward_robot /= np.linalg.norm(toward_robot)
    lip = rim_centre + rng.uniform(*spec.lip_offset_m) * toward_robot
    clearance = rng.uniform(*spec.lip_clearance_m)
    lip[2] += clearance
    up = np.array([0.0, 0.0, 1.0])
    # Upright above the passive, the container's bottom clears the passive's rim.
    z_above = max(rng.uniform(0.08, 0.13), spec.primary.h - clearance + rng.uniform(0.03, 0.05))
    T_above = pose_with_lip_at(0.0, lip + z_above * up + 0.03 * toward_robot)
    T_lift = sclerp(T_start, T_above, 0.5)
    T_lift[2, 3] += rng.uniform(0.03, 0.06)
    # Near the passive a person tilts in a few corrective stages while lowering the lip.
    corners = spec.primary.outline_points(64)

    # While tilting, the whole container stays a few centimetres above the passive's rim
    # (the first version kept 2 cm; people keep more, and taller containers need it).
    rim_clearance = rng.uniform(0.04, 0.06)

    def lift_needed(alpha: float) -> float:
        """Height of the lip above its target that keeps the whole container
        ``rim_clearance`` above the passive's rim at tilt ``alpha``."""
        R = exp6(np.r_[0.0, 0.0, 0.0, side * alpha * u])[:3, :3] @ R0
        lowest = float(np.min((corners - lip_local) @ R[2]))
        return max(0.0, rim_clearance - clearance - lowest)

    stages = [(0.1, 0.65), (0.45, 0.35), (0.8, 0.1), (1.0, 0.0)]
    T_tilting = [
        pose_with_lip_at(
            f * tilt,
            lip + max(h * z_above, lift_needed(f * tilt)) * up + rng.normal(0.0, 0.004, 3),
        )
        for f, h in stages
    ]
    T_hold = pose_with_lip_at(tilt + math.radians(rng.uniform(2.0, 5.0)), lip - 0.005 * up)
    T_untilt = pose_with_lip_at(0.5 * tilt, lip + max(0.4 * z_above, lift_needed(0.5 * tilt)) * up)
    T_away = pose_with_lip_at(0.0, lip + 1.2 * z_above * up + 0.05 * toward_robot)
    T_back = _near(T_start, rng)
    # Each keyframe with the duration of the move into it [s].
    moves = [
        (T_start, rng.uniform(0.6, 1.2)),  # hold at the start
        (T_lift, rng.uniform(1.4, 2.0)),  # lift and accelerate
        (T_above, rng.uniform(1.4, 2.0)),  # slow down above the passive
        (T_tilting[0], rng.uniform(0.7, 1.0)),  # lower, start tilting
        (T_tilting[1], rng.uniform(0.8, 1.2)),  # tilt
        (T_tilting[2], rng.uniform(0.8, 1.2)),  # tilt further, slowing
        (T_tilting[3], rng.uniform(0.8, 1.2)),  # reach the pour angle
        (T_hold, rng.uniform(1.8, 3.0)),  # pause while pouring
        (T_untilt, rng.uniform(1.2, 1.8)),  # tilt back
        (T_away, rng.uniform(1.0, 1.4)),  # lift away upright
        (T_back, rng.uniform(2.0, 3.0)),  # return
        (T_back, rng.uniform(0.5, 1.0)),  # settle
    ]
    frames, durations = (list(column) for column in zip(*moves, strict=True))
    return frames, durations, [False] * len(frames)


def _sideways_keyframes(
    spec: SyntheticSpec, rng: np.random.Generator, side: int
) -> tuple[list[np.ndarray], list[float]]:
    """Keyframes of a quick sideways pour (REFERENCE §4, what real recordings do).

    The hand carries the upright container quickly to the passive, yawing the wrist by
    15–35° on the way; the wrist then rolls about the horizontal approach axis to ``side``
    (+1 left, −1 right), so the lip is the rim point a quarter turn from the fingers. The lip
    comes in from the side of the passive it started on, already tilted 25–35° while outside
    the rim (below the default 40° pour threshold, so the recorded path pours in as real
    recordings do), passes 2–6 cm above the rim and pours at 89–114° (a pause at 2–5° more
    than 89–109°) before the container is
    tilted back and brought home. Durations are short and uneven: 8–12 s in all.
    """
    grasp_T, T_start, _, rim_centre = _pour_scene(spec)
    # People turn the wrist towards where they go: yaw about the vertical.
    T_yaw = pose_from_xyz_yaw(0.0, 0.0, 0.0, rng.uniform(-0.6, -0.25))
    R0 = T_yaw[:3, :3] @ (T_start @ grasp_T)[:3, :3]
    u = T_yaw[:3, :3] @ T_start[:3, 2]
    u[2] = 0.0
    u /= np.linalg.norm(u)
    # Rolling by +alpha about u lowers the rim point on the side u × z (the right, for u
    # pointing away from the robot): roll the other way to pour from the left.
    roll = -side
    lip_dir_world = roll * np.cross(u, [0.0, 0.0, 1.0])
    lip_dir_local = R0.T @ lip_dir_world
    lip_dir_local[2] = 0.0
    lip_dir_local /= np.linalg.norm(lip_dir_local)
    radius = _rim_radius_along(spec.primary, lip_dir_local)
    lip_local = np.r_[radius * lip_dir_local[:2], spec.primary.h]
    corners = spec.primary.outline_points(64)
    rim_clearance = rng.uniform(0.02, 0.035)

    def rotation(alpha: float) -> np.ndarray:
        return exp6(np.r_[0.0, 0.0, 0.0, roll * alpha * u])[:3, :3] @ R0

    def pose(alpha: float, lip_world: np.ndarray) -> np.ndarray:
        T_world_primary = np.eye(4)
        T_world_primary[:3, :3] = R = rotation(alpha)
        T_world_primary[:3, 3] = lip_world - R @ lip_local
        return T_world_primary @ invert(grasp_T)

    def lip_height(alpha: float, clearance: float) -> float:
        """Lip height above the passive's rim: ``clearance``, or more if another part of
        the container would come closer than ``rim_clearance`` to the rim plane."""
        lowest = float(np.min((corners - lip_local) @ rotation(alpha)[2]))
        return max(clearance, rim_clearance - lowest)

    up = np.array([0.0, 0.0, 1.0])
    # The lip comes in from where it starts: the passive's side facing the start pose.
    lip_start = (T_start @ grasp_T)[:3, :3] @ lip_local + (T_start @ grasp_T)[:3, 3]
    w = lip_start - rim_centre
    w[2] = 0.0
    w /= np.linalg.norm(w)
    r_rim = _rim_radius_along(spec.passive, w[:2])  # passive upright, yaw only matters for n≠2
    tilt = math.radians(rng.uniform(89.0, 109.0))
    t_outside = math.radians(rng.uniform(25.0, 35.0))
    clear = rng.uniform(*spec.lip_clearance_m)
    lip_begin = rim_centre + (r_rim + rng.uniform(0.003, 0.012)) * w
    lip_begin[2] += lip_height(t_outside, clear + rng.uniform(0.03, 0.05))
    lip_over = rim_centre + rng.uniform(0.5, 0.7) * r_rim * w
    lip_over[2] += lip_height(0.45 * tilt, clear + 0.01)
    lip_pour = rim_centre + rng.uniform(0.3, 0.75) * r_rim * w
    lip_pour[2] += lip_height(tilt, clear)
    T_above = pose(math.radians(rng.uniform(4.0, 12.0)), lip_begin + rng.uniform(0.05, 0.09) * up)
    T_approach = sclerp(T_start, T_above, 0.5)
    T_approach[2, 3] += rng.uniform(0.02, 0.05)
    T_begin = pose(t_outside, lip_begin)
    T_over = pose(0.45 * tilt, lip_over + rng.normal(0.0, 0.003, 3))
    T_pour = pose(tilt, lip_pour)
    T_hold = pose(tilt + math.radians(rng.uniform(2.0, 5.0)), lip_pour - 0.004 * up)
    T_untilt = pose(0.3 * tilt, lip_pour + lip_height(0.3 * tilt, clear + 0.04) * up)
    T_away = pose(0.0, lip_pour + rng.uniform(0.12, 0.18) * up + 0.08 * w)
    T_back = _near(T_start, rng)
    # Each keyframe with the duration of the move into it [s].
    moves = [
        (T_start, rng.uniform(0.3, 0.8)),  # hold at the start
        (T_approach, rng.uniform(0.8, 1.2)),  # quick move towards the passive
        (T_above, rng.uniform(0.8, 1.2)),  # slowing down beside it
        (T_begin, rng.uniform(0.5, 0.8)),  # lower, tilting on the way in
        (T_over, rng.uniform(0.4, 0.7)),  # over the opening
        (T_pour, rng.uniform(0.4, 0.7)),  # pour angle
        (T_hold, rng.uniform(1.0, 3.0)),  # pause while pouring
        (T_untilt, rng.uniform(0.8, 1.2)),  # tilt back
        (T_away, rng.uniform(0.8, 1.2)),  # lift away upright
        (T_back, rng.uniform(1.4, 2.2)),  # return
        (T_back, rng.uniform(0.3, 0.6)),  # settle
    ]
    frames, durations = (list(column) for column in zip(*moves, strict=True))
    return frames, durations


def _rim_radius_along(container: Container, direction_local: np.ndarray) -> float:
    """Distance from the axis to the rim along a direction of the base's x-y plane [m]."""
    s = math.atan2(direction_local[1], direction_local[0])
    c, si = math.cos(s), math.sin(s)
    n = container.n
    # Radius of |x/a|^n + |y/b|^n = 1 along the direction (cos s, sin s).
    return float((abs(c / container.a) ** n + abs(si / container.b) ** n) ** (-1.0 / n))


def synthesize_demonstration(spec: SyntheticSpec) -> Demonstration:
    """Generate the demonstration ``spec`` describes (deterministic in ``spec.seed``).

    Raises:
        PlannerError: when the generated motion would leave the joint limits or could not
            be tracked to 1 mm (then change the spec, e.g. the passive's pose).
    """
    rng = np.random.default_rng(spec.seed)
    arm = load_left_arm()
    frames, durations, straight = _keyframes(spec, rng)
    rate_hz = 100.0
    pieces: list[np.ndarray] = [np.repeat(frames[0][None], int(durations[0] * rate_hz), axis=0)]
    for k in range(1, len(frames)):
        count = max(2, round(durations[k] * rate_hz))
        s = _min_jerk(np.arange(1, count + 1) / count)
        xi = log6(invert(frames[k - 1]) @ frames[k])
        piece = np.array([frames[k - 1] @ exp6(si * xi) for si in s])
        # People do not move along screws: bow long moves sideways and let the wrist wander.
        travel = frames[k][:3, 3] - frames[k - 1][:3, 3]
        if np.linalg.norm(travel) > 0.05 and not straight[k]:
            side = np.cross(travel, rng.normal(size=3))
            side *= rng.uniform(0.015, 0.04) / np.linalg.norm(side)
            side[2] = abs(side[2])  # arcs go over things, not under them
            bump = np.sin(np.pi * s)
            piece[:, :3, 3] += bump[:, None] * side[None]
            wobble = rng.normal(0.0, math.radians(spec.wobble_deg), size=3)
            piece = np.array(
                [
                    T @ exp6(np.r_[0.0, 0.0, 0.0, b * wobble])
                    for T, b in zip(piece, bump, strict=True)
                ]
            )
        pieces.append(piece)
    T_path = np.concatenate(pieces)
    t = np.arange(len(T_path)) / rate_hz
    # Hand tremor: ≈1 mm in position, ≈0.3° in orientation, smooth.
    for axis in range(3):
        T_path[:, axis, 3] += _tremor(rng, t, 0.001)
    rot = np.stack([_tremor(rng, t, math.radians(0.3)) for _ in range(3)], axis=1)
    T_path = np.array([T @ exp6(np.r_[0.0, 0.0, 0.0, w]) for T, w in zip(T_path, rot, strict=True)])
    Q, residual = track_pose_sequence(arm, np.asarray(spec.q_start), T_path, SYNTHESIS_MOTION)
    if residual.max() > 1e-3:
        raise PlannerError(
            f"{spec.name}: synthetic motion not trackable (error {residual.max() * 1000:.1f} mm)"
        )
    if not all(arm.within_limits(q, tol=1e-9) for q in Q):
        raise PlannerError(f"{spec.name}: synthetic motion leaves the joint limits")
    x, y, yaw = spec.passive_xy_yaw
    T_world_passive = pose_from_xyz_yaw(x, y, TABLE_Z_M, yaw)
    if spec.tool is not None:
        check_scoop_motion(spec.name, spec.tool, spec.passive, T_world_passive, arm.fk_batch(Q))
    else:
        _check_pour_motion(spec, T_world_passive, arm.fk_batch(Q))
    t0 = 1700.0 + rng.uniform(0.0, 500.0)  # the recorder's clock does not start at 0
    n = len(Q)
    recording = JointRecording(
        time_s=np.round(t0 + t, 6),
        q_left=Q,
        q_right=np.repeat(RIGHT_ARM_PARKED[None], n, axis=0),
        gripper_left=np.full(n, spec.gripper_left),
        gripper_right=np.full(n, 100.0),
    )
    return Demonstration(
        name=spec.name,
        recording=recording,
        T_world_passive=T_world_passive,
        task=DemonstrationTask(
            primary=spec.primary,
            passive=spec.passive,
            grasp=spec.grasp,
            description=spec.description,
            # The pours leave their kind to recognition (their task.json predates the key).
            kind=TaskKind.SCOOP if spec.tool is not None else None,
            tool=spec.tool,
        ),
        source_dir=None,
    )


def _check_pour_motion(
    spec: SyntheticSpec, T_world_passive: np.ndarray, T_world_gripper: np.ndarray
) -> None:
    T_world_primary = T_world_gripper @ spec.grasp.T_gripper_base(spec.primary)
    pair = PairChecker(spec.primary, spec.passive, T_world_passive)
    if pair.first_hits(T_world_primary).any():
        raise PlannerError(f"{spec.name}: the synthetic motion makes the containers collide")
    if any(pair.table_collides(T) for T in T_world_primary):
        raise PlannerError(f"{spec.name}: the synthetic motion puts the primary into the table")
