"""Plan one instance: transfer, plan and check candidates (held C-frames × passive
headings × repairs) until one passes every check of the task's kind, within a budget. What
differs between kinds (C-frames, checks, repairs' measures) comes from their rules
(:mod:`planner.tasks`)."""

from __future__ import annotations

import functools
import math
import time
from dataclasses import replace

import numpy as np

from planner.cframes import (
    PassiveHeading,
    heading_rad,
)
from planner.errors import InvalidInputError
from planner.motion import MotionOptions, plan_through_poses
from planner.robot import BaxterLeftArm, load_left_arm
from planner.tasks.base import TaskRules
from planner.tasks.rules import rules_for
from planner.transfer.poses import transfer_guiding_poses
from planner.transfer.types import (
    CLEARANCE_RETRY_M,
    Candidate,
    CandidateFrames,
    Method,
    Plan,
    PlanReport,
    PreparedDemonstration,
    Repair,
    TaskInstance,
    TransferOptions,
)

# The passive C-frame's headings the candidate search tries for each held C-frame, in
# order: the demonstrated heading seen from the shoulder first (the arm meets the pour as it
# did in the demonstration: of the study's C-frame misses on real recordings, most were the
# approach to a first guiding pose the arm cannot reach with the paper's heading), then the
# paper's, then the demonstrated heading in the world.
SEARCH_HEADINGS = (
    PassiveHeading.FROM_SHOULDER,
    PassiveHeading.TOWARDS_PRIMARY,
    PassiveHeading.DEMONSTRATION,
)


