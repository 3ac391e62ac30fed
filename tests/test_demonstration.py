"""Tests for planner.demonstration: recorder CSV, passive pose, task.json and folders."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import assert_arrays_close

from planner.containers import Container
from planner.demonstration import (
    DEFAULT_TASK,
    RECORDER_HEADER,
    Demonstration,
    DemonstrationTask,
    JointRecording,
    format_joint_angles,
    format_object_pose,
    load_demonstration_texts,
    parse_joint_angles,
    parse_object_pose,
    read_demonstration,
    task_from_json,
    task_to_json,
    write_demonstration,
    write_joint_angles,
)
from planner.errors import DemonstrationFormatError, InvalidInputError
from planner.grasp import REFERENCE_GRASP, Grasp
from planner.robot import JOINT_LOWER, JOINT_UPPER

# --------------------------------------------------------------------------------------------
# Synthetic data


def make_recording(n: int = 40, t0: float = 0.0, seed: int = 0) -> JointRecording:
    """Random joints strictly inside the limits, 100 Hz, constant grippers."""
    rng = np.random.default_rng(seed)
    return JointRecording(
        time_s=t0 + 0.01 * np.arange(n) + rng.uniform(0.0, 1e-3, n),
        q_left=rng.uniform(JOINT_LOWER + 0.05, JOINT_UPPER - 0.05, (n, 7)),
        q_right=rng.normal(0.0, 0.5, (n, 7)),
        gripper_left=np.full(n, 100.0),
        gripper_right=rng.uniform(0.0, 100.0, n),
    )


def rot_x(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_pose(yaw_rad: float = 0.7, tilt_rad: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw_rad) @ rot_x(tilt_rad)
    T[:3, 3] = (0.85, 0.2, -0.0645)
    return T


def csv_lines(n: int = 40) -> list[str]:
    """The formatted recording split into lines (index 0 is file line 1)."""
    return format_joint_angles(make_recording(n)).split("\n")


def set_cell(lines: list[str], line_no: int, column: str, value: str) -> list[str]:
    """Replace one cell, addressed by 1-based file line and header name."""
    out = list(lines)
    cells = out[line_no - 1].split(",")
    cells[RECORDER_HEADER.index(column)] = value
    out[line_no - 1] = ",".join(cells)
    return out


def assert_recordings_equal(a: JointRecording, b: JointRecording) -> None:
    for name in ("time_s", "q_left", "q_right", "gripper_left", "gripper_right"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


# --------------------------------------------------------------------------------------------
# joint_angles.csv: good input


def test_header_is_the_recorder_layout() -> None:
    assert len(RECORDER_HEADER) == 17
    assert RECORDER_HEADER[0] == "time"
    assert RECORDER_HEADER[8] == "left_gripper" and RECORDER_HEADER[16] == "right_gripper"


def test_format_then_parse_is_bit_exact() -> None:
    rec = make_recording(200, t0=1734.21, seed=3)
    text = format_joint_angles(rec)
    assert text.startswith(",".join(RECORDER_HEADER) + "\n")
    assert "\r" not in text and text.endswith("\n") and not text.endswith("\n\n")
    again = parse_joint_angles(text)
    assert_recordings_equal(again, rec)
    assert format_joint_angles(again) == text


def test_tolerates_crlf_bom_whitespace_offset_time_and_constant_grippers() -> None:
    n = 25
    rows = []
    for k in range(n):
        t = 1734.21 + 0.01 * k
        q_left = [0.1 * k / n, -0.5, 0.0, 1.2, 0.3, -0.2, 0.05]
        q_right = [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]
        cells = [f"{t:.2f}", *map(str, q_left), "100.0", *map(str, q_right), "0.0"]
        rows.append(" , ".join(cells))
    text = "\ufeff" + " , ".join(RECORDER_HEADER) + "\r\n" + "\r\n".join(rows) + "\r\n\r\n  \r\n"

    rec = parse_joint_angles(text)

    assert rec.n_rows == n
    assert rec.time_s[0] == pytest.approx(1734.21, abs=1e-12)
    assert rec.duration_s == pytest.approx(0.24, abs=1e-9)
    assert rec.rate_hz == pytest.approx(100.0, rel=1e-6)
    assert np.all(rec.gripper_left == 100.0) and np.all(rec.gripper_right == 0.0)
    assert_arrays_close(rec.q_left[:, 3], np.full(n, 1.2))
    assert_arrays_close(rec.q_right[:, 5], np.full(n, 1.26))


@pytest.mark.parametrize("n", [11, 12])  # an odd and an even count of intervals
def test_the_rate_is_numpys_median_of_the_sample_rates(n: int) -> None:
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.005, 0.05, n + 1))
    q = np.zeros((n + 1, 7))
    grip = np.zeros(n + 1)
    rec = JointRecording(time_s=t, q_left=q, q_right=q, gripper_left=grip, gripper_right=grip)
    assert rec.rate_hz == float(np.median(1.0 / np.diff(t)))


def test_slightly_out_of_limit_left_values_are_clipped() -> None:
    lines = csv_lines()
    lines = set_cell(lines, 5, "left_s0", repr(float(JOINT_UPPER[0]) + 0.05))
    lines = set_cell(lines, 6, "left_e1", repr(float(JOINT_LOWER[3]) - 0.099))
    lines = set_cell(lines, 7, "right_s0", "2.5")  # right arm is not clipped

    rec = parse_joint_angles("\n".join(lines))

    assert rec.q_left[3, 0] == JOINT_UPPER[0]
    assert rec.q_left[4, 3] == JOINT_LOWER[3]
    assert rec.q_right[5, 0] == 2.5
    assert np.all(rec.q_left >= JOINT_LOWER) and np.all(rec.q_left <= JOINT_UPPER)


def test_recording_arrays_are_read_only_copies() -> None:
    q = np.zeros((3, 7))
    rec = JointRecording(np.arange(3.0), q, q, np.zeros(3), np.zeros(3))
    q[0, 0] = 5.0
    assert rec.q_left[0, 0] == 0.0
    for arr in (rec.time_s, rec.q_left, rec.q_right, rec.gripper_left, rec.gripper_right):
        with pytest.raises(ValueError):
            arr[0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "problem"),
    [
        ({"time_s": np.array([0.0, 0.0, 1.0])}, "strictly increasing"),
        ({"q_left": np.zeros((3, 6))}, "q_left must have shape (3, 7)"),
        ({"gripper_right": np.array([0.0, np.nan, 0.0])}, "NaN"),
    ],
)
def test_recording_rejects_inconsistent_arrays(kwargs: dict[str, np.ndarray], problem: str) -> None:
    good = {
        "time_s": np.arange(3.0),
        "q_left": np.zeros((3, 7)),
        "q_right": np.zeros((3, 7)),
        "gripper_left": np.zeros(3),
        "gripper_right": np.zeros(3),
    }
    with pytest.raises(InvalidInputError, match=problem.replace("(", r"\(").replace(")", r"\)")):
        JointRecording(**{**good, **kwargs})


def test_parse_2200_rows_of_recorder_precision() -> None:
    # Real recorder files carry ~12 significant digits (Python 2 str()); timing is in `make bench`.
    rec = make_recording(2200, t0=12.5, seed=7)
    q_left = np.round(rec.q_left, 10)
    text = format_joint_angles(
        JointRecording(
            np.round(rec.time_s, 4),
            q_left,
            np.round(rec.q_right, 10),
            rec.gripper_left,
            np.round(rec.gripper_right, 6),
        )
    )
    parsed = parse_joint_angles(text)
    assert parsed.n_rows == 2200
    assert np.array_equal(parsed.q_left, q_left)


# --------------------------------------------------------------------------------------------
# joint_angles.csv: bad input, each with its line number and message


def _named_cases(names: tuple[str, ...], cases: Sequence[tuple[Any, ...]]) -> pytest.MarkDecorator:
    """``pytest.mark.parametrize`` over ``cases``, each a name (its test id) and then its
    arguments."""
    return pytest.mark.parametrize(names, [c[1:] for c in cases], ids=[c[0] for c in cases])


def _says(err: DemonstrationFormatError, path: str, substrings: list[str]) -> None:
    """``err`` names the file ``path`` and its problem says each of ``substrings``."""
    assert err.path == path
    for s in substrings:
        assert s in err.problem, f"{s!r} not in {err.problem!r}"


Mutation = Callable[[list[str]], list[str]]


def _replace_line(line_no: int, text: str) -> Mutation:
    def mutate(lines: list[str]) -> list[str]:
        out = list(lines)
        out[line_no - 1] = text
        return out

    return mutate


def _drop_last_cell(line_no: int) -> Mutation:
    def mutate(lines: list[str]) -> list[str]:
        return _replace_line(line_no, lines[line_no - 1].rsplit(",", 1)[0])(lines)

    return mutate


def _cell(line_no: int, column: str, value: str) -> Mutation:
    return lambda lines: set_cell(lines, line_no, column, value)


def _copy_time_of_previous_line(line_no: int) -> Mutation:
    def mutate(lines: list[str]) -> list[str]:
        previous_time = lines[line_no - 2].split(",")[0]
        return set_cell(lines, line_no, "time", previous_time)

    return mutate


HEADER = ",".join(RECORDER_HEADER)

BAD_JOINT_FILES: list[tuple[str, Mutation, int | None, list[str]]] = [
    (
        "renamed column",
        _replace_line(1, HEADER.replace("left_e0", "left_elbow0")),
        1,
        ["column 4", "'left_elbow0'", "expected 'left_e0'"],
    ),
    (
        "missing column",
        _replace_line(1, HEADER.replace(",right_gripper", "")),
        1,
        ["16 columns instead of 17", "missing 'right_gripper'"],
    ),
    (
        "swapped columns",
        _replace_line(1, HEADER.replace("left_s0,left_s1", "left_s1,left_s0")),
        1,
        ["column 2", "'left_s0'"],
    ),
    ("no header", lambda lines: lines[1:], 1, ["not the recorder header"]),
    (
        "extra header column",
        _replace_line(1, HEADER + ",left_gripper"),
        1,
        ["18 columns instead of 17"],
    ),
    ("ragged row", _drop_last_cell(5), 5, ["expected 17", "found 16"]),
    ("extra cell", _replace_line(9, "0.5," + csv_lines()[8]), 9, ["expected 17", "found 18"]),
    ("non-number", _cell(7, "left_w1", "abc"), 7, ["'abc'", "left_w1", "not a number"]),
    ("digit separator", _cell(11, "right_w2", "1_0"), 11, ["'1_0'", "not a number"]),
    ("empty cell", _cell(8, "right_e0", " "), 8, ["empty cell", "right_e0"]),
    ("NaN", _cell(8, "left_e1", "nan"), 8, ["NaN", "left_e1"]),
    ("infinity", _cell(12, "time", "inf"), 12, ["infinite"]),
    ("time going back", _cell(20, "time", "-3.0"), 20, ["must be increasing"]),
    (
        "joint far beyond upper limit",
        _cell(12, "left_e1", "2.9"),
        12,
        ["left_e1", "2.9", "2.618", "upper"],
    ),
    (
        "joint far beyond lower limit",
        _cell(3, "left_s1", "-2.4"),
        3,
        ["left_s1", "-2.147", "lower"],
    ),
    ("gripper out of range", _cell(15, "left_gripper", "150"), 15, ["left_gripper", "150"]),
    ("right gripper negative", _cell(4, "right_gripper", "-5"), 4, ["right_gripper"]),
    ("blank line inside", _replace_line(6, "  "), 6, ["blank line"]),
    ("too few rows", lambda lines: lines[:6], None, ["5 data rows", "at least 10"]),
    ("header only", lambda lines: lines[:1], None, ["no data rows"]),
    ("empty file", lambda lines: ["", "  ", ""], None, ["empty"]),
]


@_named_cases(("mutate", "line", "substrings"), BAD_JOINT_FILES)
def test_malformed_joint_angles_name_line_and_problem(
    mutate: Mutation, line: int | None, substrings: list[str]
) -> None:
    text = "\n".join(mutate(csv_lines()))
    with pytest.raises(DemonstrationFormatError) as info:
        parse_joint_angles(text, source="demo/joint_angles.csv")
    err = info.value
    assert err.line == line, str(err)
    _says(err, "demo/joint_angles.csv", substrings)
    assert "np." not in err.problem  # plain numbers, not numpy reprs
    assert str(err).startswith("demo/joint_angles.csv" + (f":{line}" if line else ""))


def test_line_numbers_count_from_one_with_crlf_and_bom() -> None:
    lines = set_cell(csv_lines(), 3, "left_w0", "oops")
    with pytest.raises(DemonstrationFormatError) as info:
        parse_joint_angles("\ufeff" + "\r\n".join(lines))
    assert info.value.line == 3


def test_min_rows_is_configurable() -> None:
    text = "\n".join(csv_lines(4))
    assert parse_joint_angles(text, min_rows=4).n_rows == 4
    with pytest.raises(DemonstrationFormatError, match="at least 5"):
        parse_joint_angles(text, min_rows=5)


# --------------------------------------------------------------------------------------------
# object_poses.csv


def test_pose_round_trip_is_exact_and_read_only() -> None:
    T = make_pose(yaw_rad=1.234, tilt_rad=0.05)
    parsed = parse_object_pose(format_object_pose(T))
    np.testing.assert_array_equal(parsed, T)
    with pytest.raises(ValueError):
        parsed[0, 3] = 1.0


def test_pose_tolerates_crlf_bom_whitespace_and_trailing_lines() -> None:
    T = make_pose()
    rows = [" , ".join(f"{v:.12f}" for v in row) for row in T]
    parsed = parse_object_pose("\ufeff" + "\r\n".join(rows) + "\r\n\r\n\n")
    assert_arrays_close(parsed, T, atol=1e-11)


def test_pose_small_rotation_error_is_reorthonormalised() -> None:
    T = make_pose(yaw_rad=0.3)
    T_noisy = T.copy()
    T_noisy[:3, :3] += np.random.default_rng(1).uniform(-2e-4, 2e-4, (3, 3))
    parsed = parse_object_pose(format_object_pose(T_noisy))
    R = parsed[:3, :3]
    assert_arrays_close(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    assert_arrays_close(parsed, T, atol=1e-3)
    np.testing.assert_array_equal(parsed[3], [0.0, 0.0, 0.0, 1.0])


def test_pose_slight_tilt_is_accepted() -> None:
    parse_object_pose(format_object_pose(make_pose(tilt_rad=math.radians(8.0))))


def _pose_text(T: np.ndarray) -> str:
    return "\n".join(",".join(repr(float(v)) for v in row) for row in T) + "\n"


def _scaled_pose() -> np.ndarray:
    T = make_pose()
    T[:3, :3] *= 1.1
    return T


def _mirrored_pose() -> np.ndarray:
    T = make_pose()
    T[:3, 1] *= -1.0  # orthonormal but det = −1
    return T


def _bad_last_row() -> np.ndarray:
    T = make_pose()
    T[3, 0] = 0.01
    return T


_POSE_LINES = _pose_text(make_pose()).splitlines()

BAD_POSES: list[tuple[str, str, int | None, list[str]]] = [
    ("three lines", "\n".join(_POSE_LINES[:3]), None, ["found 3 lines"]),
    ("five lines", "\n".join([*_POSE_LINES, "0,0,0,1"]), 5, ["found 5 lines"]),
    ("three columns", "\n".join([_POSE_LINES[0], "0,1,0", *_POSE_LINES[2:]]), 2, ["found 3"]),
    ("non-number", "\n".join([*_POSE_LINES[:2], "0,0,one,0", _POSE_LINES[3]]), 3, ["'one'"]),
    ("NaN", "\n".join(["nan,0,0,0.8", *_POSE_LINES[1:]]), 1, ["NaN"]),
    ("last row", _pose_text(_bad_last_row()), 4, ["last row"]),
    ("scaled rotation", _pose_text(_scaled_pose()), None, ["not a rigid transform", "0.21"]),
    ("reflection", _pose_text(_mirrored_pose()), None, ["not a rigid transform", "det = -1"]),
    ("tilted", _pose_text(make_pose(tilt_rad=math.radians(15.0))), None, ["15.0°", "vertical"]),
    ("upside down", _pose_text(make_pose(tilt_rad=math.pi)), None, ["upright"]),
    ("empty", "\ufeff\n\n", None, ["empty"]),
]


@_named_cases(("text", "line", "substrings"), BAD_POSES)
def test_malformed_pose_names_line_and_problem(
    text: str, line: int | None, substrings: list[str]
) -> None:
    with pytest.raises(DemonstrationFormatError) as info:
        parse_object_pose(text)
    assert info.value.line == line, str(info.value)
    _says(info.value, "object_poses.csv", substrings)


# --------------------------------------------------------------------------------------------
# task.json


def test_default_task_is_soup_can_into_bowl() -> None:
    assert DEFAULT_TASK.primary == Container(0.0325, 0.0325, 2, 0.10)
    assert DEFAULT_TASK.passive == Container(0.08, 0.08, 2, 0.055)
    assert DEFAULT_TASK.grasp == REFERENCE_GRASP


def test_task_json_round_trip() -> None:
    task = DemonstrationTask(
        primary=Container(0.05, 0.03, 4.0, 0.14, wall_m=0.002),
        passive=Container(0.1, 0.1, 2.0, 0.06),
        grasp=Grasp(offset_m=(0.02, 0.001, -0.09), rpy_rad=(0.0, -1.5, 0.1)),
        description="spam into plate",
    )
    obj = json.loads(json.dumps(task_to_json(task)))
    assert task_from_json(obj, "task.json") == task


def test_task_json_keys_are_optional() -> None:
    assert task_from_json({}, "task.json") == DEFAULT_TASK
    task = task_from_json({"primary": {"h": 0.12}, "grasp": {"rpy_rad": [0, -1.5, 0]}}, "t.json")
    assert task.primary == Container(0.0325, 0.0325, 2, 0.12)
    assert task.passive == DEFAULT_TASK.passive
    assert task.grasp.offset_m == REFERENCE_GRASP.offset_m
    assert task.grasp.rpy_rad == (0.0, -1.5, 0.0)


BAD_TASKS: list[tuple[str, object, list[str]]] = [
    ("unknown top key", {"primry": {}}, ["'primry'", "allowed"]),
    ("unknown nested key", {"passive": {"radius": 0.1}}, ["'passive.radius'"]),
    ("string size", {"primary": {"a": "3cm"}}, ["'primary.a'", "'3cm'"]),
    ("huge integer", {"primary": {"b": 10**400}}, ["'primary.b'", "finite number"]),
    ("boolean size", {"passive": {"n": True}}, ["'passive.n'"]),
    ("size out of range", {"primary": {"h": 2.0}}, ["'primary'", "container h"]),
    ("short offset", {"grasp": {"offset_m": [0.0, 0.1]}}, ["'grasp.offset_m'", "3 numbers"]),
    ("offset too far", {"grasp": {"offset_m": [0.0, 0.0, 0.9]}}, ["'grasp'", "0.5 m"]),
    ("not an object", [1, 2], ["JSON object"]),
    ("empty name", {"name": ""}, ["'name'"]),
    ("numeric description", {"description": 3}, ["'description'"]),
]


@_named_cases(("obj", "substrings"), BAD_TASKS)
def test_bad_task_json_names_file_and_key(obj: object, substrings: list[str]) -> None:
    with pytest.raises(DemonstrationFormatError) as info:
        task_from_json(obj, "demo/task.json")
    _says(info.value, "demo/task.json", substrings)


def test_task_json_syntax_error_gives_line() -> None:
    joints = format_joint_angles(make_recording())
    pose = format_object_pose(make_pose())
    with pytest.raises(DemonstrationFormatError) as info:
        load_demonstration_texts(joints, pose, '{\n  "primary": {\n    "a": 0.03,\n  }\n}', "x")
    assert info.value.path == "task.json"
    assert info.value.line == 4
    assert "not valid JSON" in info.value.problem


# --------------------------------------------------------------------------------------------
# Folders and in-memory texts


def _write_folder(folder: Path, task_json: str | None = None) -> JointRecording:
    folder.mkdir(parents=True)
    rec = make_recording(30, t0=5.0, seed=11)
    write_joint_angles(folder / "joint_angles.csv", rec)
    (folder / "object_poses.csv").write_text(format_object_pose(make_pose()))
    if task_json is not None:
        (folder / "task.json").write_text(task_json)
    return rec


def test_read_demonstration_without_task_json(tmp_path: Path) -> None:
    rec = _write_folder(tmp_path / "pour_01")
    demo = read_demonstration(tmp_path / "pour_01")
    assert demo.name == "pour_01"
    assert demo.task == DEFAULT_TASK
    assert demo.source_dir == tmp_path / "pour_01"
    assert_recordings_equal(demo.recording, rec)
    np.testing.assert_array_equal(demo.T_world_passive, make_pose())
    assert demo.q_left is demo.recording.q_left and demo.time_s is demo.recording.time_s


def test_read_demonstration_with_task_json(tmp_path: Path) -> None:
    task = {"name": "soup_to_plate", "passive": {"a": 0.129, "b": 0.129, "h": 0.024}}
    _write_folder(tmp_path / "folder", json.dumps(task))
    demo = read_demonstration(str(tmp_path / "folder"))
    assert demo.name == "soup_to_plate"
    assert demo.task.passive == Container(0.129, 0.129, 2, 0.024)
    assert demo.task.primary == DEFAULT_TASK.primary
    assert read_demonstration(tmp_path / "folder", name="given").name == "given"


def test_read_demonstration_reports_bad_task_json_with_its_path(tmp_path: Path) -> None:
    _write_folder(tmp_path / "d", json.dumps({"primary": {"colour": "red"}}))
    with pytest.raises(DemonstrationFormatError) as info:
        read_demonstration(tmp_path / "d")
    assert info.value.path == str(tmp_path / "d" / "task.json")
    assert "'primary.colour'" in info.value.problem


def test_read_demonstration_reports_csv_errors_with_its_path(tmp_path: Path) -> None:
    _write_folder(tmp_path / "d")
    lines = set_cell(csv_lines(), 4, "left_s0", "x")
    (tmp_path / "d" / "joint_angles.csv").write_text("\n".join(lines))
    with pytest.raises(DemonstrationFormatError) as info:
        read_demonstration(tmp_path / "d")
    assert info.value.path == str(tmp_path / "d" / "joint_angles.csv")
    assert info.value.line == 4


@pytest.mark.parametrize("missing", ["joint_angles.csv", "object_poses.csv"])
def test_missing_file_is_named(tmp_path: Path, missing: str) -> None:
    _write_folder(tmp_path / "d")
    (tmp_path / "d" / missing).unlink()
    with pytest.raises(DemonstrationFormatError, match="missing") as info:
        read_demonstration(tmp_path / "d")
    assert info.value.path == str(tmp_path / "d" / missing)


def test_missing_folder_is_named(tmp_path: Path) -> None:
    with pytest.raises(DemonstrationFormatError, match="does not exist") as info:
        read_demonstration(tmp_path / "nope")
    assert info.value.path == str(tmp_path / "nope")


def test_write_then_read_demonstration_is_exact(tmp_path: Path) -> None:
    task = DemonstrationTask(
        primary=Container(0.051, 0.0295, 8.0, 0.084),
        passive=DEFAULT_TASK.passive,
        grasp=REFERENCE_GRASP,
        description="spam can",
    )
    demo = Demonstration("spam_pour", make_recording(50, t0=99.0), make_pose(0.2, 0.01), task)
    write_demonstration(tmp_path / "out", demo)
    write_demonstration(tmp_path / "out", demo)  # overwriting in place works too

    back = read_demonstration(tmp_path / "out")

    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "joint_angles.csv",
        "object_poses.csv",
        "task.json",
    ]  # no temporary files left behind
    assert back.name == "spam_pour"
    assert back.task == task
    assert_recordings_equal(back.recording, demo.recording)
    np.testing.assert_array_equal(back.T_world_passive, demo.T_world_passive)
    assert (tmp_path / "out" / "joint_angles.csv").read_bytes().count(b"\r") == 0


def test_load_demonstration_texts_matches_files() -> None:
    rec = make_recording(20)
    demo = load_demonstration_texts(
        format_joint_angles(rec), format_object_pose(make_pose()), None, "upload"
    )
    assert demo.name == "upload" and demo.source_dir is None and demo.task == DEFAULT_TASK
    assert_recordings_equal(demo.recording, rec)
    with_task = load_demonstration_texts(
        format_joint_angles(rec), format_object_pose(make_pose()), '{"name": "other"}', "upload"
    )
    assert with_task.name == "upload"


def test_load_demonstration_texts_names_the_bad_upload() -> None:
    with pytest.raises(DemonstrationFormatError) as info:
        load_demonstration_texts(
            format_joint_angles(make_recording()),
            _pose_text(make_pose(tilt_rad=0.5)),
            None,
            "upload",
        )
    assert info.value.path == "object_poses.csv"


def test_demonstration_pose_is_read_only_and_checked() -> None:
    T = make_pose()
    demo = Demonstration("d", make_recording(), T)
    T[0, 3] = 9.0
    assert demo.T_world_passive[0, 3] == 0.85
    with pytest.raises(ValueError):
        demo.T_world_passive[0, 0] = 1.0
    with pytest.raises(InvalidInputError, match="shape"):
        Demonstration("d", make_recording(), np.eye(3))
    with pytest.raises(InvalidInputError, match="name"):
        Demonstration("", make_recording(), np.eye(4))


def test_row_repeating_a_time_stamp_is_dropped() -> None:
    lines = csv_lines()
    text = "\n".join(_copy_time_of_previous_line(9)(lines))
    parsed = parse_joint_angles(text)
    reference = parse_joint_angles("\n".join(lines))
    assert parsed.n_rows == reference.n_rows - 1
    assert np.array_equal(np.delete(reference.q_left, 7, axis=0), parsed.q_left)  # line 9 = row 7


def test_object_pose_tolerates_trailing_commas() -> None:
    T = np.eye(4)
    T[:3, 3] = (0.8, 0.3, -0.0645)
    text = "\r\n".join(",".join(repr(float(v)) for v in row) + "," for row in T) + "\r\n"
    assert np.array_equal(parse_object_pose(text), T)
