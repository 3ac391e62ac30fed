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
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from planner.cframes import (
    DemoCFrames,
    LipRule,
    demo_cframes,
    passive_cframe,
    primary_cframe,
)
from planner.checks import CheckOptions, PathChecks, approach_clearance, check_path
from planner.containers import Container
from planner.demonstration import Demonstration
from planner.errors import InvalidInputError
from planner.grasp import Grasp
from planner.motion import JointPath, MotionOptions, StopReason, plan_through_poses
from planner.robot import TABLE_Z_M, BaxterLeftArm, load_left_arm
from planner.se3 import as_pose, invert, pose_from_xyz_yaw
from planner.segmentation import GuidingPoses, SegmentationOptions, guiding_poses

__all__ = [
    "Method",
    "Plan",
    "PlanReport",
    "PreparedDemonstration",
    "TaskInstance",
    "TransferOptions",
    "plan_transfer",
    "prepare_demonstration",
    "transfer_guiding_poses",
]

ROI_FACTOR = 1.5  # region of interest: × the tool's closest approach to the passive
# The passive must stand on the table within this distance of the robot's base axis [m].
MAX_PASSIVE_DISTANCE_M = 1.4


class Method(StrEnum):
    CFRAME = "cframe"
    BASELINE = "baseline"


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
    # When the first candidate plan fails a check, try the other lips and lifts of the pour.
    candidate_search: bool = True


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
    """

    demo: Demonstration
    T_world_gripper: np.ndarray
    guiding: GuidingPoses
    replay: JointPath
    cframes: DemoCFrames
    T_gripper_primary: np.ndarray
    segmentation: SegmentationOptions

    @property
    def q_start(self) -> np.ndarray:
        return np.asarray(self.demo.recording.q_left[0])


def prepare_demonstration(
    demo: Demonstration,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
) -> PreparedDemonstration:
    """Forward kinematics, guiding poses, replay and C-frames of a demonstration."""
    opt = options or TransferOptions()
    arm = arm or load_left_arm()
    Q = np.asarray(demo.recording.q_left, dtype=float)
    T_path = arm.fk_batch(Q)
    guiding = guiding_poses(
        T_path, np.asarray(demo.T_world_passive), opt.segmentation, demo.task.passive.h
    )
    replay = plan_through_poses(arm, Q[0], guiding.T_world_gripper, opt.motion)
    T_grip_primary = demo.task.grasp.T_gripper_base(demo.task.primary)
    # The lip is searched on the replay (the reconstruction through Γᵈ, Step 3) and, should
    # that stop early, on the recording itself.
    source = replay.T_world_gripper if replay.converged else T_path
    cframes = demo_cframes(
        source @ T_grip_primary, demo.task.primary, demo.task.passive, demo.T_world_passive
    )
    return PreparedDemonstration(
        demo=demo,
        T_world_gripper=T_path,
        guiding=guiding,
        replay=replay,
        cframes=cframes,
        T_gripper_primary=T_grip_primary,
        segmentation=opt.segmentation,
    )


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
) -> TransferredPoses:
    """Map Γᵈ to the instance (REFERENCE Step 4, or the baseline)."""
    arm = arm or load_left_arm()
    demo = prepared.demo
    grasp = instance.grasp or demo.task.grasp
    T_grip_primary = grasp.T_gripper_base(instance.primary)
    q_start = prepared.q_start if instance.q_start is None else instance.q_start
    T_world_primary0 = arm.fk(arm.check_q(q_start)) @ T_grip_primary
    T_W_Bs = np.asarray(instance.T_world_passive)
    T_Bs_E = prepared.guiding.T_passive_gripper

    same_primary = reuse_demo_cframes and instance.primary == demo.task.primary
    same_passive = reuse_demo_cframes and instance.passive == demo.task.passive
    T_Br_Cr = (
        prepared.cframes.T_primary_cframe
        if same_primary
        else primary_cframe(instance.primary, T_world_primary0, T_W_Bs)
    )
    cr_world0 = (T_world_primary0 @ T_Br_Cr)[:3, 3]
    cs_xy = prepared.cframes.T_passive_cframe[:2, 3] if same_passive else None
    T_W_Cs = T_W_Bs @ passive_cframe(instance.passive, T_W_Bs, cr_world0, cs_xy)

    if method is Method.BASELINE:
        T_new = T_W_Bs[None] @ T_Bs_E
    else:
        # T_Cs_Cr(i) = inv(T_Bs_Cs^d) T_Bs_E^d(i) T_E_Br^d T_Br_Cr^d
        T_Cs_Cr = (
            invert(prepared.cframes.T_passive_cframe)[None]
            @ T_Bs_E
            @ (prepared.T_gripper_primary @ prepared.cframes.T_primary_cframe)[None]
        )
        # T_W_E^n(i) = T_W_Cs^n T_Cs_Cr(i) inv(T_E_Br^n T_Br_Cr^n)
        T_new = T_W_Cs[None] @ T_Cs_Cr @ invert(T_grip_primary @ T_Br_Cr)[None]
    return TransferredPoses(
        T_world_gripper=T_new,
        T_primary_cframe=T_Br_Cr,
        T_world_passive_cframe=T_W_Cs,
        T_gripper_primary=T_grip_primary,
    )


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
        lift_m: Vertical lift added to the transferred pour by the candidate search [m].
        candidates_tried: Candidate plans computed to get this one (1 = the first).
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

    @property
    def success(self) -> bool:
        return self.reached_goal and self.collision_free and self.pours_in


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
    """Transfer, plan and check one instance. Kinematic failure is a normal result."""
    started = time.perf_counter()
    opt = options or TransferOptions()
    arm = arm or load_left_arm()
    try:
        method = Method(method)
    except ValueError:
        choices = ", ".join(m.value for m in Method)
        raise InvalidInputError(f"unknown method {method!r}; choose one of: {choices}") from None
    q_start = prepared.q_start if instance.q_start is None else arm.check_q(instance.q_start)
    if not arm.within_limits(q_start, tol=1e-6):
        raise InvalidInputError("start configuration is outside the joint limits")
    moved = transfer_guiding_poses(prepared, instance, method, arm, opt.reuse_demo_cframes)
    goals = moved.T_world_gripper
    if opt.skip_start_pose and prepared.guiding.rows[0] == 0 and len(goals) > 1:
        goals = goals[1:]
    T_W_Bs = np.asarray(instance.T_world_passive)
    clearance = approach_clearance(
        instance.primary, instance.passive, T_W_Bs, moved.T_gripper_primary, opt.checks
    )
    path = plan_through_poses(arm, q_start, goals, opt.motion, clearance)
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
        reached_goal=path.status is StopReason.CONVERGED,
        message=path.message,
        collision_free=checks.collision_free,
        colliding_steps=checks.colliding_steps,
        table_collision_free=checks.table_collision_free,
        pours_in=checks.pours_in,
        pour_start_index=checks.pour_start_index,
        max_tilt_outside_deg=checks.max_tilt_outside_deg,
        tilt_threshold_deg=opt.checks.tilt_threshold_deg,
        planning_time_s=time.perf_counter() - started,
        iterations=path.iterations,
        path_steps=len(path.q),
        rerouted=path.rerouted,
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
