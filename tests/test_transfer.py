"""Transfer: identity on the demonstration, plans for new instances, and their reports."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_arrays_close, jumping_arm_texts

from planner.cframes import heading_rad, primary_cframe
from planner.checks import check_path
from planner.containers import Container
from planner.demonstration import load_demonstration_texts
from planner.errors import InvalidInputError, ReplayBudgetError
from planner.motion import MotionOptions
from planner.presets import parse_container
from planner.robot import load_left_arm
from planner.transfer import (
    REPLAY_MIN_STEPS,
    REPLAY_STEPS_PER_ROW,
    Method,
    PlanReport,
    TaskInstance,
    TransferOptions,
    check_replay_budget,
    clearance_lift,
    plan_transfer,
    pour_scale,
    prepare_demonstration,
    transfer_guiding_poses,
)


@pytest.mark.parametrize("which", ["prepared1", "prepared2"])
@pytest.mark.parametrize("method", list(Method))
def test_transfer_onto_own_instance_is_identity(
    which: str, method: Method, request: pytest.FixtureRequest
) -> None:
    prepared = request.getfixturevalue(which)
    demo = prepared.demo
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    moved = transfer_guiding_poses(prepared, instance, method)
    assert_arrays_close(moved.T_world_gripper, prepared.guiding.T_world_gripper, atol=1e-9)


def test_cframe_transfer_keeps_primary_cframe_relative_to_passive_cframe(prepared1) -> None:  # type: ignore[no-untyped-def]
    """Step 4's invariant: T_Cs_Cr(i) is the same in the demonstration and the new instance."""
    demo = prepared1.demo
    instance = TaskInstance.on_table(
        Container(0.045, 0.03, 5, 0.14), Container(0.06, 0.1, 0.7, 0.08), 0.95, 0.1, 0.7
    )
    moved = transfer_guiding_poses(prepared1, instance, Method.CFRAME)
    T_demo_cs = np.asarray(demo.T_world_passive) @ prepared1.cframes.T_passive_cframe
    T_demo_cr = (
        prepared1.guiding.T_world_gripper
        @ prepared1.T_gripper_primary
        @ prepared1.cframes.T_primary_cframe
    )
    T_new_cr = moved.T_world_gripper @ moved.T_gripper_primary @ moved.T_primary_cframe
    demo_rel = np.linalg.inv(T_demo_cs)[None] @ T_demo_cr
    new_rel = np.linalg.inv(moved.T_world_passive_cframe)[None] @ T_new_cr
    assert_arrays_close(new_rel, demo_rel, atol=1e-9)


def test_baseline_transfer_keeps_tool_relative_to_passive_base(prepared1) -> None:  # type: ignore[no-untyped-def]
    instance = TaskInstance.on_table(
        Container(0.045, 0.03, 5, 0.14), Container(0.06, 0.1, 0.7, 0.08), 0.95, 0.1, 0.7
    )
    moved = transfer_guiding_poses(prepared1, instance, Method.BASELINE)
    rel = np.linalg.inv(instance.T_world_passive)[None] @ moved.T_world_gripper
    assert_arrays_close(rel, prepared1.guiding.T_passive_gripper, atol=1e-9)


def test_own_instance_plans_pour_in_without_collision(prepared1) -> None:  # type: ignore[no-untyped-def]
    demo = prepared1.demo
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    for method in Method:
        plan = plan_transfer(prepared1, instance, method)
        r = plan.report
        assert r.reached_goal and r.collision_free and r.table_collision_free and r.pours_in
        assert plan.q.shape == (r.path_steps, 7)
        assert plan.T_world_primary_cframe.shape == (r.path_steps, 4, 4)


def test_tall_primary_into_short_bowl_cframe_beats_baseline(prepared1) -> None:  # type: ignore[no-untyped-def]
    """A chips can poured into the bowl moved across the table: the baseline replays the
    soup can's gripper poses, so the taller can's lip hangs far from the opening."""
    instance = TaskInstance.on_table(
        parse_container("chips_can"), parse_container("bowl"), 0.9, 0.0, 0.0
    )
    cframe = plan_transfer(prepared1, instance, "cframe").report
    baseline = plan_transfer(prepared1, instance, "baseline").report
    assert cframe.reached_goal and baseline.reached_goal
    assert cframe.pours_in and not baseline.pours_in
    assert cframe.max_tilt_outside_deg < baseline.max_tilt_outside_deg


