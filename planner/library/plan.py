"""Plan from a library: try the ranked recordings within a budget, keep the first plan that
passes every check, else the best one, and say why every other recording was not taken."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from planner.errors import PlannerError
from planner.explain import failure_reasons
from planner.library.errors import LibraryError, NoLibraryPlanError
from planner.library.library import DemonstrationLibrary
from planner.library.outcomes import AttemptOutcome, FailureKind, failure_kind, plan_quality
from planner.library.ranking import RankedDemonstration, SuccessPrior, rank_demonstrations
from planner.robot import BaxterLeftArm, load_left_arm
from planner.transfer import (
    MAX_CANDIDATES,
    Method,
    Plan,
    PlanReport,
    TaskInstance,
    TransferOptions,
    plan_transfer,
)

__all__ = ["LibraryAttempt", "LibraryBudget", "LibraryPlan", "plan_from_library"]

DEFAULT_MAX_RECORDINGS = 4


@dataclass(frozen=True)
class LibraryBudget:
    """How much a library plan may try.

    Attributes:
        max_recordings: Recordings planned at most (in rank order).
        max_plans: Candidate plans at most, summed over the recordings
            (:attr:`~planner.transfer.PlanReport.candidates_tried`); a recording gets at most
            what is left, and none once it is spent. The default never cuts a recording's
            own candidate search short.

    Raises:
        LibraryError: A limit below 1.
    """

    max_recordings: int = DEFAULT_MAX_RECORDINGS
    max_plans: int = DEFAULT_MAX_RECORDINGS * MAX_CANDIDATES

    def __post_init__(self) -> None:
        for name in ("max_recordings", "max_plans"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise LibraryError(f"budget {name} must be a whole number ≥ 1, got {value!r}")


@dataclass(frozen=True)
class LibraryAttempt:
    """One recording of the library for one instance.

    Attributes:
        demonstration: The recording's name.
        ranking: Where the ranking put it, and why.
        outcome: Planned and passed, planned and failed, refused, or not tried.
        reason: For people: what failed, the planner's refusal, or why it was not tried.
        report: The plan's report (planned attempts only).
        max_candidates: Candidate plans it was allowed (0 when not tried).
        taken: This attempt's plan is the library plan.
    """

    demonstration: str
    ranking: RankedDemonstration
    outcome: AttemptOutcome
    reason: str
    report: PlanReport | None = None
    max_candidates: int = 0
    taken: bool = False

    @property
    def failure(self) -> FailureKind:
        """The first failed check (``NONE`` when it passed; ``ERROR`` when refused)."""
        if self.outcome is AttemptOutcome.NOT_TRIED:
            return FailureKind.NONE
        return failure_kind(self.report)


@dataclass(frozen=True)
class LibraryPlan:
    """A plan made from a library.

    Attributes:
        plan: The plan that passed every check, or the best one when none did.
        demonstration: The recording it was made from.
        attempts: Every recording of the library in rank order: tried or not, and why it was
            or was not taken.
        planning_time_s: Wall time of the whole library plan [s].
    """

    plan: Plan
    demonstration: str
    attempts: tuple[LibraryAttempt, ...]
    planning_time_s: float = 0.0

    @property
    def passed(self) -> bool:
        return self.plan.report.passed

    @property
    def tried(self) -> tuple[LibraryAttempt, ...]:
        return tuple(a for a in self.attempts if a.outcome is not AttemptOutcome.NOT_TRIED)

    @property
    def plans_computed(self) -> int:
        return sum(a.report.candidates_tried for a in self.attempts if a.report is not None)

    @property
    def reason(self) -> str | None:
        """Why no recording passed (``None`` when the plan passed)."""
        if self.passed:
            return None
        taken = next(a for a in self.attempts if a.taken)
        return (
            f"none of the {len(self.tried)} recording(s) tried passes every check; the best, "
            f"{self.demonstration}: {taken.reason}"
        )


def _reasons(plan: Plan) -> str:
    segment = plan.segment
    reasons = failure_reasons(
        plan.report,
        q_last=plan.q[-1] if len(plan.q) else None,
        goal_index=int(segment[-1]) if len(segment) else None,
        goal_count=len(plan.guiding_T_world_gripper),
    )
    return "; ".join(reasons) or "passes every check"


def plan_from_library(
    library: DemonstrationLibrary,
    instance: TaskInstance,
    method: Method | str = Method.CFRAME,
    options: TransferOptions | None = None,
    budget: LibraryBudget | None = None,
    prior: SuccessPrior | None = None,
    arm: BaxterLeftArm | None = None,
) -> LibraryPlan:
    """Plan ``instance`` from the library's recordings in the order of
    :func:`~planner.library.ranking.rank_demonstrations`.

    Each recording is planned with :func:`~planner.transfer.plan_transfer` (its own candidate
    search, at most what is left of ``budget.max_plans``) until one passes every check
    (:attr:`~planner.transfer.PlanReport.passed`) or ``budget.max_recordings`` were planned.
    A recording the planner refuses (:class:`~planner.errors.PlannerError`, e.g. not a pour)
    counts as planned. The first plan that passes is returned, else the best one
    (:func:`~planner.library.outcomes.plan_quality`, the earlier rank on a tie); so a
    library plan never fails where its first-ranked recording passes.

    Raises:
        NoLibraryPlanError: Every recording tried was refused by the planner.
    """
    started = time.perf_counter()
    opt = options or TransferOptions()
    budget = budget or LibraryBudget()
    arm = arm or load_left_arm()
    ranked = rank_demonstrations(library, instance, prior)
    attempts: list[LibraryAttempt] = []
    plans: dict[str, Plan] = {}
    best: Plan | None = None
    best_name = ""
    used = 0
    for r in ranked:
        planned = len([a for a in attempts if a.outcome is not AttemptOutcome.NOT_TRIED])
        if best is not None and best.report.passed:
            why = f"not needed: {best_name}, ranked earlier, passes every check"
            attempts.append(LibraryAttempt(r.name, r, AttemptOutcome.NOT_TRIED, why))
            continue
        if planned >= budget.max_recordings or used >= budget.max_plans:
            why = (
                f"not tried: the budget of {budget.max_recordings} recording(s) and "
                f"{budget.max_plans} plan(s) was spent"
            )
            attempts.append(LibraryAttempt(r.name, r, AttemptOutcome.NOT_TRIED, why))
            continue
        allowed = min(opt.max_candidates, budget.max_plans - used)
        try:
            plan = plan_transfer(
                library.get(r.name), instance, method, replace(opt, max_candidates=allowed), arm
            )
        except PlannerError as exc:
            why = f"{type(exc).__name__}: {exc}"
            attempts.append(LibraryAttempt(r.name, r, AttemptOutcome.ERROR, why, None, allowed))
            continue
        used += plan.report.candidates_tried
        plans[r.name] = plan
        outcome = AttemptOutcome.PASSED if plan.report.passed else AttemptOutcome.FAILED
        attempts.append(LibraryAttempt(r.name, r, outcome, _reasons(plan), plan.report, allowed))
        if best is None or plan_quality(plan.report) > plan_quality(best.report):
            best, best_name = plan, r.name
    if best is None:
        raise NoLibraryPlanError({a.demonstration: a.reason for a in attempts if a.reason})
    attempts = [replace(a, taken=True) if a.demonstration == best_name else a for a in attempts]
    return LibraryPlan(best, best_name, tuple(attempts), time.perf_counter() - started)