def plan_transfer(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    method: Method | str = Method.CFRAME,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
) -> Plan:
    """Transfer, plan and check one instance. Kinematic failure is a normal result.

    With ``options.candidate_search`` (C-frames only) the held C-frames of the kind's rules
    (a pour's lips, :func:`~planner.tasks.pour.lip_options`; a scoop's tip) are tried in
    order, each with both :class:`~planner.cframes.PassiveHeading` values (the paper's
    first); a C-frame and heading whose candidate misses the goal is tried next with the
    rules' other ``instance_variants`` (a scoop's tool held as the demonstration holds its
    own misses, then in its own default grip: the arm's joint limits meet one grip or the
    other depending on where the passive stands); the returned plan's instance is the
    variant planned. A candidate that misses the goal is retried once at the demonstrated clearance
    when that lifts it by more than :data:`CLEARANCE_RETRY_M`. A plan that reaches the goal
    but hits the passive or the table is tried again repaired (the rules'
    ``collision_repairs``: a pour's lifts, :func:`~planner.tasks.pour.clearance_lift` then
    ``options.lifts_m``; a scoop's lifts within its contents); one that reaches, is clear
    and still does not do its task (spills, or misses the contents) is tried with the rules'
    ``task_repairs`` (a pour's narrowed, :func:`~planner.tasks.pour.pour_scale`; a scoop's
    wander narrowed, or lowered into the contents). The first plan that passes every check
    (:attr:`PlanReport.passed`) is returned, else the best one (reached and clear first), at
    most ``options.max_candidates`` plans in all; only plans that reach the goal are checked
    during the search. The report says what was tried and changed.
    """
    started = time.perf_counter()
    opt = options or TransferOptions()
    arm = arm or load_left_arm()
    method = Method.parse(method)
    rules = rules_for(prepared.kind)
    if prepared.warnings and not opt.allow_non_pour:
        raise rules.refusal_error(prepared)
    q_start = prepared.q_start if instance.q_start is None else arm.check_q(instance.q_start)
    if not arm.within_limits(q_start, tol=1e-6):
        raise InvalidInputError("start configuration is outside the joint limits")
    search = opt.candidate_search and method is Method.CFRAME
    # The candidates' checks stop at their first hit (the search needs only the verdicts);
    # the last candidate's list every hit, and a plan returned that was not the last is
    # checked again so (:func:`_listed`).
    quick = _first_hits_only(opt)
    best: Plan | None = None  # the best candidate that reached the goal, checked
    # what ``best`` was checked from, and whether its hits are listed
    best_of: tuple[Candidate, TaskInstance, bool] | None = None
    first_miss: tuple[Candidate, TaskInstance] | None = None  # checked only if none reaches
    tried = 0
    headings = list(SEARCH_HEADINGS) if search else [PassiveHeading.TOWARDS_PRIMARY]
    groups = _frames(prepared, instance, arm, opt, rules, headings, search)
    for group in groups:
        # a frame's other variants (a scoop's other grip) only when its first misses the goal
        for instance, frame in group:
            reached = False
            queue = [Repair()]
            while queue:
                repair = queue.pop(0)
                # Re-routing costs ~10× a direct plan: only the first candidate may re-route (and
                # the same one planned again without its approach poses).
                first = tried == 0 or (tried == 1 and not repair.approach and best is None)
                motion = opt.motion if first else replace(opt.motion, reroute_attempts=0)
                candidate = _plan_candidate(
                    prepared, instance, method, opt, arm, q_start, frame, repair, motion, rules
                )
                tried += 1
                if not candidate.reached:
                    first_miss = first_miss or (candidate, instance)
                    if tried >= opt.max_candidates:
                        break
                    # The kind's approach poses (a pour's upright pre-pour pose) are one more
                    # pose to reach: without them the plan may still pass every check.
                    if len(candidate.T_world_approach) and candidate.repair.approach:
                        queue = [replace(candidate.repair, approach=False)]
                        continue
                    # A primary much taller than the demonstration's can miss only because its
                    # body is carried too low: try it at the demonstrated clearance once.
                    if search and not candidate.repair.lifted:
                        lift = rules.clearance_lift(prepared, instance, candidate.moved)
                        if lift.max() > CLEARANCE_RETRY_M:
                            queue = [replace(candidate.repair, lift_m=lift)]
                            continue
                    break  # other frames, if any
                reached = True
                last = not search or tried >= opt.max_candidates
                plan = _checked(
                    candidate, prepared, instance, method, opt if last else quick, rules
                )
                if best is None or _rank(plan.report) > _rank(best.report):
                    best, best_of = plan, (candidate, instance, last)
                r = plan.report
                if r.passed or tried >= opt.max_candidates or not search:
                    assert best_of is not None
                    best = _listed(best, best_of, prepared, method, opt, rules)
                    return _finish(best, tried, started)
                clear = r.collision_free and r.table_collision_free
                repairs = (
                    [] if clear else rules.collision_repairs(prepared, instance, candidate, opt)
                )
                if repairs:
                    queue = repairs
                elif (
                    clear
                    and not r.does_task
                    and (more := rules.task_repairs(prepared, instance, candidate, plan, opt))
                ):
                    queue = more
                elif clear:
                    break
            if reached or tried >= opt.max_candidates:
                break
        if tried >= opt.max_candidates:
            break
    if best is None:
        assert first_miss is not None
        best = _checked(first_miss[0], prepared, first_miss[1], method, opt, rules)
    else:
        assert best_of is not None
        best = _listed(best, best_of, prepared, method, opt, rules)
    return _finish(best, tried, started)


def _first_hits_only(opt: TransferOptions) -> TransferOptions:
    """``opt`` with checks that stop at their first hit (:attr:`CheckOptions.list_hits`)."""
    try:
        return _first_hits_only_of(opt)
    except TypeError:  # options that do not hash (lifts given as a list): made each time
        return replace(opt, checks=replace(opt.checks, list_hits=False))


@functools.lru_cache(maxsize=16)
def _first_hits_only_of(opt: TransferOptions) -> TransferOptions:
    return replace(opt, checks=replace(opt.checks, list_hits=False))


def _listed(
    plan: Plan,
    checked_from: tuple[Candidate, TaskInstance, bool],
    prepared: PreparedDemonstration,
    method: Method,
    opt: TransferOptions,
    rules: TaskRules,
) -> Plan:
    """``plan`` as :func:`_checked` with ``opt`` makes it: itself when its hits were listed
    (``checked_from[2]``) or it hit nothing, else checked again with every hit listed."""
    candidate, instance, listed = checked_from
    r = plan.report
    if listed or (r.collision_free and r.table_collision_free):
        return plan
    return _checked(candidate, prepared, instance, method, opt, rules)