def test_unknown_method_and_bad_instances_are_rejected(prepared1) -> None:  # type: ignore[no-untyped-def]
    demo = prepared1.demo
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    with pytest.raises(InvalidInputError, match="cframe, baseline"):
        plan_transfer(prepared1, instance, "teleport")
    with pytest.raises(InvalidInputError, match="finite"):
        TaskInstance.on_table(demo.task.primary, demo.task.passive, float("nan"), 0.0, 0.0)
    with pytest.raises(InvalidInputError, match="reach"):
        TaskInstance.on_table(demo.task.primary, demo.task.passive, 3.0, 0.0, 0.0)
    tilted = np.array(demo.T_world_passive)
    tilted[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    with pytest.raises(InvalidInputError, match="upright"):
        TaskInstance(demo.task.primary, demo.task.passive, tilted)
    with pytest.raises(InvalidInputError, match="q_start"):
        TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive, np.zeros(3))


# ------------------------------------------------------------ lips, search and repairs (#10)

ALL_PREPARED = ["prepared1", "prepared2", "prepared3", "prepared4"]


def _passes(r: PlanReport) -> bool:
    return r.reached_goal and r.collision_free and r.table_collision_free and r.pours_in


@pytest.mark.parametrize("which", ALL_PREPARED)
def test_identity_transfer_reproduces_the_recorded_pour(
    which: str, request: pytest.FixtureRequest
) -> None:
    """Onto its own objects and pose, every method pours in without collisions whenever the
    recorded path itself does (the shipped recordings all do)."""
    prepared = request.getfixturevalue(which)
    rec = prepared.recorded
    assert rec.pours_in and rec.collision_free and rec.table_collision_free
    demo = prepared.demo
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    for options in (TransferOptions(), TransferOptions(lip_rule="paper", candidate_search=False)):
        for method in Method:
            report = plan_transfer(prepared, instance, method, options).report
            assert _passes(report), (method, options.lip_rule, report)
            assert report.candidates_tried == 1 and report.lift_m == 0.0


@pytest.mark.parametrize("which", ALL_PREPARED)
def test_region_of_interest_covers_the_recorded_pour(
    which: str, request: pytest.FixtureRequest
) -> None:
    prepared = request.getfixturevalue(which)
    pouring = np.flatnonzero(prepared.pour_rows)
    assert len(pouring) > 50  # the shipped demonstrations all pour near their passive
    rows = prepared.guiding.rows
    assert rows[0] <= pouring[0] and rows[-1] >= pouring[-1]


def test_demonstrated_lip_is_a_quarter_turn_from_the_fingers(prepared3, prepared4) -> None:  # type: ignore[no-untyped-def]
    """The sideways demonstrations pour from ±90° about the can (REFERENCE §4)."""
    left = np.degrees(heading_rad(prepared3.cframes.T_primary_cframe))
    right = np.degrees(heading_rad(prepared4.cframes.T_primary_cframe))
    assert 60.0 <= left <= 120.0 and -120.0 <= right <= -60.0


def test_demonstration_lip_rule_keeps_the_grasp_where_the_paper_rule_turns_it(prepared3) -> None:  # type: ignore[no-untyped-def]
    """A slightly different can ahead of the hand: the paper puts the lip on the line to the
    bowl, a large turn from where the person poured; the demonstration rule keeps it, and only
    that plan gets there."""
    instance = TaskInstance.on_table(
        Container(0.034, 0.034, 2, 0.105), parse_container("bowl"), 0.95, 0.05, 0.0
    )
    demo_heading = np.degrees(heading_rad(prepared3.cframes.T_primary_cframe))
    paper = plan_transfer(
        prepared3, instance, "cframe", TransferOptions(lip_rule="paper", candidate_search=False)
    ).report
    ours = plan_transfer(prepared3, instance, "cframe").report
    assert ours.lip_rule == "demonstration" and paper.lip_rule == "paper"
    assert abs(ours.lip_angle_deg - demo_heading) < 1e-6
    assert abs((paper.lip_angle_deg - demo_heading + 180) % 360 - 180) > 60.0
    assert _passes(ours) and ours.candidates_tried == 1
    assert not paper.reached_goal


