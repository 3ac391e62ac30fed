"""The shipped synthetic scoop: a person's scoop in the recorder format (REFERENCE §4)."""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest
from conftest import DEMOS
from helpers import assert_arrays_close

from planner.containers import Container
from planner.demonstration import RECORDER_HEADER, Demonstration, read_demonstration
from planner.errors import PlannerError
from planner.robot import BaxterLeftArm
from planner.se3 import invert, pose_from_xyz_yaw
from planner.synthetic import SHIPPED_SPECS, SyntheticSpec, synthesize_demonstration
from planner.synthetic_scoop import SCOOP_SPOON, SCOOP_START_CONFIGURATION, check_scoop_motion
from planner.tasks import TaskKind
from planner.transfer import prepare_demonstration

NAME = "demo5_spoon_bowl_scoop"
SPEC = SHIPPED_SPECS[NAME]


@cache
def shipped() -> Demonstration:
    return read_demonstration(DEMOS / NAME)


@cache
def generated(seed: int) -> Demonstration:
    return synthesize_demonstration(dataclasses.replace(SPEC, seed=seed))


def gripper_in_passive(arm: BaxterLeftArm, demo: Demonstration) -> np.ndarray:
    """``T_passive_gripper`` per row (N, 4, 4)."""
    return invert(np.asarray(demo.T_world_passive)) @ arm.fk_batch(demo.recording.q_left)


