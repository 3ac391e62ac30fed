"""The types of a transfer: the method, the new task instance, the options, the prepared
demonstration, the transferred poses and their repairs, the plan and its report."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from planner.cframes import (
    DemoCFrames,
    LipCandidate,
    LipRule,
    PassiveHeading,
)
from planner.checks import (
    CheckOptions,
    PathChecks,
)
from planner.containers import Container
from planner.demonstration import Demonstration
from planner.errors import InvalidInputError, parse_choice
from planner.grasp import Grasp
from planner.motion import JointPath, MotionOptions, StopReason
from planner.robot import TABLE_Z_M
from planner.se3 import as_pose, invert, pose_from_xyz_yaw
from planner.segmentation import GuidingPoses, SegmentationOptions
from planner.tasks import COMPLETION_FIELDS, TaskKind
from planner.tools import Tool

if TYPE_CHECKING:  # recognition reads demonstrations; only its result type is named here
    from planner.tasks.recognise import TaskRecognition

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


class Method(StrEnum):
    CFRAME = "cframe"
    BASELINE = "baseline"

    @classmethod
    def parse(cls, value: Method | str) -> Method:
        """The method called ``value``.

        Raises:
            InvalidInputError: No such method; the message lists the valid ones.
        """
        return parse_choice(cls, value, "method")


@dataclass(frozen=True)
class TaskInstance:
    """A new task: which objects, where the passive stands, where the arm starts.

    Attributes:
        primary: Held container (a pour's; a scoop holds ``tool`` instead).
        passive: Receiving container (poured into, or scooped from).
        T_world_passive: Passive's base frame (4, 4), upright.
        q_start: Start configuration (7,) [rad]; ``None`` starts where the demonstration did.
        grasp: How the primary is held; ``None`` uses the demonstration's grasp.
        tool: The scooping tool (with its grip); ``None`` uses the demonstration's (declared
            or estimated). Pours ignore it.
    """

    primary: Container
    passive: Container
    T_world_passive: np.ndarray
    q_start: np.ndarray | None = None
    grasp: Grasp | None = None
    tool: Tool | None = None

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
        tool: Tool | None = None,
    ) -> TaskInstance:
        """Instance with the passive standing on the table at (x, y) [m], turned by yaw [rad]."""
        values = (x, y, yaw)
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            raise InvalidInputError(f"passive x, y, yaw must be finite numbers, got {values}")
        T_world_passive = pose_from_xyz_yaw(x, y, table_z_m, yaw)
        return cls(primary, passive, T_world_passive, q_start=q_start, grasp=grasp, tool=tool)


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
    # Plan even if the demonstration does not look like its task (a pour into its passive,
    # or a scoop from it), or its task is unclear (:attr:`PreparedDemonstration.warnings`);
    # otherwise planning raises NotAPourError / WrongTaskError.
    allow_non_pour: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "lip_rule", parse_choice(LipRule, self.lip_rule, "lip rule"))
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
        cframes: Demonstration C-frames (a scoop's: the tool's tip and the passive's cavity).
        T_gripper_primary: Grasp of the demonstration's held object (4, 4): the primary, or
            for a scoop the tool (``T_gripper_tool``).
        segmentation: Segmenter settings used.
        pour_rows: Recording rows of the task near the passive (N,) bool: where the primary
            pours, or where a scoop's tip is in the passive below its rim.
        recorded: Checks of the recorded path itself (the demonstration's own C-frames and
            passive), those of its kind: did the person pour in (or scoop), without touching
            the passive or the table?
        warnings: Why the recording may not be its task (empty if it is): the kind's own
            (:func:`planner.pour_check.pour_warnings`) and the recognition's.
        kind: What the demonstration does (:class:`~planner.tasks.TaskKind`).
        recognition: How ``kind`` was decided, with the evidence
            (:func:`planner.tasks.recognise.recognise_task`).
        tool: A scoop's tool, declared in ``task.json`` or estimated from the recording
            (``tool.estimated``); ``None`` for pours.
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
    kind: TaskKind = TaskKind.POUR
    recognition: TaskRecognition | None = None
    tool: Tool | None = None

    @property
    def q_start(self) -> np.ndarray:
        return np.asarray(self.demo.recording.q_left[0])

    @functools.cached_property
    def T_passive_cframe_held_cframe(self) -> np.ndarray:
        """The demonstrated held C-frame in the demonstrated passive C-frame at each guiding
        pose (K, 4, 4), ``inv(T_Bs_Cs^d) T_Bs_E^d(i) T_E_Br^d T_Br_Cr^d``: the part of the
        C-frame transfer that depends on the demonstration only, computed on first use and
        shared (read-only) by every transfer."""
        T = (
            invert(self.cframes.T_passive_cframe)[None]
            @ self.guiding.T_passive_gripper
            @ (self.T_gripper_primary @ self.cframes.T_primary_cframe)[None]
        )
        T.flags.writeable = False
        return T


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
        task: The task kind planned (:class:`~planner.tasks.TaskKind` value); a scoop's
            report says ``pours_in`` False and gives its own checks below (``collision_free``
            and ``table_collision_free`` are then the tool's).
        tool: The scooping tool, for people (:meth:`~planner.tools.Tool.describe`); empty
            for pours.
        tool_estimated: The tool was estimated from the recording, not declared.
        tip_enters: Scoop check (a): the tool's tip enters the passive through its opening
            and reaches the contents (below their surface, inside the wall).
        tip_enter_index: First path step with the tip in the contents, or ``None``.
        tip_depth_m: Deepest the tip goes below the passive's rim inside its cavity [m].
        carried_level: Scoop check (c): from leaving the contents to the end of the path
            the bowl's axis stays within ``level_tolerance_deg`` of vertical.
        max_carry_tilt_deg: Largest tilt of the bowl's axis over that carry [deg].
        level_tolerance_deg: Tolerance of (c) [deg].
        approach_poses: Poses the kind put before the transferred guiding poses (a pour's
            upright pre-pour pose above the passive: the held container is carried upright
            and tilts over the opening); they lead ``Plan.guiding_T_world_gripper``.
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
    task: str = TaskKind.POUR.value
    tool: str = ""
    tool_estimated: bool = False
    tip_enters: bool = False
    tip_enter_index: int | None = None
    tip_depth_m: float = 0.0
    carried_level: bool = False
    max_carry_tilt_deg: float = 0.0
    level_tolerance_deg: float = 0.0
    approach_poses: int = 0

    @property
    def does_task(self) -> bool:
        """The checks of its kind's task: pours in; or the tip enters and is carried level
        (:data:`planner.tasks.COMPLETION_FIELDS`)."""
        return all(getattr(self, name) for name in COMPLETION_FIELDS[TaskKind.parse(self.task)])

    @property
    def success(self) -> bool:
        return self.reached_goal and self.collision_free and self.does_task

    @property
    def passed(self) -> bool:
        """Every check of its kind: reached, clear of the passive and of the table, and the
        task done (what the candidate search looks for; :func:`planner.export.export_refusal`
        says why not)."""
        return self.success and self.table_collision_free


@dataclass(frozen=True)
class TransferredPoses:
    """Guiding poses mapped to a new instance, and the C-frames used.

    Attributes:
        T_world_gripper: New guiding poses (K, 4, 4).
        T_primary_cframe: ``Cr^n`` in the new held object's frame (4, 4): the primary's lip,
            or a scoop's tool tip in the tool frame.
        T_world_passive_cframe: ``Cs^n`` in the world (4, 4).
        T_gripper_primary: New grasp of the held object (4, 4).
    """

    T_world_gripper: np.ndarray
    T_primary_cframe: np.ndarray
    T_world_passive_cframe: np.ndarray
    T_gripper_primary: np.ndarray


@dataclass(frozen=True)
class Repair:
    """A change to the transferred poses tried by the candidate search.

    Attributes:
        lift_m: Raise the poses by this much (one value, or one per guiding pose) [m].
        pour_scale: Scale of the held C-frame's horizontal offset from the passive's C-frame
            at the guiding poses of the task (the pour, or the scoop in the passive) (1 = as
            demonstrated); see :func:`planner.tasks.pour.pour_scale`.
        approach: Plan through the kind's approach poses first
            (:meth:`~planner.tasks.base.TaskRules.approach_poses`); a candidate that misses
            with them is tried once without.
    """

    lift_m: float | np.ndarray = 0.0
    pour_scale: float = 1.0
    approach: bool = True

    @property
    def lifted(self) -> bool:
        return bool(np.any(self.lift_m))


class CandidateFrames(NamedTuple):
    """The C-frame choice of a candidate: the held object's C-frame (a lip, a tip) and the
    passive frame's heading."""

    lip: LipCandidate
    heading: PassiveHeading


@dataclass(frozen=True)
class Candidate:
    """A transferred and planned candidate of the search, not checked yet."""

    frame: CandidateFrames
    repair: Repair
    moved: TransferredPoses
    path: JointPath
    # Poses planned through before the transferred ones (A, 4, 4), the kind's approach
    # (:meth:`~planner.tasks.base.TaskRules.approach_poses`).
    T_world_approach: np.ndarray = field(default_factory=lambda: np.empty((0, 4, 4)))

    @property
    def reached(self) -> bool:
        return self.path.status is StopReason.CONVERGED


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
