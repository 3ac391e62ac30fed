"""Transfer: identity on the demonstration, plans for new instances, and their reports."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import assert_arrays_close

from planner.containers import Container
from planner.errors import InvalidInputError
from planner.presets import parse_container
from planner.transfer import (
    Method,
    TaskInstance,
    plan_transfer,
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
