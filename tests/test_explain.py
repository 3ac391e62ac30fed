"""Failure messages for people: what the arm could not do, where, and which joint stopped it."""

from __future__ import annotations

import dataclasses

import numpy as np

from planner.explain import failure_reasons, joints_at_limits, pose_ordinal
from planner.presets import get_preset
from planner.robot import JOINT_LOWER, JOINT_UPPER, BaxterLeftArm
from planner.transfer import PreparedDemonstration, TaskInstance, plan_transfer


def test_joints_at_limits_by_short_name() -> None:
    q = (JOINT_LOWER + JOINT_UPPER) / 2
    assert joints_at_limits(q) == ()
    q[5] = JOINT_UPPER[5]
    q[0] = JOINT_LOWER[0] + 1e-4
    assert joints_at_limits(q) == ("s0", "w1")


def test_pose_ordinal() -> None:
    assert pose_ordinal(0, 7) == "the first pose of the pour"
    assert pose_ordinal(6, 7) == "the last pose of the pour"
    assert pose_ordinal(2, 7) == "pose 3 of 7 of the pour"
    assert pose_ordinal(0, 7, "scoop") == "the first pose of the scoop"


def test_an_unreachable_plan_is_told_without_iteration_counts(
    prepared1: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    task = prepared1.demo.task
    plan = plan_transfer(
        prepared1,
        TaskInstance.on_table(task.primary, task.passive, 1.043, 0.681, 0.0),
        "baseline",
        arm=arm,
    )
    r = plan.report
    assert not r.reached_goal
    (reason,) = failure_reasons(
        r, plan.q[-1], int(plan.segment[-1]), len(plan.guiding_T_world_gripper)
    )
    assert reason.startswith("the arm cannot reach pose ") or "first pose" in reason
    assert "iteration" not in reason and "goal pose" not in reason
    # The joints at their limits are named when the last row holds one there.
    q_at = np.array(plan.q[-1])
    q_at[5] = JOINT_UPPER[5]
    limited = dataclasses.replace(r, status="joint_limit")
    (at_limit,) = failure_reasons(limited, q_at, 0, 7)
    assert at_limit.startswith("the arm cannot reach the first pose of the pour from here")
    assert "(joint w1 at its limit)" in at_limit


def test_collision_and_spill_are_named(
    prepared1: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    can, tall = get_preset("tomato_soup_can").container, get_preset("master_chef_can").container
    plan = plan_transfer(
        prepared1, TaskInstance.on_table(can, tall, 0.85, 0.30, 0.0), "baseline", arm=arm
    )
    r = plan.report
    assert r.reached_goal and not r.collision_free
    reasons = failure_reasons(r)
    assert any(
        f"hits the passive ({len(r.colliding_steps)} of {r.path_steps} steps)" in s for s in reasons
    )
    passed = plan_transfer(
        prepared1,
        TaskInstance.on_table(
            prepared1.demo.task.primary, prepared1.demo.task.passive, 0.9, 0.2, 0.0
        ),
        arm=arm,
    )
    assert passed.report.passed and failure_reasons(passed.report) == ()
    spilled = dataclasses.replace(passed.report, pours_in=False, max_tilt_outside_deg=70.0)
    assert failure_reasons(spilled) == (
        "it would spill: tilted 70° outside the rim (pours from 40°)",
    )
