"""Scooping tools: geometry and frames, validation, presets, task.json keys."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_arrays_close

from planner.collision import PairChecker
from planner.containers import Container
from planner.demonstration import DEFAULT_TASK, task_from_json, task_to_json
from planner.errors import DemonstrationFormatError, InvalidInputError, UnknownPresetError
from planner.presets import get_tool_preset, load_tool_presets, parse_tool
from planner.se3 import invert
from planner.tasks import TaskKind
from planner.tools import Tool, ToolShape, cup_tool, spoon_tool

BOWL = Container(0.022, 0.016, 2, 0.01, wall_m=0.0015)


def test_a_spoon_is_held_at_the_end_of_its_handle_with_the_bowl_level() -> None:
    spoon = spoon_tool(BOWL, 0.15)
    T = spoon.T_gripper_tool
    # the handle's end between the fingers, the bowl's axis along gripper −x (world up at
    # the start configuration), the tip straight out along the approach axis
    end = T @ np.array([-BOWL.a - 0.15, 0.0, BOWL.h, 1.0])
    assert_arrays_close(end[:3], np.zeros(3), atol=1e-12)
    assert_arrays_close(T[:3, 2], [-1.0, 0.0, 0.0], atol=1e-12)
    assert_arrays_close(spoon.tip_gripper_m, [0.0, 0.0, 2 * BOWL.a + 0.15], atol=1e-12)
    assert spoon.length_m == pytest.approx(2 * BOWL.a + 0.15)


def test_the_tip_is_the_bowl_rim_point_away_from_the_handle() -> None:
    spoon = spoon_tool(BOWL, 0.1)
    assert_arrays_close(spoon.T_tool_tip[:3, 3], [BOWL.a, 0.0, BOWL.h])
    assert_arrays_close(spoon.T_tool_tip[:3, :3], np.eye(3))


def test_the_mesh_is_the_hollow_bowl_and_the_handle() -> None:
    spoon = spoon_tool(BOWL, 0.1)
    vertices, faces = spoon.mesh_arrays()
    bowl_vertices, _ = BOWL.cup_mesh_arrays(48)
    assert len(vertices) == len(bowl_vertices) + 8 and faces.max() < len(vertices)
    assert float(vertices[:, 0].min()) == pytest.approx(-BOWL.a - 0.1)
    assert spoon.bounding_radius_m >= math.hypot(BOWL.a + 0.1, BOWL.h)
    assert len(cup_tool(BOWL).mesh_arrays()[0]) == len(bowl_vertices)


def test_a_tool_inside_an_empty_cavity_touches_nothing_and_one_in_the_wall_does() -> None:
    """The passive's cavity is free space for the tool; its wall is not."""
    passive = Container(0.08, 0.08, 2, 0.055)
    spoon = spoon_tool(BOWL, 0.02)
    pair = PairChecker(spoon, passive, np.eye(4))
    inside = np.eye(4)
    inside[:3, 3] = [0.02, 0.0, 0.02]  # bowl bottom 2 cm above the base, well inside
    assert not pair.collides(inside)
    through = inside.copy()
    through[0, 3] = 0.08  # the bowl's tip through the wall
    assert pair.collides(through)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"handle_length_m": -0.01}, "handle_length_m"),
        ({"handle_length_m": 0.6}, "handle_length_m"),
        ({"handle_width_m": 0.0}, "handle_width_m"),
        ({"handle_length_m": float("nan")}, "finite"),
        ({"grip_offset_m": (2.0, 0.0, 0.0)}, "more than 1 m"),
        ({"grip_rpy_rad": (0.0, float("inf"), 0.0)}, "finite"),
        ({"shape": "fork"}, "choose one of: spoon, cup"),
    ],
)
def test_bad_tools_are_refused_with_the_reason(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"shape": ToolShape.SPOON, "bowl": BOWL} | kwargs
    with pytest.raises(InvalidInputError, match=message):
        Tool(**args)  # type: ignore[arg-type]


def test_tool_presets_state_their_source_and_hold_their_tip_away_from_the_fingers() -> None:
    presets = load_tool_presets()
    assert set(presets) >= {"spoon", "ladle", "mug"}
    for preset in presets.values():
        assert preset.source and preset.tool.note == preset.source
        assert float(np.linalg.norm(preset.tool.tip_gripper_m)) > 0.03
    mug = get_tool_preset("mug").tool
    assert mug.shape is ToolShape.CUP and mug.handle_length_m == 0.0
    with pytest.raises(UnknownPresetError, match="ladle, mug, spoon"):
        get_tool_preset("fork")


def test_parse_tool_reads_presets_and_numbers() -> None:
    assert parse_tool("spoon") == get_tool_preset("spoon").tool
    made = parse_tool("spoon,0.02,0.015,2,0.01,0.12")
    assert made.shape is ToolShape.SPOON and made.handle_length_m == 0.12
    assert parse_tool("cup,0.04,0.04,2,0.08").shape is ToolShape.CUP
    for bad, message in [
        ("spoon,0.02,0.015", "expected 'shape,a,b,n,h'"),
        ("spoon,0.02,x,2,0.01", "b = 'x' is not a number"),
        ("fork,0.02,0.02,2,0.01", "unknown tool shape"),
    ]:
        with pytest.raises(InvalidInputError, match=message):
            parse_tool(bad)


def test_task_json_declares_the_task_and_the_tool_and_reads_back() -> None:
    task = task_from_json({"task": "scoop", "tool": {"preset": "ladle", "handle_length_m": 0.1}})
    assert task.kind is TaskKind.SCOOP and task.tool is not None
    assert task.tool.handle_length_m == 0.1 and task.tool.bowl == get_tool_preset("ladle").tool.bowl
    assert task_from_json(task_to_json(task)) == task
    gripped = task_from_json({"tool": {"shape": "cup", "grip": {"offset_m": [0.02, 0.0, -0.05]}}})
    assert gripped.kind is None and gripped.tool is not None
    assert gripped.tool.grip_offset_m == (0.02, 0.0, -0.05)
    assert task_from_json({}).kind is None and task_from_json({}).tool is None
    assert task_from_json({}) == DEFAULT_TASK


@pytest.mark.parametrize(
    ("obj", "message"),
    [
        ({"task": "stir"}, "'task' must be 'pour' or 'scoop', got 'stir'"),
        ({"tool": {"shape": "fork"}}, "'tool.shape' must be 'spoon' or 'cup'"),
        ({"tool": {"bowl": {"a": -1}}}, "bad value in 'tool.bowl'"),
        ({"tool": {"handle": 1}}, "unknown key(s) 'tool.handle'"),
        ({"tool": {"preset": "fork"}}, "unknown preset 'fork'"),
        ({"tool": {"handle_length_m": 2.0}}, "handle_length_m"),
    ],
)
def test_a_bad_task_or_tool_in_task_json_names_the_key(obj: object, message: str) -> None:
    with pytest.raises(
        DemonstrationFormatError, match=message.replace("(", r"\(").replace(")", r"\)")
    ):
        task_from_json(obj)


def test_the_tip_frame_composes_with_the_grip() -> None:
    spoon = get_tool_preset("spoon").tool
    assert_arrays_close(
        invert(spoon.T_gripper_tool) @ spoon.T_gripper_tip, spoon.T_tool_tip, atol=1e-12
    )