def test_paper_rule_without_search_is_the_published_transfer(prepared1) -> None:  # type: ignore[no-untyped-def]
    """Step 4 with the paper's Crⁿ, recomputed here from ``primary_cframe`` directly."""
    primary = Container(0.045, 0.03, 5, 0.14)
    instance = TaskInstance.on_table(primary, Container(0.06, 0.1, 0.7, 0.08), 0.95, 0.1, 0.7)
    moved = transfer_guiding_poses(prepared1, instance, Method.CFRAME, lip_rule="paper")
    grasp = prepared1.demo.task.grasp.T_gripper_base(primary)
    T_world_primary0 = load_left_arm().fk(prepared1.q_start) @ grasp
    expected = primary_cframe(primary, T_world_primary0, np.asarray(instance.T_world_passive))
    assert_arrays_close(moved.T_primary_cframe, expected)
    plan = plan_transfer(
        prepared1, instance, "cframe", TransferOptions(lip_rule="paper", candidate_search=False)
    )
    assert_arrays_close(plan.T_primary_cframe, expected)
    assert plan.report.candidates_tried == 1


def test_clearance_lift_repairs_a_tall_primary_over_a_short_bowl(prepared1) -> None:  # type: ignore[no-untyped-def]
    """A chips can (24 cm) carried along the soup can's lip path hangs its body through the
    bowl; lifting each pose to the demonstrated clearance clears it and still pours in."""
    instance = TaskInstance.on_table(
        parse_container("chips_can"), parse_container("bowl"), 0.79, 0.07, 0.59
    )
    plain = plan_transfer(prepared1, instance, "cframe", TransferOptions(candidate_search=False))
    assert plain.report.reached_goal
    assert not (plain.report.collision_free and plain.report.table_collision_free)
    moved = transfer_guiding_poses(prepared1, instance, Method.CFRAME)
    lift = clearance_lift(prepared1, instance, moved)
    # the can is 14 cm taller: upright poses need about that, the deepest tilt much less
    assert 0.10 <= lift.max() <= 0.16
    repaired = plan_transfer(prepared1, instance, "cframe")
    assert _passes(repaired.report)
    assert repaired.report.lift_m > 0.05 and repaired.report.candidates_tried >= 2


@pytest.mark.parametrize(
    ("which", "where", "options"),
    [
        ("prepared1", (0.79, 0.07, 0.59), TransferOptions(candidate_search=False)),
        ("prepared4", (0.94, 0.68, 0.43), TransferOptions(max_candidates=3)),  # none passes
    ],
)
def test_a_returned_plan_that_hits_lists_every_hit(which, where, options, request) -> None:  # type: ignore[no-untyped-def]
    """The search checks its candidates only up to their first hit: the plan it returns is
    checked with every hit listed, as :func:`check_path` finds them."""
    instance = TaskInstance.on_table(parse_container("chips_can"), parse_container("bowl"), *where)
    plan = plan_transfer(request.getfixturevalue(which), instance, "cframe", options)
    full = check_path(
        plan.T_world_gripper @ plan.T_gripper_primary,
        plan.T_primary_cframe,
        instance.primary,
        instance.passive,
        np.asarray(instance.T_world_passive),
    )
    assert len(full.colliding_steps) + len(full.table_steps) > 1
    assert plan.checks.colliding_steps == plan.report.colliding_steps == full.colliding_steps
    assert plan.checks.table_steps == full.table_steps


def test_options_that_do_not_hash_plan_as_their_tuple_form(prepared1) -> None:  # type: ignore[no-untyped-def]
    instance = TaskInstance.on_table(
        parse_container("chips_can"), parse_container("bowl"), 0.79, 0.07, 0.59
    )
    listed = plan_transfer(prepared1, instance, "cframe", TransferOptions(lifts_m=[0.02, 0.05]))
    tupled = plan_transfer(prepared1, instance, "cframe", TransferOptions(lifts_m=(0.02, 0.05)))
    assert replace(listed.report, planning_time_s=0.0) == replace(
        tupled.report, planning_time_s=0.0
    )


def test_narrowed_pour_fits_a_sloppy_plate_pour_into_a_narrow_can(prepared2) -> None:  # type: ignore[no-untyped-def]
    """Demonstration #2 lets the lip wander ~9 cm over a plate; into a 5 cm can that spills
    unless the wander around the C-frame is narrowed."""
    passive = parse_container("master_chef_can")
    scale = pour_scale(prepared2, passive)
    assert 0.3 < scale < 0.8
    assert pour_scale(prepared2, Container(0.2, 0.2, 2, 0.03)) == 1.0  # wide enough as it is
    instance = TaskInstance.on_table(parse_container("tomato_soup_can"), passive, 0.79, 0.07, 0.59)
    plain = plan_transfer(prepared2, instance, "cframe", TransferOptions(candidate_search=False))
    assert plain.report.reached_goal and not plain.report.pours_in
    repaired = plan_transfer(prepared2, instance, "cframe").report
    assert _passes(repaired) and repaired.pour_scale == pytest.approx(scale)


