"""Pouring (the paper's main task): the held primary's lip over the passive's opening.

C-frames (REFERENCE §1 Step 3, :mod:`planner.cframes`): on the primary, the rim point that
goes lowest along the replayed demonstration (the lip), and for a new primary the lips of
:func:`lip_options`; on the passive, where the lip drops onto the opening's plane, and for a
new passive the centre of its opening. Checks (:func:`planner.checks.check_path`): the
primary never touches the passive nor the table, and pours in (the lip over the opening at
every step tilted past the threshold).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import pinocchio as pin

from planner.cframes import (
    DemoCFrames,
    LipCandidate,
    LipRule,
    demo_cframes,
    frame_from_x,
    frames_close,
    heading_rad,
    lip_candidates,
    passive_cframe,
)
from planner.checks import (
    CheckOptions,
    PathChecks,
    approach_clearance,
    check_path,
    lowest_point_z,
    pour_rows,
)
from planner.containers import SHAPE_RTOL, Container
from planner.demonstration import Demonstration
from planner.errors import NotAPourError, WrongTaskError
from planner.grasp import Grasp
from planner.pour_check import pour_warnings
from planner.robot import BaxterLeftArm, load_left_arm
from planner.se3 import axis_tilt_rad, invert
from planner.tasks import TaskKind
from planner.tasks.base import Held, TaskRules, wander_scale

if TYPE_CHECKING:  # planner.transfer asks these rules; only its types are named here
    from planner.transfer.types import (
        Candidate,
        Plan,
        PlanReport,
        PreparedDemonstration,
        Repair,
        TaskInstance,
        TransferOptions,
        TransferredPoses,
    )

__all__ = [
    "POUR",
    "POUR_FIT_FRACTION",
    "PourRules",
    "clearance_lift",
    "lip_options",
    "pour_scale",
    "pre_pour_pose",
]

# Outline points of a container sampled for its lowest point (per ring, base and rim).
HULL_RING = 32
# The narrowed pour keeps the lip within this fraction of the opening's inscribed radius.
POUR_FIT_FRACTION = 0.6
# The upright pre-pour pose (:func:`pre_pour_pose`) holds the primary's lowest point this far
# above the passive's rim [m]: clear of it while the arm swings the primary over the opening,
# yet low enough that the tilt into the first guiding pose stays over the opening.
PRE_POUR_CLEARANCE_M = 0.02


def _primary(held: Held) -> Container:
    assert isinstance(held.body, Container), "a pour holds a container"
    return held.body


@dataclass(frozen=True)
class PourRules(TaskRules):
    """The rules of pouring (no pose lifts, instance variants nor report fields of its own)."""

    kind: TaskKind = TaskKind.POUR
    wrong_task: ClassVar[type[WrongTaskError]] = NotAPourError
    held_words: ClassVar[str] = "the held container"
    hit_words: ClassVar[str] = "the passive"

    # ------------------------------------------------------------------ the demonstration

    def demo_held(
        self, demo: Demonstration, T_world_gripper: np.ndarray, options: TransferOptions
    ) -> Held:
        return Held(demo.task.primary, demo.task.grasp.T_gripper_base(demo.task.primary))

    def task_rows(
        self, demo: Demonstration, held: Held, T_world_gripper: np.ndarray, options: CheckOptions
    ) -> np.ndarray:
        return pour_rows(
            T_world_gripper @ held.T_gripper_held,
            _primary(held),
            demo.task.passive,
            np.asarray(demo.T_world_passive),
            options.tilt_threshold_deg,
        )

    def demo_cframes(
        self, demo: Demonstration, held: Held, T_world_gripper: np.ndarray
    ) -> DemoCFrames:
        return demo_cframes(
            T_world_gripper @ held.T_gripper_held,
            _primary(held),
            demo.task.passive,
            np.asarray(demo.T_world_passive),
        )

    def check(
        self,
        T_world_gripper: np.ndarray,
        held: Held,
        T_held_cframe: np.ndarray,
        passive: Container,
        T_world_passive: np.ndarray,
        options: CheckOptions,
    ) -> PathChecks:
        return check_path(
            T_world_gripper @ held.T_gripper_held,
            T_held_cframe,
            _primary(held),
            passive,
            np.asarray(T_world_passive),
            options,
        )

    def warnings(
        self,
        demo: Demonstration,
        held: Held,
        T_world_gripper: np.ndarray,
        recorded: PathChecks,
        options: CheckOptions,
    ) -> tuple[str, ...]:
        return pour_warnings(
            T_world_gripper @ held.T_gripper_held,
            _primary(held),
            demo.task.passive,
            np.asarray(demo.T_world_passive),
            recorded,
            options.tilt_threshold_deg,
        )

    # ------------------------------------------------------------------ the new instance

    def instance_held(self, prepared: PreparedDemonstration, instance: TaskInstance) -> Held:
        return held_in(instance.grasp or prepared.demo.task.grasp, instance.primary)

    def held_cframes(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        arm: BaxterLeftArm,
        options: TransferOptions,
    ) -> list[LipCandidate]:
        return lip_options(prepared, instance, options.lip_rule, arm, options.reuse_demo_cframes)

    def passive_cframe(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        held_cframe_world0: np.ndarray,
        same_passive: bool,
    ) -> np.ndarray:
        cs_xy = prepared.cframes.T_passive_cframe[:2, 3] if same_passive else None
        T_W_Bs = np.asarray(instance.T_world_passive)
        return passive_cframe(instance.passive, T_W_Bs, held_cframe_world0, cs_xy)

    def narrowing_weights(
        self, prepared: PreparedDemonstration, options: CheckOptions
    ) -> np.ndarray:
        # The guiding poses tilted past the threshold narrow fully, blended in from half of it.
        T_demo_primary = prepared.guiding.T_world_gripper @ prepared.T_gripper_primary
        tilt = np.degrees(axis_tilt_rad(T_demo_primary))
        half = 0.5 * options.tilt_threshold_deg
        return np.asarray(np.clip((tilt - half) / half, 0.0, 1.0))

    def narrowing_scale(self, prepared: PreparedDemonstration, passive: Container) -> float:
        return pour_scale(prepared, passive)

    def clearance_lift(
        self, prepared: PreparedDemonstration, instance: TaskInstance, moved: TransferredPoses
    ) -> np.ndarray:
        return clearance_lift(prepared, instance, moved)

    def collision_repairs(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        candidate: Candidate,
        options: TransferOptions,
    ) -> list[Repair]:
        # Once per candidate: lifted to the demonstrated clearance over the rim, that plus
        # each of options.lifts_m, then each of them alone; its other repairs kept.
        if candidate.repair.lifted:
            return []
        clearance = clearance_lift(prepared, instance, candidate.moved)
        lifts: list[float | np.ndarray] = []
        if clearance.max() > 1e-3:
            lifts += [clearance, *(clearance + extra for extra in options.lifts_m)]
        lifts += list(options.lifts_m)
        return [replace(candidate.repair, lift_m=lift) for lift in lifts]

    def task_repairs(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        candidate: Candidate,
        plan: Plan,
        options: TransferOptions,
    ) -> list[Repair]:
        # It spills: once, the pour narrowed into the opening.
        if candidate.repair.pour_scale != 1.0:
            return []
        scale = pour_scale(prepared, instance.passive)
        return [replace(candidate.repair, pour_scale=scale)] if scale < 1.0 else []

    def approach_check(
        self, instance: TaskInstance, held: Held, options: CheckOptions
    ) -> Callable[[np.ndarray], str | None]:
        return approach_clearance(
            _primary(held),
            instance.passive,
            np.asarray(instance.T_world_passive),
            held.T_gripper_held,
            options,
        )

    def approach_poses(
        self,
        instance: TaskInstance,
        held: Held,
        T_held_cframe: np.ndarray,
        T_world_first: np.ndarray,
        options: CheckOptions,
    ) -> np.ndarray:
        pose = pre_pour_pose(
            T_world_first,
            held.T_gripper_held,
            T_held_cframe,
            _primary(held),
            instance.passive,
            np.asarray(instance.T_world_passive),
            options.tilt_threshold_deg,
        )
        return np.empty((0, 4, 4)) if pose is None else pose[None]

    # ------------------------------------------------------------------ words

    def task_refusal(self, report: PlanReport) -> list[str]:
        return [] if report.pours_in else ["it does not pour into the passive"]

    def task_failures(self, report: PlanReport) -> list[str]:
        if report.pours_in:
            return []
        return [
            f"it would spill: tilted {report.max_tilt_outside_deg:.0f}° outside the rim "
            f"(pours from {report.tilt_threshold_deg:.0f}°)"
            if report.max_tilt_outside_deg >= report.tilt_threshold_deg
            else f"it never tilts past {report.tilt_threshold_deg:.0f}° over the opening"
        ]


POUR = PourRules()


def lip_options(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    rule: LipRule | str = LipRule.DEMONSTRATION,
    arm: BaxterLeftArm | None = None,
    reuse_demo_cframes: bool = True,
) -> list[LipCandidate]:
    """The new primary's lips in the order the candidate search tries them.

    The demonstration's own primary keeps its observed lip (first) when
    ``reuse_demo_cframes``; otherwise :func:`planner.cframes.lip_candidates` orders them.
    """
    arm = arm or load_left_arm()
    demo = prepared.demo
    grasp = instance.grasp or demo.task.grasp
    q_start = prepared.q_start if instance.q_start is None else instance.q_start
    T_world_primary0 = (
        arm.fk(arm.check_q(q_start)) @ held_in(grasp, instance.primary).T_gripper_held
    )
    passive_in_primary = invert(T_world_primary0) @ np.asarray(instance.T_world_passive)[:, 3]
    demo_heading = heading_rad(prepared.cframes.T_primary_cframe)
    lips = lip_candidates(instance.primary, demo_heading, passive_in_primary[:2], LipRule(rule))
    if LipRule(rule) is LipRule.DEMONSTRATION:
        lips = sorted([*lips, *_side_lips(instance.primary, demo_heading)], key=_turn)
    if reuse_demo_cframes and instance.primary == demo.task.primary:
        own = LipCandidate(prepared.cframes.T_primary_cframe, "demonstrated lip", 0.0)
        Ts = np.stack([c.T_primary_cframe for c in lips])
        same = frames_close(Ts, own.T_primary_cframe[None])[:, 0]
        lips = [own, *(c for c, s in zip(lips, same, strict=True) if not s)]
    return lips


def held_in(grasp: Grasp, primary: Container) -> Held:
    """The primary held in ``grasp``; its frame is built once per (grasp, container) and
    shared read-only (a plan asks for it at every candidate, transfer and check)."""
    try:
        return _held_in(grasp, primary)
    except TypeError:  # a grasp given lists instead of tuples is not hashable
        return Held(primary, grasp.T_gripper_base(primary))


@functools.lru_cache(maxsize=1024)
def _held_in(grasp: Grasp, primary: Container) -> Held:
    T = grasp.T_gripper_base(primary)
    T.flags.writeable = False
    return Held(primary, T)


def _turn(lip: LipCandidate) -> float:
    return abs(lip.turn_deg)


@functools.lru_cache(maxsize=1024)
def _side_lips(primary: Container, demo_heading: float) -> tuple[LipCandidate, ...]:
    """The middles of a box-like rim's (n > 2) sides as lips (the paper's are its corners).

    A corner is 45° about the axis from the nearest side's middle; real pours tip the can a
    quarter turn from the fingers, so every corner turns the grasp by 17–45° from the
    demonstration and runs the wrist out of reach where the side's middle (turn 0–28°) does
    not: in the paper's study protocol on a real recording, C-frames with corner lips missed
    the goal for 56–64 % of the n > 2 primaries against 28–47 % for the baseline.

    Built once per container and demonstrated heading (every plan asks); the frames are
    read-only, shared by every plan.
    """
    if primary.n <= 2.0 + SHAPE_RTOL * 2.0:
        return ()
    sides = (
        ("side +x", np.array([primary.a, 0.0]), np.array([1.0, 0.0])),
        ("side −x", np.array([-primary.a, 0.0]), np.array([-1.0, 0.0])),
        ("side +y", np.array([0.0, primary.b]), np.array([0.0, 1.0])),
        ("side −y", np.array([0.0, -primary.b]), np.array([0.0, -1.0])),
    )
    lips = tuple(
        LipCandidate(
            frame_from_x(np.array([p[0], p[1], primary.h]), np.r_[normal, 0.0]),
            label,
            math.degrees(math.remainder(math.atan2(normal[1], normal[0]) - demo_heading, math.tau)),
        )
        for label, p, normal in sides
    )
    for lip in lips:
        lip.T_primary_cframe.flags.writeable = False
    return lips


def pour_scale(prepared: PreparedDemonstration, passive: Container) -> float:
    """Scale (≤ 1) that fits the demonstrated lip's wander around ``Cs^d`` during the pour
    into :data:`POUR_FIT_FRACTION` of ``passive``'s inscribed radius.

    A demonstration into a wide plate may let the lip wander 5–7 cm while tilted; carried
    over unchanged into a narrow can it spills. Narrowing the wander around the C-frame keeps
    the demonstrated tilt and timing and only draws the lip closer to the opening's centre.
    """
    return wander_scale(prepared, passive.rim_polyline, POUR_FIT_FRACTION)


def _clearance_over_rim(
    T_world_primary: np.ndarray, primary: Container, passive: Container, T_world_passive: np.ndarray
) -> np.ndarray:
    """Height of the primary's lowest point above the passive's rim plane (K,) [m]."""
    lowest = lowest_point_z(primary, T_world_primary, count=HULL_RING)
    return np.asarray(lowest - (T_world_passive[2, 3] + passive.h))


def clearance_lift(
    prepared: PreparedDemonstration, instance: TaskInstance, moved: TransferredPoses
) -> np.ndarray:
    """Per guiding pose, how much to raise the new primary so that its lowest point is as
    high above the passive's rim as the demonstration's primary was (K,) [m], never < 0.

    The C-frame transfer keeps the lip's path; a taller primary (or one held lower) then
    hangs its body below where the demonstration's was, through the passive or the table.
    Matching the demonstrated clearance pose by pose lifts it while upright and leaves the
    deep tilt of the pour (where the lip is the lowest point of both) nearly unchanged.
    """
    demo = prepared.demo
    T_demo = prepared.guiding.T_world_gripper @ prepared.T_gripper_primary
    z_demo = _clearance_over_rim(
        T_demo, demo.task.primary, demo.task.passive, np.asarray(demo.T_world_passive)
    )
    T_new = moved.T_world_gripper @ moved.T_gripper_primary
    z_new = _clearance_over_rim(
        T_new, instance.primary, instance.passive, np.asarray(instance.T_world_passive)
    )
    return np.maximum(z_demo - z_new, 0.0)


def pre_pour_pose(
    T_world_gripper: np.ndarray,
    T_gripper_primary: np.ndarray,
    T_primary_cframe: np.ndarray,
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
    tilt_threshold_deg: float,
) -> np.ndarray | None:
    """An upright tool pose (4, 4) to approach the first guiding pose ``T_world_gripper``
    (4, 4) from, or ``None`` when the primary is upright enough there already (tilted at most
    half of ``tilt_threshold_deg``).

    People carry a container upright and tilt it once it is over the opening; a screw from
    the start straight to a tilted first guiding pose tilts it on the way instead, far from
    the passive (it spills). The pre-pour pose is the first guiding pose with the primary
    turned upright about its lip (so the lip stays where the pour begins), raised until the
    primary's lowest point is :data:`PRE_POUR_CLEARANCE_M` above the passive's rim; the
    screw from it into the first guiding pose then only tilts and lowers the primary over
    the lip's place.
    """
    T_world_primary = T_world_gripper @ T_gripper_primary
    if math.degrees(float(axis_tilt_rad(T_world_primary))) <= 0.5 * tilt_threshold_deg:
        return None
    axis = T_world_primary[:3, 2]
    up = np.array([0.0, 0.0, 1.0])
    # axis × up, each term as np.cross computes it (products, then the difference).
    a0, a1, a2 = (float(v) for v in axis)
    turn = np.array([a1 * 1.0 - a2 * 0.0, a2 * 0.0 - a0 * 1.0, a0 * 0.0 - a1 * 0.0])
    angle = math.atan2(float(np.linalg.norm(turn)), float(axis @ up))
    R = pin.exp3(turn / np.linalg.norm(turn) * angle) if angle > 1e-9 else np.eye(3)
    lip = (T_world_primary @ T_primary_cframe)[:3, 3]
    T_upright = np.eye(4)
    T_upright[:3, :3] = R @ T_world_primary[:3, :3]
    T_upright[:3, 3] = R @ (T_world_primary[:3, 3] - lip) + lip
    lowest = float(lowest_point_z(primary, T_upright, count=HULL_RING)[0])
    rim_z = float(T_world_passive[2, 3]) + passive.h
    T_upright[2, 3] += max(0.0, rim_z + PRE_POUR_CLEARANCE_M - lowest)
    return np.asarray(T_upright @ invert(T_gripper_primary))