def _frames(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    arm: BaxterLeftArm,
    opt: TransferOptions,
    rules: TaskRules,
    headings: list[PassiveHeading],
    search: bool,
) -> list[list[tuple[TaskInstance, CandidateFrames]]]:
    """The candidates' instances and C-frames in the order they are tried, grouped by
    frame: the held C-frames × headings, each with the rules' instance variants of it in
    order (a scoop's tool in its other grip; one variant: groups of one)."""
    variants = rules.instance_variants(prepared, instance) if search else [instance]
    per_variant = []
    for task in variants:
        lips = rules.held_cframes(prepared, task, arm, opt)
        per_variant.append(
            [
                (task, CandidateFrames(lip, h))
                for lip in (lips if search else lips[:1])
                for h in headings
            ]
        )
    longest = max(len(f) for f in per_variant)
    return [[f[i] for f in per_variant if i < len(f)] for i in range(longest)]


def _rank(r: PlanReport) -> tuple[bool, ...]:
    clear = r.collision_free and r.table_collision_free
    return (r.passed, r.reached_goal and clear, r.reached_goal and r.does_task, r.reached_goal)


def _finish(plan: Plan, tried: int, started: float) -> Plan:
    report = replace(
        plan.report,
        candidates_tried=tried,
        planning_time_s=time.perf_counter() - started,
    )
    return replace(plan, report=report)


def _plan_candidate(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    method: Method,
    opt: TransferOptions,
    arm: BaxterLeftArm,
    q_start: np.ndarray,
    frame: CandidateFrames,
    repair: Repair,
    motion: MotionOptions,
    rules: TaskRules,
) -> Candidate:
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
    held = rules.instance_held(prepared, instance)
    approach = (
        rules.approach_poses(instance, held, moved.T_primary_cframe, goals[0], opt.checks)
        if repair.approach
        else np.empty((0, 4, 4))
    )
    clearance = rules.approach_check(instance, held, opt.checks)
    path = plan_through_poses(arm, q_start, np.concatenate([approach, goals]), motion, clearance)
    return Candidate(frame, repair, moved, path, approach)


def _checked(
    candidate: Candidate,
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    method: Method,
    opt: TransferOptions,
    rules: TaskRules,
) -> Plan:
    """The checks of a planned candidate and the plan with its report."""
    moved, path, repair = candidate.moved, candidate.path, candidate.repair
    T_world_primary = path.T_world_gripper @ moved.T_gripper_primary
    held = rules.instance_held(prepared, instance)
    checks = rules.check(
        path.T_world_gripper,
        held,
        moved.T_primary_cframe,
        instance.passive,
        np.asarray(instance.T_world_passive),
        opt.checks,
    )
    message = path.message
    if not candidate.reached and not checks.table_collision_free:
        # The best a failed search returns is a fallback path: say first that it goes into
        # the table (it must never be mistaken for a plan to play).
        message = f"the held object goes into the table on this unfinished path; {message}"
    report = PlanReport(
        status=path.status.value,
        reached_goal=candidate.reached,
        message=message,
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
        task=prepared.kind.value,
        approach_poses=len(candidate.T_world_approach),
    )
    report = rules.fill_report(report, checks, held, opt.checks)
    return Plan(
        method=method,
        instance=instance,
        q=path.q,
        T_world_gripper=path.T_world_gripper,
        T_world_primary_cframe=T_world_primary @ moved.T_primary_cframe,
        T_world_passive_cframe=moved.T_world_passive_cframe,
        T_primary_cframe=moved.T_primary_cframe,
        T_gripper_primary=moved.T_gripper_primary,
        guiding_T_world_gripper=np.concatenate([candidate.T_world_approach, moved.T_world_gripper]),
        segment=path.segment,
        checks=checks,
        report=report,
    )