def test_the_files_are_in_the_recorder_format() -> None:
    folder = DEMOS / NAME
    lines = (folder / "joint_angles.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0] == ",".join(RECORDER_HEADER)
    assert all(len(line.split(",")) == 17 for line in lines[1:])
    rec = shipped().recording
    assert abs(rec.rate_hz - 100.0) < 0.5
    assert rec.time_s[0] > 0.0  # the recorder's clock does not start at 0
    assert 8.0 <= rec.duration_s <= 22.0
    assert np.ptp(rec.gripper_left) == 0 and np.ptp(rec.gripper_right) == 0
    assert shipped().task.kind is TaskKind.SCOOP
    assert shipped().task.tool is not None
    assert_arrays_close(shipped().task.tool.T_gripper_tip, SCOOP_SPOON.T_gripper_tip)


def test_it_starts_in_the_scooping_configuration_and_stays_within_the_limits(
    arm: BaxterLeftArm,
) -> None:
    Q = shipped().recording.q_left
    # The pours' start but the last wrist joint (REFERENCE §4): the first row is that pose,
    # give or take the hand's tremor.
    assert np.abs(Q[0] - SCOOP_START_CONFIGURATION).max() < 0.05
    assert all(arm.within_limits(q) for q in Q)


def test_the_same_seed_gives_the_same_scoop_and_another_seed_another() -> None:
    demo = generated(SPEC.seed)
    assert_arrays_close(demo.recording.q_left, shipped().recording.q_left, atol=1e-9)
    assert_arrays_close(demo.recording.time_s, shipped().recording.time_s, atol=1e-9)
    assert_arrays_close(generated(SPEC.seed).recording.q_left, demo.recording.q_left, atol=0.0)
    other = generated(SPEC.seed + 100)
    n = min(other.recording.n_rows, demo.recording.n_rows)
    assert np.abs(other.recording.q_left[:n] - demo.recording.q_left[:n]).max() > 0.01


@pytest.mark.parametrize("seed", [SPEC.seed, SPEC.seed + 100])
def test_the_gripper_dips_below_the_rim_inside_the_opening_like_a_real_scoop(
    seed: int, arm: BaxterLeftArm
) -> None:
    demo = generated(seed)
    passive = demo.task.passive
    T = gripper_in_passive(arm, demo)
    height_m = T[:, 2, 3]
    k = int(height_m.argmin())
    # Real scoops: 4.5–6.7 cm above the passive's base, 3–9 cm from its axis (REFERENCE §4).
    assert 0.045 <= height_m[k] <= 0.067
    assert 0.03 <= np.hypot(*T[k, :2, 3]) <= 0.09
    assert height_m[k] < passive.h and passive.inside_opening(T[k, :2, 3])
    # The tip goes below the rim inside the wall, most of the way to the bottom.
    tip = T @ SCOOP_SPOON.T_gripper_tip
    j = int(tip[:, 2, 3].argmin())
    assert tip[j, 2, 3] < 0.5 * passive.h
    inner = Container(passive.a - passive.wall_m, passive.b - passive.wall_m, passive.n, 0.01)
    assert inner.inside_opening(tip[j, :2, 3])
    # The tool's −x axis tilts as far as real scoops' do at their extreme (97–158°).
    T_world = arm.fk_batch(demo.recording.q_left)
    tilt_deg = np.degrees(np.arccos(np.clip(-T_world[:, 2, 0], -1.0, 1.0)))
    assert 97.0 <= tilt_deg.max() <= 158.0


def test_the_bowl_comes_out_level_and_is_carried_back_near_the_start(arm: BaxterLeftArm) -> None:
    demo = shipped()
    T_world = arm.fk_batch(demo.recording.q_left)
    T_passive_tool = invert(np.asarray(demo.T_world_passive)) @ T_world @ SCOOP_SPOON.T_gripper_tool
    deepest = int(np.argmin(T_passive_tool[:, 2, 3]))
    # From the moment the whole tool is back above the rim to the end, its bowl is level.
    vertices = SCOOP_SPOON.mesh_arrays()[0]
    lowest = np.min(T_passive_tool[:, 2, :3] @ vertices.T, axis=1) + T_passive_tool[:, 2, 3]
    out = deepest + int(np.argmax(lowest[deepest:] > demo.task.passive.h))
    assert out > deepest
    level_deg = np.degrees(np.arccos(np.clip(T_passive_tool[out:, 2, 2], -1.0, 1.0)))
    assert level_deg.max() < 15.0
    assert np.linalg.norm(T_world[-1, :3, 3] - T_world[0, :3, 3]) < 0.05
    speed = np.linalg.norm(np.diff(T_world[:, :3, 3], axis=0), axis=1) / np.diff(demo.time_s)
    assert speed.max() < 1.0


def test_the_generator_refuses_a_scoop_through_the_wall(arm: BaxterLeftArm) -> None:
    demo = shipped()
    x, y, _ = SPEC.passive_xy_yaw
    moved = pose_from_xyz_yaw(x + 0.06, y, np.asarray(demo.T_world_passive)[2, 3], 0.0)
    T_world = arm.fk_batch(demo.recording.q_left)
    check_scoop_motion(NAME, SCOOP_SPOON, demo.task.passive, demo.T_world_passive, T_world)
    with pytest.raises(PlannerError, match=r"hits the passive|outside the opening"):
        check_scoop_motion(NAME, SCOOP_SPOON, demo.task.passive, moved, T_world)


def test_a_scoop_spec_needs_a_tool() -> None:
    with pytest.raises(PlannerError, match="tool"):
        SyntheticSpec(
            name="x", primary=SPEC.primary, passive=SPEC.passive, passive_xy_yaw=(0.9, 0.1, 0.0),
            seed=1, task=TaskKind.SCOOP,
        )  # fmt: skip


def test_it_is_recognised_as_a_scoop_declared_and_from_the_recording_alone() -> None:
    declared = prepare_demonstration(shipped()).recognition
    assert declared is not None and declared.declared
    assert declared.kind is TaskKind.SCOOP and declared.detected is TaskKind.SCOOP
    assert not declared.warning
    # Without task.json's task and tool (as the lab's recordings come), still a scoop.
    bare = dataclasses.replace(
        shipped(), task=dataclasses.replace(shipped().task, kind=None, tool=None)
    )
    detected = prepare_demonstration(bare).recognition
    assert detected is not None and not detected.declared
    assert detected.kind is TaskKind.SCOOP
