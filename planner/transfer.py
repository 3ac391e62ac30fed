"""Transfer a demonstration to a new task instance and plan it (REFERENCE §1 Steps 1–4).

``prepare_demonstration`` does the per-demonstration work once (forward kinematics,
segmentation into guiding poses, replay through them, demonstration C-frames);
``plan_transfer`` maps the guiding poses to a new instance, either relative to the passive's
base (the baseline of Mahalingam et al.) or between C-frames (the paper's method), plans the
joint path with ScLERP and checks it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import NamedTuple

import numpy as np

from planner.cframes import (
    DemoCFrames,
    LipCandidate,
    LipRule,
    PassiveHeading,
    demo_cframes,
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
from planner.containers import Container
from planner.defaults import TILT_THRESHOLD_DEG
from planner.demonstration import Demonstration
from planner.errors import InvalidInputError, NotAPourError, ReplayBudgetError
from planner.grasp import Grasp
from planner.motion import JointPath, MotionOptions, StopReason, plan_through_poses
from planner.pour_check import pour_warnings
from planner.robot import TABLE_Z_M, BaxterLeftArm, load_left_arm
from planner.se3 import as_pose, axis_tilt_rad, invert, pose_from_xyz_yaw
from planner.segmentation import GuidingPoses, SegmentationOptions, guiding_poses, screw_steps

__all__ = [
    "LIFTS_M",
    "MAX_CANDIDATES",
    "REPLAY_MIN_STEPS",
    "REPLAY_STEPS_PER_ROW",
    "Method",
    "Plan",
    "PlanReport",
    "PreparedDemonstration",
    "Repair",
    "TaskInstance",
    "TransferOptions",
    "check_replay_budget",
    "lip_options",
    "plan_transfer",
    "prepare_demonstration",
    "transfer_guiding_poses",
]

# The replay of a demonstration may take at most this many nominal tracker steps per
# recorded row (at least REPLAY_MIN_STEPS in all). A step moves the tool 1.5 cm or turns it
# 0.06 rad, so 2 per row at the recorder's 100 Hz is 3 m/s: no person moves the arm that fast.
# The shipped recordings need 0.06–0.1 per row; an arm jumping between two poses each row ~36.
REPLAY_STEPS_PER_ROW = 2.0
REPLAY_MIN_STEPS = 1000.0
ROI_FACTOR = 1.5  # region of interest: × the tool's closest approach to the passive
# The passive must stand on the table within this distance of the robot's base axis [m].
MAX_PASSIVE_DISTANCE_M = 1.4
# Candidate search: when a plan reaches the goal but its primary hits the passive or the
# table, it is tried again lifted (a) pose by pose to the demonstration's clearance over the
# passive's rim (see :func:`clearance_lift`), (b) that plus each of LIFTS_M, (c) uniformly by
# each of LIFTS_M [m]; at most MAX_CANDIDATES plans in all per request (each costs one plan
# with its checks: ~5–30 ms, more when the approach is re-routed).
LIFTS_M = (0.03, 0.06)
MAX_CANDIDATES = 8
# A candidate that misses the goal is retried at the demonstrated clearance when that lifts
# some pose by more than this [m].
CLEARANCE_RETRY_M = 0.03
# Outline points of a container sampled for its lowest point (per ring, base and rim).
_HULL_RING = 32


class Method(StrEnum):
    CFRAME = "cframe"
    BASELINE = "baseline"

    @classmethod
    def parse(cls, value: Method | str) -> Method:
        """The method called ``value``.

        Raises:
            InvalidInputError: No such method; the message lists the valid ones.
        """
        try:
            return cls(value)
        except ValueError:
            choices = ", ".join(m.value for m in cls)
            raise InvalidInputError(f"unknown method {value!r}; choose one of: {choices}") from None


@dataclass(frozen=True)
class TaskInstance:
    """A new pouring task: which containers, where the passive stands, where the arm starts.

    Attributes:
        primary: Held container.
        passive: Receiving container.
        T_world_passive: Passive's base frame (4, 4), upright.
        q_start: Start configuration (7,) [rad]; ``None`` starts where the demonstration did.
        grasp: How the primary is held; ``None`` uses the demonstration's grasp.
    """

    primary: Container
    passive: Container
    T_world_passive: np.ndarray
    q_start: np.ndarray | None = None
    grasp: Grasp | None = None

    def __post_init__(self) -> None:
        T = as_pose(self.T_world_passive, "passive pose")
        if T[2, 2] < math.cos(math.radians(10.0)):
            raise InvalidInputError("the passive container must stand upright (z within 10°)")
        if float(np.hypot(T[0, 3], T[1, 3])) > MAX_PASSIVE_DISTANCE_M:
            raise InvalidInputError(
                f"passive pose ({T[0, 3]:.3f}, {T[1, 3]:.3f}) m is out of the arm's reach "
                f"(more than {MAX_PASSIVE_DISTANCE_M} m from the base)"
            )
        T.flags.writeable = False
        object.__setattr__(self, "T_world_passive", T)
        if self.q_start is not None:
            q = np.array(self.q_start, dtype=float)
            if q.shape != (7,) or not np.all(np.isfinite(q)):
                raise InvalidInputError("q_start must be 7 finite joint angles [rad]")
            q.flags.writeable = False
            object.__setattr__(self, "q_start", q)

    @classmethod
    def on_table(
        cls,
        primary: Container,
        passive: Container,
        x: float,
        y: float,
        yaw: float,
        table_z_m: float = TABLE_Z_M,
        q_start: np.ndarray | None = None,
        grasp: Grasp | None = None,
    ) -> TaskInstance:
        """Instance with the passive standing on the table at (x, y) [m], turned by yaw [rad]."""
        values = (x, y, yaw)
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            raise InvalidInputError(f"passive x, y, yaw must be finite numbers, got {values}")
        T_world_passive = pose_from_xyz_yaw(x, y, table_z_m, yaw)
        return cls(primary, passive, T_world_passive, q_start=q_start, grasp=grasp)


@dataclass(frozen=True)
class TransferOptions:
    """Everything tunable about a transfer plan."""

    # The lab's region of interest: guiding poses far from the passive (the reach from and
    # the return to the start, which are not about the containers) are not transferred.
    segmentation: SegmentationOptions = field(
        default_factory=lambda: SegmentationOptions(roi_factor=ROI_FACTOR)
    )
    # The first guiding pose is the recording's start, where the arm already is in the
    # demonstration; the plan starts at the instance's own start configuration instead.
    skip_start_pose: bool = True
    motion: MotionOptions = field(default_factory=MotionOptions)
    checks: CheckOptions = field(default_factory=CheckOptions)
    # Containers identical to the demonstration's keep its observed C-frames (the lip the
    # demonstration actually poured from); with that the transfer onto the demonstration's
    # own instance is exactly the identity.
    reuse_demo_cframes: bool = True
    # Which rim point of a new primary is its lip (see :class:`LipRule`).
    lip_rule: LipRule = LipRule.DEMONSTRATION
    # When the first candidate plan fails a check, try the other lips and lifts of the pour
    # (C-frame method only: the baseline stays the published one).
    candidate_search: bool = True
    lifts_m: tuple[float, ...] = LIFTS_M
    max_candidates: int = MAX_CANDIDATES
    # The region of interest always covers the demonstrated pour (tilted past the checks'
    # threshold near the passive), however short the approach was.
    roi_keeps_pour: bool = True
    # Plan even if the demonstration does not look like a pour into its passive
    # (:attr:`PreparedDemonstration.warnings`); otherwise planning raises NotAPourError.
    allow_non_pour: bool = False

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "lip_rule", LipRule(self.lip_rule))
        except ValueError:
            choices = ", ".join(r.value for r in LipRule)
            raise InvalidInputError(
                f"unknown lip rule {self.lip_rule!r}; choose one of: {choices}"
            ) from None
        if self.max_candidates < 1:
            raise InvalidInputError(f"max_candidates must be ≥ 1, got {self.max_candidates}")
        if not all(math.isfinite(v) and 0.0 < v <= 0.3 for v in self.lifts_m):
            raise InvalidInputError(f"lifts_m must be in (0, 0.3] m, got {self.lifts_m}")


@dataclass(frozen=True)
class PreparedDemonstration:
    """Per-demonstration results reused by every transfer.

    Attributes:
        demo: The demonstration.
        T_world_gripper: Recorded tool path (N, 4, 4).
        guiding: Guiding poses Γᵈ.
        replay: Plan through Γᵈ from the recorded start (used to find the lip).
        cframes: Demonstration C-frames.
        T_gripper_primary: Grasp of the demonstration's primary (4, 4).
        segmentation: Segmenter settings used.
        pour_rows: Recording rows at which the primary pours near the passive (N,) bool.
        recorded: Checks of the recorded path itself (the demonstration's own lip and
            passive): did the person pour in, without touching the passive or the table?
        warnings: Why the recording may not be a pour into its passive (empty if it is;
            :func:`planner.pour_check.pour_warnings`).
    """

    demo: Demonstration
    T_world_gripper: np.ndarray
    guiding: GuidingPoses
    replay: JointPath
    cframes: DemoCFrames
    T_gripper_primary: np.ndarray
    segmentation: SegmentationOptions
    pour_rows: np.ndarray
    recorded: PathChecks
    warnings: tuple[str, ...] = ()

    @property
    def q_start(self) -> np.ndarray:
        return np.asarray(self.demo.recording.q_left[0])


def check_replay_budget(
    T_world_start: np.ndarray, T_world_guiding: np.ndarray, rows: int, motion: MotionOptions
) -> float:
    """Nominal steps of the replay through the guiding poses (K, 4, 4), checked against
    ``max(REPLAY_MIN_STEPS, REPLAY_STEPS_PER_ROW · rows)``.

    This keeps preparing a demonstration O(rows) in time and memory: the replay's path, and
    the lip search over it (:func:`planner.cframes.demo_cframes`), grow with its steps.

    Raises:
        ReplayBudgetError: The replay would take more steps.
    """
    steps = screw_steps(T_world_start, T_world_guiding, motion.step_m, motion.step_rad)
    limit = max(REPLAY_MIN_STEPS, REPLAY_STEPS_PER_ROW * rows)
    if steps > limit:
        raise ReplayBudgetError(steps, rows, limit)
    return steps


def prepare_demonstration(
    demo: Demonstration,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
) -> PreparedDemonstration:
    """Forward kinematics, guiding poses, replay, C-frames and checks of a demonstration."""
    opt = options or TransferOptions()
    arm = arm or load_left_arm()
    Q = np.asarray(demo.recording.q_left, dtype=float)
    T_path = arm.fk_batch(Q)
    T_W_Bs = np.asarray(demo.T_world_passive)
    T_grip_primary = demo.task.grasp.T_gripper_base(demo.task.primary)
    T_path_primary = T_path @ T_grip_primary
    pouring = pour_rows(
        T_path_primary,
        demo.task.primary,
        demo.task.passive,
        T_W_Bs,
        opt.checks.tilt_threshold_deg,
    )
    guiding = guiding_poses(
        T_path,
        T_W_Bs,
        opt.segmentation,
        demo.task.passive.h,
        keep_rows=pouring if opt.roi_keeps_pour else None,
    )
    check_replay_budget(T_path[0], guiding.T_world_gripper, len(Q), opt.motion)
    replay = plan_through_poses(arm, Q[0], guiding.T_world_gripper, opt.motion)
    # The lip is searched on the replay (the reconstruction through Γᵈ, Step 3) and, should
    # that stop early, on the recording itself.
    source = replay.T_world_gripper if replay.converged else T_path
    cframes = demo_cframes(source @ T_grip_primary, demo.task.primary, demo.task.passive, T_W_Bs)
    recorded = check_path(
        T_path_primary,
        cframes.T_primary_cframe,
        demo.task.primary,
        demo.task.passive,
        T_W_Bs,
        opt.checks,
    )
    pouring.flags.writeable = False
    warnings = pour_warnings(
        T_path_primary,
        demo.task.primary,
        demo.task.passive,
        T_W_Bs,
        recorded,
        opt.checks.tilt_threshold_deg,
    )
    return PreparedDemonstration(
        demo=demo,
        T_world_gripper=T_path,
        guiding=guiding,
        replay=replay,
        cframes=cframes,
        T_gripper_primary=T_grip_primary,
        segmentation=opt.segmentation,
        pour_rows=pouring,
        recorded=recorded,
        warnings=warnings,
    )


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
    T_world_primary0 = arm.fk(arm.check_q(q_start)) @ grasp.T_gripper_base(instance.primary)
    passive_in_primary = invert(T_world_primary0) @ np.asarray(instance.T_world_passive)[:, 3]
    demo_heading = heading_rad(prepared.cframes.T_primary_cframe)
    lips = lip_candidates(instance.primary, demo_heading, passive_in_primary[:2], LipRule(rule))
    if reuse_demo_cframes and instance.primary == demo.task.primary:
        own = LipCandidate(prepared.cframes.T_primary_cframe, "demonstrated lip", 0.0)
        lips = [
            own,
            *(c for c in lips if not np.allclose(c.T_primary_cframe, own.T_primary_cframe)),
        ]
    return lips


@dataclass(frozen=True)
class TransferredPoses:
    """Guiding poses mapped to a new instance, and the C-frames used.

    Attributes:
        T_world_gripper: New guiding poses (K, 4, 4).
        T_primary_cframe: ``Cr^n`` in the new primary's base frame (4, 4).
        T_world_passive_cframe: ``Cs^n`` in the world (4, 4).
        T_gripper_primary: New grasp (4, 4).
    """

    T_world_gripper: np.ndarray
    T_primary_cframe: np.ndarray
    T_world_passive_cframe: np.ndarray
    T_gripper_primary: np.ndarray


def transfer_guiding_poses(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    method: Method,
    arm: BaxterLeftArm | None = None,
    reuse_demo_cframes: bool = True,
    lip: LipCandidate | None = None,
    lift_m: float | np.ndarray = 0.0,
    lip_rule: LipRule | str = LipRule.DEMONSTRATION,
    pour_scale: float = 1.0,
    tilt_threshold_deg: float = TILT_THRESHOLD_DEG,
    passive_heading: PassiveHeading | str = PassiveHeading.TOWARDS_PRIMARY,
) -> TransferredPoses:
    """Map Γᵈ to the instance (REFERENCE Step 4, or the baseline).

    Args:
        lip: The new primary's C-frame; ``None`` takes the first of :func:`lip_options`
            under ``lip_rule``.
        lift_m: Raise the transferred poses by this much [m] (collision repair): one value
            for all, or one per guiding pose (K,).
        pour_scale: C-frames only: scale the lip's horizontal offset from ``Cs`` at the
            guiding poses tilted past ``tilt_threshold_deg`` (blended in from half of it).
        passive_heading: Where ``Cs^n``'s x axis points (:class:`PassiveHeading`).
    """
    arm = arm or load_left_arm()
    demo = prepared.demo
    grasp = instance.grasp or demo.task.grasp
    T_grip_primary = grasp.T_gripper_base(instance.primary)
    q_start = prepared.q_start if instance.q_start is None else instance.q_start
    T_world_primary0 = arm.fk(arm.check_q(q_start)) @ T_grip_primary
    T_W_Bs = np.asarray(instance.T_world_passive)
    T_Bs_E = prepared.guiding.T_passive_gripper

    if lip is None:
        lip = lip_options(prepared, instance, lip_rule, arm, reuse_demo_cframes)[0]
    T_Br_Cr = lip.T_primary_cframe
    same_passive = reuse_demo_cframes and instance.passive == demo.task.passive
    cr_world0 = (T_world_primary0 @ T_Br_Cr)[:3, 3]
    cs_xy = prepared.cframes.T_passive_cframe[:2, 3] if same_passive else None
    T_W_Cs = T_W_Bs @ passive_cframe(instance.passive, T_W_Bs, cr_world0, cs_xy)
    if PassiveHeading(passive_heading) is PassiveHeading.DEMONSTRATION:
        # Keep the demonstrated pour's heading in the world instead of turning it towards
        # where the new primary starts (the paper's x towards Crⁿ).
        T_W_Cs_demo = np.asarray(demo.T_world_passive) @ prepared.cframes.T_passive_cframe
        T_W_Cs = T_W_Cs.copy()
        T_W_Cs[:3, :3] = T_W_Cs_demo[:3, :3]

    if method is Method.BASELINE:
        T_new = T_W_Bs[None] @ T_Bs_E
    else:
        # T_Cs_Cr(i) = inv(T_Bs_Cs^d) T_Bs_E^d(i) T_E_Br^d T_Br_Cr^d
        T_Cs_Cr = (
            invert(prepared.cframes.T_passive_cframe)[None]
            @ T_Bs_E
            @ (prepared.T_gripper_primary @ prepared.cframes.T_primary_cframe)[None]
        )
        if pour_scale != 1.0:
            T_Cs_Cr = T_Cs_Cr.copy()
            T_demo_primary = prepared.guiding.T_world_gripper @ prepared.T_gripper_primary
            tilt = np.degrees(axis_tilt_rad(T_demo_primary))
            half = 0.5 * tilt_threshold_deg
            weight = np.clip((tilt - half) / half, 0.0, 1.0)
            T_Cs_Cr[:, :2, 3] *= (1.0 - weight * (1.0 - pour_scale))[:, None]
        # T_W_E^n(i) = T_W_Cs^n T_Cs_Cr(i) inv(T_E_Br^n T_Br_Cr^n)
        T_new = T_W_Cs[None] @ T_Cs_Cr @ invert(T_grip_primary @ T_Br_Cr)[None]
    if np.any(lift_m):
        T_new = T_new.copy()
        T_new[:, 2, 3] += lift_m
    return TransferredPoses(
        T_world_gripper=T_new,
        T_primary_cframe=T_Br_Cr,
        T_world_passive_cframe=T_W_Cs,
        T_gripper_primary=T_grip_primary,
    )


@dataclass(frozen=True)
class Repair:
    """A change to the transferred poses tried by the candidate search.

    Attributes:
        lift_m: Raise the poses by this much (one value, or one per guiding pose) [m].
        pour_scale: Scale of the lip's horizontal offset from the passive's C-frame at the
            tilted guiding poses (1 = as demonstrated); see :func:`pour_scale`.
    """

    lift_m: float | np.ndarray = 0.0
    pour_scale: float = 1.0

    @property
    def lifted(self) -> bool:
        return bool(np.any(self.lift_m))


# The narrowed pour keeps the lip within this fraction of the opening's inscribed radius.
POUR_FIT_FRACTION = 0.6


def pour_scale(prepared: PreparedDemonstration, passive: Container) -> float:
    """Scale (≤ 1) that fits the demonstrated lip's wander around ``Cs^d`` during the pour
    into :data:`POUR_FIT_FRACTION` of ``passive``'s inscribed radius.

    A demonstration into a wide plate may let the lip wander 5–7 cm while tilted; carried
    over unchanged into a narrow can it spills. Narrowing the wander around the C-frame keeps
    the demonstrated tilt and timing and only draws the lip closer to the opening's centre.
    """
    rec = prepared.recorded
    pouring = np.asarray(prepared.pour_rows, dtype=bool)
    if not pouring.any():
        return 1.0
    offsets = rec.cframe_xy_passive[pouring] - prepared.cframes.T_passive_cframe[:2, 3]
    wander = float(np.max(np.hypot(offsets[:, 0], offsets[:, 1])))
    inscribed = float(np.min(np.hypot(*passive.rim_polyline(256).T)))
    return min(1.0, POUR_FIT_FRACTION * inscribed / max(wander, 1e-9))


def _clearance_over_rim(
    T_world_primary: np.ndarray, primary: Container, passive: Container, T_world_passive: np.ndarray
) -> np.ndarray:
    """Height of the primary's lowest point above the passive's rim plane (K,) [m]."""
    lowest = lowest_point_z(primary, T_world_primary, count=_HULL_RING)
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


@dataclass(frozen=True)
class PlanReport:
    """The verdict on a plan, flat and serialisable.

    Attributes:
        status: Kinematic outcome (:class:`StopReason` value).
        reached_goal: Whether every transferred guiding pose was reached within limits.
        message: Why planning stopped, for a person.
        collision_free: The held primary never touches the passive.
        colliding_steps: Path steps where it does.
        table_collision_free: The held primary never goes into the table.
        pours_in: REFERENCE "Task completion" with the tilt threshold below.
        pour_start_index: ``i0``, the first step tilted past the threshold.
        max_tilt_outside_deg: REFERENCE "Quality metric" [deg].
        tilt_threshold_deg: Threshold used for pouring [deg].
        planning_time_s: Wall time of transfer + planning + checks [s].
        iterations: Resolved-rate iterations.
        path_steps: Rows of the joint path.
        rerouted: The approach to the first guiding pose went through another arm
            configuration (see :mod:`planner.motion`), not along a screw.
        lip_rule: Rule that chose the primary's lip (:class:`LipRule` value).
        lip_angle_deg: Angle of the lip about the primary's axis in its base frame, from
            its +x axis (fingers → centre) [deg].
        lift_m: Largest vertical lift added to the transferred poses by the candidate
            search [m].
        candidates_tried: Candidate plans computed to get this one (1 = the first).
        lip_label: Which candidate lip it is, for people.
        pour_scale: Scale of the lip's horizontal wander around the passive's C-frame
            during the pour set by the candidate search (1 = as demonstrated).
        passive_heading: Where the passive C-frame's x axis points
            (:class:`~planner.cframes.PassiveHeading` value).
    """

    status: str
    reached_goal: bool
    message: str
    collision_free: bool
    colliding_steps: tuple[int, ...]
    table_collision_free: bool
    pours_in: bool
    pour_start_index: int | None
    max_tilt_outside_deg: float
    tilt_threshold_deg: float
    planning_time_s: float
    iterations: int
    path_steps: int
    rerouted: bool = False
    lip_rule: str = LipRule.PAPER.value
    lip_angle_deg: float = 0.0
    lift_m: float = 0.0
    candidates_tried: int = 1
    lip_label: str = ""
    pour_scale: float = 1.0
    passive_heading: str = PassiveHeading.TOWARDS_PRIMARY.value

    @property
    def success(self) -> bool:
        return self.reached_goal and self.collision_free and self.pours_in

    @property
    def passed(self) -> bool:
        """Every check: reached, clear of the passive and of the table, and pours in (what
        the candidate search looks for; :func:`planner.export.export_refusal` says why not)."""
        return self.success and self.table_collision_free


@dataclass(frozen=True)
class Plan:
    """A planned transfer.

    Attributes:
        method: Transfer method.
        instance: The task instance planned for.
        q: Joint path (M, 7) [rad].
        T_world_gripper: Tool poses along it (M, 4, 4).
        T_world_primary_cframe: Primary C-frame along it (M, 4, 4).
        T_world_passive_cframe: Passive C-frame (4, 4).
        T_primary_cframe: Primary C-frame in the primary's base (4, 4).
        T_gripper_primary: Grasp (4, 4).
        guiding_T_world_gripper: Transferred guiding poses (K, 4, 4).
        segment: Guiding-pose index each path row heads to (M,).
        checks: Per-step geometry and verdicts.
        report: The summary.
    """

    method: Method
    instance: TaskInstance
    q: np.ndarray
    T_world_gripper: np.ndarray
    T_world_primary_cframe: np.ndarray
    T_world_passive_cframe: np.ndarray
    T_primary_cframe: np.ndarray
    T_gripper_primary: np.ndarray
    guiding_T_world_gripper: np.ndarray
    segment: np.ndarray
    checks: PathChecks
    report: PlanReport

    @property
    def T_world_primary(self) -> np.ndarray:
        return self.T_world_gripper @ self.T_gripper_primary


def plan_transfer(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    method: Method | str = Method.CFRAME,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
) -> Plan:
    """Transfer, plan and check one instance. Kinematic failure is a normal result.

    With ``options.candidate_search`` (C-frames only) the lips of :func:`lip_options` are
    tried in order, each with both :class:`~planner.cframes.PassiveHeading` values (the
    paper's first). A candidate that misses the goal is retried once at the demonstrated
    clearance when that lifts it by more than :data:`CLEARANCE_RETRY_M`. A plan that reaches
    the goal but hits the passive or the table is tried again lifted (:func:`clearance_lift`,
    then ``options.lifts_m``); one that reaches, is clear and still spills is tried with its
    pour narrowed (:func:`pour_scale`). The first plan that passes every check
    (:attr:`PlanReport.passed`) is returned, else the best one (reached and clear first), at
    most ``options.max_candidates`` plans in all; only plans that reach the goal are checked
    during the search. The report says what was tried and changed.
    """
    started = time.perf_counter()
    opt = options or TransferOptions()
    arm = arm or load_left_arm()
    method = Method.parse(method)
    if prepared.warnings and not opt.allow_non_pour:
        raise NotAPourError(prepared.demo.name, prepared.warnings)
    q_start = prepared.q_start if instance.q_start is None else arm.check_q(instance.q_start)
    if not arm.within_limits(q_start, tol=1e-6):
        raise InvalidInputError("start configuration is outside the joint limits")
    lips = lip_options(prepared, instance, opt.lip_rule, arm, opt.reuse_demo_cframes)
    search = opt.candidate_search and method is Method.CFRAME
    best: Plan | None = None  # the best candidate that reached the goal, checked
    first_miss: _Candidate | None = None  # checked only if no candidate reaches
    tried = 0
    headings = list(PassiveHeading) if search else [PassiveHeading.TOWARDS_PRIMARY]
    frames = [_Frames(lip, h) for lip in (lips if search else lips[:1]) for h in headings]
    for frame in frames:
        queue = [Repair()]
        while queue:
            # Re-routing costs ~10× a direct plan: only the first candidate may re-route.
            motion = opt.motion if tried == 0 else replace(opt.motion, reroute_attempts=0)
            candidate = _plan_candidate(
                prepared, instance, method, opt, arm, q_start, frame, queue.pop(0), motion
            )
            tried += 1
            if not candidate.reached:
                first_miss = first_miss or candidate
                # A primary much taller than the demonstration's can miss only because its
                # body is carried too low: try it at the demonstrated clearance once.
                if search and not candidate.repair.lifted and tried < opt.max_candidates:
                    lift = clearance_lift(prepared, instance, candidate.moved)
                    if lift.max() > CLEARANCE_RETRY_M:
                        queue = [Repair(lift_m=lift)]
                        continue
                break  # other frames, if any
            plan = _checked(candidate, instance, method, opt)
            if best is None or _rank(plan.report) > _rank(best.report):
                best = plan
            r = plan.report
            if r.passed or tried >= opt.max_candidates or not search:
                return _finish(best, tried, started)
            clear = r.collision_free and r.table_collision_free
            if not clear and not candidate.repair.lifted:
                queue = _lifts(prepared, instance, opt, candidate)
            elif clear and not r.pours_in and candidate.repair.pour_scale == 1.0:
                scale = pour_scale(prepared, instance.passive)
                queue = [replace(candidate.repair, pour_scale=scale)] if scale < 1.0 else []
            elif clear:
                break
        if tried >= opt.max_candidates:
            break
    if best is None:
        assert first_miss is not None
        best = _checked(first_miss, instance, method, opt)
    return _finish(best, tried, started)


def _lifts(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    opt: TransferOptions,
    candidate: _Candidate,
) -> list[Repair]:
    """Lifts of an unlifted candidate's poses to try, in order, keeping its other repairs."""
    clearance = clearance_lift(prepared, instance, candidate.moved)
    lifts: list[float | np.ndarray] = []
    if clearance.max() > 1e-3:
        lifts += [clearance, *(clearance + extra for extra in opt.lifts_m)]
    lifts += list(opt.lifts_m)
    return [replace(candidate.repair, lift_m=lift) for lift in lifts]


def _rank(r: PlanReport) -> tuple[bool, ...]:
    clear = r.collision_free and r.table_collision_free
    return (r.passed, r.reached_goal and clear, r.reached_goal and r.pours_in, r.reached_goal)


def _finish(plan: Plan, tried: int, started: float) -> Plan:
    report = replace(
        plan.report,
        candidates_tried=tried,
        planning_time_s=time.perf_counter() - started,
    )
    return replace(plan, report=report)


class _Frames(NamedTuple):
    """The C-frame choice of a candidate: the primary's lip and the passive frame's heading."""

    lip: LipCandidate
    heading: PassiveHeading


@dataclass(frozen=True)
class _Candidate:
    """A transferred and planned candidate, not checked yet."""

    frame: _Frames
    repair: Repair
    moved: TransferredPoses
    path: JointPath

    @property
    def reached(self) -> bool:
        return self.path.status is StopReason.CONVERGED


def _plan_candidate(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    method: Method,
    opt: TransferOptions,
    arm: BaxterLeftArm,
    q_start: np.ndarray,
    frame: _Frames,
    repair: Repair,
    motion: MotionOptions,
) -> _Candidate:
    """One transfer with given C-frames and repair, planned (the checks come later)."""
    moved = transfer_guiding_poses(
        prepared,
        instance,
        method,
        arm,
        opt.reuse_demo_cframes,
        lip=frame.lip,
        passive_heading=frame.heading,
        lift_m=repair.lift_m,
        pour_scale=repair.pour_scale,
        tilt_threshold_deg=opt.checks.tilt_threshold_deg,
    )
    goals = moved.T_world_gripper
    if opt.skip_start_pose and prepared.guiding.rows[0] == 0 and len(goals) > 1:
        goals = goals[1:]
    clearance = approach_clearance(
        instance.primary,
        instance.passive,
        np.asarray(instance.T_world_passive),
        moved.T_gripper_primary,
        opt.checks,
    )
    path = plan_through_poses(arm, q_start, goals, motion, clearance)
    return _Candidate(frame, repair, moved, path)


def _checked(
    candidate: _Candidate, instance: TaskInstance, method: Method, opt: TransferOptions
) -> Plan:
    """The checks of a planned candidate and the plan with its report."""
    moved, path, repair = candidate.moved, candidate.path, candidate.repair
    T_world_primary = path.T_world_gripper @ moved.T_gripper_primary
    checks = check_path(
        T_world_primary,
        moved.T_primary_cframe,
        instance.primary,
        instance.passive,
        np.asarray(instance.T_world_passive),
        opt.checks,
    )
    report = PlanReport(
        status=path.status.value,
        reached_goal=candidate.reached,
        message=path.message,
        collision_free=checks.collision_free,
        colliding_steps=checks.colliding_steps,
        table_collision_free=checks.table_collision_free,
        pours_in=checks.pours_in,
        pour_start_index=checks.pour_start_index,
        max_tilt_outside_deg=checks.max_tilt_outside_deg,
        tilt_threshold_deg=opt.checks.tilt_threshold_deg,
        planning_time_s=0.0,
        iterations=path.iterations,
        path_steps=len(path.q),
        rerouted=path.rerouted,
        lip_rule=opt.lip_rule.value,
        lip_angle_deg=math.degrees(heading_rad(moved.T_primary_cframe)),
        lift_m=float(np.max(repair.lift_m)),
        lip_label=candidate.frame.lip.label,
        passive_heading=candidate.frame.heading.value,
        pour_scale=repair.pour_scale,
    )
    return Plan(
        method=method,
        instance=instance,
        q=path.q,
        T_world_gripper=path.T_world_gripper,
        T_world_primary_cframe=T_world_primary @ moved.T_primary_cframe,
        T_world_passive_cframe=moved.T_world_passive_cframe,
        T_primary_cframe=moved.T_primary_cframe,
        T_gripper_primary=moved.T_gripper_primary,
        guiding_T_world_gripper=moved.T_world_gripper,
        segment=path.segment,
        checks=checks,
        report=report,
    )
