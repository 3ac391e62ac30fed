"""What became of one recording tried on one instance, and how failed plans compare."""

from __future__ import annotations

from enum import StrEnum

from planner.transfer import PlanReport

__all__ = ["AttemptOutcome", "FailureKind", "failure_kind", "plan_quality"]


class AttemptOutcome(StrEnum):
    PASSED = "passed"  # planned and passed every check (PlanReport.passed)
    FAILED = "failed"  # planned, but some check failed
    ERROR = "error"  # the planner refused (e.g. not a pour, an undefined C-frame)
    NOT_TRIED = "not_tried"  # a recording ranked earlier passed, or the budget was spent


class FailureKind(StrEnum):
    """The first failed check of a plan, in the order a person would fix them."""

    NONE = "none"
    UNREACHABLE = "unreachable"  # the arm cannot reach every transferred pose
    HITS_PASSIVE = "hits the passive"
    HITS_TABLE = "hits the table"
    SPILLS = "spills"  # reaches, clear, but does not pour into the opening
    ERROR = "planner error"


def failure_kind(report: PlanReport | None) -> FailureKind:
    """The first failed check of ``report``; ``ERROR`` when there is no report."""
    if report is None:
        return FailureKind.ERROR
    if report.passed:
        return FailureKind.NONE
    if not report.reached_goal:
        return FailureKind.UNREACHABLE
    if not report.collision_free:
        return FailureKind.HITS_PASSIVE
    if not report.table_collision_free:
        return FailureKind.HITS_TABLE
    return FailureKind.SPILLS


def plan_quality(report: PlanReport) -> tuple[bool, bool, bool, bool]:
    """Sort key of plans, best last: passes, then reached and clear, then reached and pours
    in, then reached (the candidate search's own order of merit)."""
    clear = report.collision_free and report.table_collision_free
    return (
        report.passed,
        report.reached_goal and clear,
        report.reached_goal and report.pours_in,
        report.reached_goal,
    )
