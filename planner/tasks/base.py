"""What every task kind tells the shared pipeline: the held object, the rows of the task in
a recording, the C-frames on both sides, the checks of a path, the verdict, and the words.

The pipeline (:mod:`planner.transfer`: preparation, Step 4, the candidate search) asks a
:class:`TaskRules` for each of these and never looks at the kind itself; one rules object
per kind lives in :mod:`planner.tasks.pour` and :mod:`planner.tasks.scoop`. What the kinds
share is written here once: the refusal, the collision and table words, the narrowing of a
demonstrated wander (:func:`wander_scale`) and the rules a kind may have none of (no pose
lifts, no other instance variants, no approach poses, no report fields of its own).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from planner.containers import Container
from planner.errors import UnclearTaskError
from planner.tasks import TaskKind
from planner.tools import Tool

if TYPE_CHECKING:
    from planner.cframes import DemoCFrames, LipCandidate
    from planner.checks import CheckOptions, PathChecks
    from planner.demonstration import Demonstration
    from planner.errors import PlannerError, WrongTaskError
    from planner.robot import BaxterLeftArm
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

__all__ = ["Held", "TaskRules", "wander_scale"]


@dataclass(frozen=True)
class Held:
    """The object in the gripper and how it sits there.

    Attributes:
        body: Its geometry: a container (pours) or a tool (scoops).
        T_gripper_held: Its frame in ``left_gripper`` coordinates (4, 4): a container's base
            frame, or the tool frame.
    """

    body: Container | Tool
    T_gripper_held: np.ndarray

    @property
    def tool(self) -> Tool | None:
        return self.body if isinstance(self.body, Tool) else None


class TaskRules(ABC):
    """The rules of one task kind (frozen, stateless objects; each kind subclasses this).

    Attributes:
        kind: The kind these rules are for.
        wrong_task: The error of a recording that does not look like this kind.
        held_words: The held object, for people ("the held container").
        hit_words: What it must not hit, for people ("the passive").
    """

    kind: TaskKind
    wrong_task: ClassVar[type[WrongTaskError]]
    held_words: ClassVar[str]
    hit_words: ClassVar[str]

    # ------------------------------------------------------------------ the demonstration

    @abstractmethod
    def demo_held(
        self, demo: Demonstration, T_world_gripper: np.ndarray, options: TransferOptions
    ) -> Held:
        """The held object of a recording (N, 4, 4) (a scoop's tool may be estimated)."""
        ...

    @abstractmethod
    def task_rows(
        self, demo: Demonstration, held: Held, T_world_gripper: np.ndarray, options: CheckOptions
    ) -> np.ndarray:
        """Recording rows of the task near the passive (N,) bool; the region of interest
        keeps them."""
        ...

    @abstractmethod
    def demo_cframes(
        self, demo: Demonstration, held: Held, T_world_gripper: np.ndarray
    ) -> DemoCFrames:
        """The demonstration's C-frames from its replayed tool path (M, 4, 4)."""
        ...

    @abstractmethod
    def check(
        self,
        T_world_gripper: np.ndarray,
        held: Held,
        T_held_cframe: np.ndarray,
        passive: Container,
        T_world_passive: np.ndarray,
        options: CheckOptions,
    ) -> PathChecks:
        """The kind's checks of a tool path (M, 4, 4)."""
        ...

    @abstractmethod
    def warnings(
        self,
        demo: Demonstration,
        held: Held,
        T_world_gripper: np.ndarray,
        recorded: PathChecks,
        options: CheckOptions,
    ) -> tuple[str, ...]:
        """Why the recording may not be this task, one sentence each (empty if it is)."""
        ...

    def refusal_error(self, prepared: PreparedDemonstration) -> PlannerError:
        """The error that refuses to plan a demonstration with warnings."""
        if prepared.recognition is not None and prepared.recognition.ambiguous:
            return UnclearTaskError(prepared.demo.name, prepared.warnings)
        return self.wrong_task(prepared.demo.name, prepared.warnings)

    # ------------------------------------------------------------------ the new instance

    @abstractmethod
    def instance_held(self, prepared: PreparedDemonstration, instance: TaskInstance) -> Held:
        """The held object of a new instance."""
        ...

    @abstractmethod
    def held_cframes(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        arm: BaxterLeftArm,
        options: TransferOptions,
    ) -> list[LipCandidate]:
        """The new held object's C-frames in the order the candidate search tries them."""
        ...

    @abstractmethod
    def passive_cframe(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        held_cframe_world0: np.ndarray,
        same_passive: bool,
    ) -> np.ndarray:
        """``Cs^n`` in the new passive's base frame (4, 4); ``held_cframe_world0`` is the held
        C-frame's origin at the start (3,); ``same_passive``: the demonstration's own passive
        (its observed ``Cs^d`` may be kept)."""
        ...

    def pose_lifts(self, prepared: PreparedDemonstration, instance: TaskInstance) -> np.ndarray:
        """Per guiding pose, how far every C-frame transfer raises it (K,) [m] (zeros: none),
        before any repair's lift."""
        return np.zeros(len(prepared.guiding.T_world_gripper))

    def instance_variants(
        self, prepared: PreparedDemonstration, instance: TaskInstance
    ) -> list[TaskInstance]:
        """The instance as the candidate search tries it, in order: ``instance`` first, then
        any other way of holding its object (a scoop's tool in its own grip)."""
        return [instance]

    @abstractmethod
    def narrowing_weights(
        self, prepared: PreparedDemonstration, options: CheckOptions
    ) -> np.ndarray:
        """Per guiding pose, how much of a narrowing (``Repair.pour_scale``) applies (K,)."""
        ...

    @abstractmethod
    def narrowing_scale(self, prepared: PreparedDemonstration, passive: Container) -> float:
        """The narrowing (≤ 1) that fits the demonstrated wander into ``passive``."""
        ...

    @abstractmethod
    def clearance_lift(
        self, prepared: PreparedDemonstration, instance: TaskInstance, moved: TransferredPoses
    ) -> np.ndarray:
        """Per guiding pose, the lift that restores the demonstrated clearance (K,) [m]."""
        ...

    @abstractmethod
    def collision_repairs(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        candidate: Candidate,
        options: TransferOptions,
    ) -> list[Repair]:
        """Repairs to try, in order, for a candidate that reached the goal but hits the
        passive or the table (empty: none, or none beyond those already queued)."""
        ...

    @abstractmethod
    def task_repairs(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        candidate: Candidate,
        plan: Plan,
        options: TransferOptions,
    ) -> list[Repair]:
        """Repairs to try for a candidate that reached the goal clear of everything but does
        not do its task (``plan`` is its checked plan); empty when there are none left."""
        ...

    @abstractmethod
    def approach_check(
        self, instance: TaskInstance, held: Held, options: CheckOptions
    ) -> Callable[[np.ndarray], str | None]:
        """A check of a re-routed approach (:func:`planner.motion.plan_through_poses`)."""
        ...

    def approach_poses(
        self,
        instance: TaskInstance,
        held: Held,
        T_held_cframe: np.ndarray,
        T_world_first: np.ndarray,
        options: CheckOptions,
    ) -> np.ndarray:
        """Tool poses (A, 4, 4), A ≥ 0, the plan passes through from the start before the
        first transferred guiding pose ``T_world_first`` (4, 4): how the held object is
        carried to where the task begins (a pour's upright pre-pour pose)."""
        return np.empty((0, 4, 4))

    def fill_report(
        self, report: PlanReport, checks: PathChecks, held: Held, options: CheckOptions
    ) -> PlanReport:
        """``report`` with the kind's own fields set from ``checks`` (the shared ones —
        collisions, ``pours_in``, tilts — are set already)."""
        return report

    # ------------------------------------------------------------------ words

    def refusal(self, report: PlanReport) -> list[str]:
        """Why a plan of this kind must not leave for the robot, beyond reaching the goal."""
        reasons = []
        if not report.collision_free:
            steps = report.colliding_steps
            where = f" from step {steps[0]}" if steps else ""
            reasons.append(f"{self.held_words} hits {self.hit_words} at {len(steps)} steps{where}")
        if not report.table_collision_free:
            reasons.append(f"{self.held_words} goes into the table")
        return reasons + self.task_refusal(report)

    def failure_reasons(self, report: PlanReport) -> list[str]:
        """Every failed check of a plan that reached the goal, for people."""
        reasons = []
        if not report.collision_free:
            n = len(report.colliding_steps)
            reasons.append(
                f"{self.held_words} hits {self.hit_words} ({n} of {report.path_steps} steps)"
            )
        if not report.table_collision_free:
            reasons.append(f"{self.held_words} goes into the table")
        return reasons + self.task_failures(report)

    @abstractmethod
    def task_refusal(self, report: PlanReport) -> list[str]:
        """Why the plan does not do this kind's task, for :meth:`refusal` (empty: it does)."""

    @abstractmethod
    def task_failures(self, report: PlanReport) -> list[str]:
        """Every failed check of this kind's task, for :meth:`failure_reasons`."""


def wander_scale(
    prepared: PreparedDemonstration, outline: Callable[[int], np.ndarray], fit_fraction: float
) -> float:
    """Scale (≤ 1) that fits the demonstrated held C-frame's wander around ``Cs^d`` over the
    task rows into ``fit_fraction`` of the inscribed radius of ``outline`` (a passive's
    ``rim_polyline`` or ``cavity_polyline``: count → (count, 2) [m]); 1 without task rows.
    """
    rows = np.asarray(prepared.pour_rows, dtype=bool)
    if not rows.any():
        return 1.0
    offsets = prepared.recorded.cframe_xy_passive[rows] - prepared.cframes.T_passive_cframe[:2, 3]
    wander = float(np.max(np.hypot(offsets[:, 0], offsets[:, 1])))
    inscribed = float(np.min(np.hypot(*outline(256).T)))
    return min(1.0, fit_fraction * inscribed / max(wander, 1e-9))