def test_search_is_bounded_and_reports_what_it_tried(prepared4) -> None:  # type: ignore[no-untyped-def]
    """An instance no candidate solves: the search stops at its budget with the best plan."""
    instance = TaskInstance.on_table(
        parse_container("chips_can"), parse_container("bowl"), 0.94, 0.68, 0.43
    )
    options = TransferOptions(max_candidates=3)
    report = plan_transfer(prepared4, instance, "cframe", options).report
    assert 1 <= report.candidates_tried <= 3
    assert not _passes(report)
    with pytest.raises(InvalidInputError, match="lip rule"):
        TransferOptions(lip_rule="sideways")
    with pytest.raises(InvalidInputError, match="max_candidates"):
        TransferOptions(max_candidates=0)


def test_demonstrated_heading_keeps_the_pour_turned_as_in_the_world(prepared3) -> None:  # type: ignore[no-untyped-def]
    """With ``passive_heading = demonstration`` Csⁿ has the demonstrated Cs's world rotation,
    and Step 4's invariant T_Cs_Cr(i) still holds."""
    instance = TaskInstance.on_table(
        parse_container("master_chef_can"), parse_container("bowl"), 0.8, 0.6, 0.3
    )
    moved = transfer_guiding_poses(
        prepared3, instance, Method.CFRAME, passive_heading="demonstration"
    )
    T_demo_cs = np.asarray(prepared3.demo.T_world_passive) @ prepared3.cframes.T_passive_cframe
    assert_arrays_close(moved.T_world_passive_cframe[:3, :3], T_demo_cs[:3, :3])
    assert_arrays_close(
        moved.T_world_passive_cframe[:3, 3],
        np.asarray(instance.T_world_passive)[:3, 3] + [0, 0, instance.passive.h],
    )
    T_demo_cr = prepared3.guiding.T_world_gripper @ prepared3.T_gripper_primary
    T_demo_cr = T_demo_cr @ prepared3.cframes.T_primary_cframe
    T_new_cr = moved.T_world_gripper @ moved.T_gripper_primary @ moved.T_primary_cframe
    assert_arrays_close(
        np.linalg.inv(moved.T_world_passive_cframe)[None] @ T_new_cr,
        np.linalg.inv(T_demo_cs)[None] @ T_demo_cr,
        atol=1e-9,
    )
    towards = transfer_guiding_poses(prepared3, instance, Method.CFRAME)
    assert not np.allclose(towards.T_world_passive_cframe[:3, :3], T_demo_cs[:3, :3])


def test_passed_is_exactly_what_export_accepts(prepared1) -> None:  # type: ignore[no-untyped-def]
    from dataclasses import replace

    from planner.export import export_refusal

    demo = prepared1.demo
    good = plan_transfer(
        prepared1, TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    ).report
    variants = [good] + [
        replace(good, **{name: False})
        for name in ("reached_goal", "collision_free", "table_collision_free", "pours_in")
    ]
    for report in variants:
        assert report.passed == (export_refusal(report) is None)
    assert good.passed and not any(r.passed for r in variants[1:])


def test_a_jumping_arm_is_refused_before_its_replay_is_computed(arm) -> None:  # type: ignore[no-untyped-def]
    joints, poses, task = jumping_arm_texts(600)
    demo = load_demonstration_texts(joints, poses, task, "jumping")
    with pytest.raises(ReplayBudgetError) as info:
        prepare_demonstration(demo, arm=arm)
    assert info.value.rows == 600
    assert info.value.limit == max(REPLAY_MIN_STEPS, REPLAY_STEPS_PER_ROW * 600)
    assert info.value.steps > 10 * info.value.limit  # ~36 steps a row
    assert "joint_angles.csv" in str(info.value)


def test_shipped_replays_stay_far_inside_their_budget(prepared1, prepared2) -> None:  # type: ignore[no-untyped-def]
    for prepared in (prepared1, prepared2):
        rows = len(prepared.demo.recording.q_left)
        steps = check_replay_budget(
            prepared.T_world_gripper[0], prepared.guiding.T_world_gripper, rows, MotionOptions()
        )
        assert steps < 0.1 * REPLAY_STEPS_PER_ROW * rows
        assert len(prepared.replay.q) <= MotionOptions().iterations_per_step * steps + 1
