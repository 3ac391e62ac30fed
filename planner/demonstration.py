"""Reading and writing one kinesthetic demonstration in the layout the Baxter tools produce.

A demonstration is a folder with three files:

``joint_angles.csv``
    Written by Rethink's ``joint_recorder.py`` (REFERENCE §4): comma separated, header exactly
    :data:`RECORDER_HEADER`, one row per sample. ``time`` is seconds since the recorder started
    (the first row is usually not 0), joints are radians, the gripper columns are 0–100 (% open,
    0 = closed). CRLF line ends, a UTF-8 BOM, whitespace around cells and trailing blank lines
    are tolerated. Left-arm values up to :data:`JOINT_LIMIT_SLACK_RAD` beyond a joint limit are
    sensor noise and are clipped into the limits; anything further is rejected.

``object_poses.csv``
    ``T_world_passive``: the passive container's base frame in Baxter's ``base`` frame, a 4×4
    homogeneous matrix, one row per line, four comma-separated numbers per line [m]. The
    rotation must be orthonormal within 1e-3 (small deviations are removed by SVD) and the
    container's z axis must be within :data:`MAX_PASSIVE_TILT_DEG` of world +Z, since
    containers stand upright on the table.

``task.json`` (optional; missing means :data:`DEFAULT_TASK`)
    The objects of the demonstration. Every key is optional; missing keys keep the value of
    :data:`DEFAULT_TASK`, unknown keys are an error::

        {
          "name": "pour_soup_into_bowl",             # str, names the demonstration
          "description": "free text",                # str
          "primary": {"a": 0.0325, "b": 0.0325, "n": 2, "h": 0.10, "wall_m": 0.003},  # [m]
          "passive": {"a": 0.08, "b": 0.08, "n": 2, "h": 0.055},                       # [m]
          "grasp": {"offset_m": [0.021, 0.0, -0.0967], "rpy_rad": [0.0, -1.5708, 0.0]}
        }

    ``primary`` is the container in the gripper, ``passive`` the one poured into; both are
    :class:`~planner.containers.Container` super-ellipses (``a``, ``b`` half-widths, ``n``
    exponent, ``h`` height, ``wall_m`` wall thickness, all metres except ``n``). ``grasp`` is a
    :class:`~planner.grasp.Grasp` in ``left_gripper`` coordinates.

Every problem with a file raises :class:`~planner.errors.DemonstrationFormatError` naming the
file, the 1-based line where there is one, and what is wrong.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.containers import Container
from planner.errors import ContainerError, DemonstrationFormatError, InvalidInputError
from planner.files import write_text_atomic
from planner.grasp import REFERENCE_GRASP, Grasp
from planner.robot import JOINT_LOWER, JOINT_NAMES, JOINT_UPPER

__all__ = [
    "DEFAULT_TASK",
    "GRIPPER_RANGE",
    "JOINT_ANGLES_FILE",
    "JOINT_LIMIT_SLACK_RAD",
    "MAX_PASSIVE_TILT_DEG",
    "OBJECT_POSES_FILE",
    "RECORDER_HEADER",
    "TASK_FILE",
    "Demonstration",
    "DemonstrationTask",
    "JointRecording",
    "container_to_json",
    "format_joint_angles",
    "format_object_pose",
    "load_demonstration_texts",
    "parse_joint_angles",
    "parse_object_pose",
    "read_demonstration",
    "task_from_json",
    "task_to_json",
    "write_demonstration",
    "write_joint_angles",
]

# The recorder's columns: time, the left arm and gripper, then the right arm and gripper.
RECORDER_HEADER: tuple[str, ...] = (
    "time",
    *JOINT_NAMES,
    "left_gripper",
    *(name.replace("left_", "right_") for name in JOINT_NAMES),
    "right_gripper",
)
JOINT_ANGLES_FILE = "joint_angles.csv"
OBJECT_POSES_FILE = "object_poses.csv"
TASK_FILE = "task.json"

# Encoder noise seen at the joint stops; more than this is a wrong file, not noise [rad].
JOINT_LIMIT_SLACK_RAD = 0.1
# Gripper columns are % open (0–100); allow 1 % calibration overshoot either side.
GRIPPER_RANGE: tuple[float, float] = (-1.0, 101.0)
# The passive stands on the table, so its axis must be close to world +Z [deg].
MAX_PASSIVE_TILT_DEG = 10.0
# Rotation part of object_poses.csv: reject beyond this, re-orthonormalise below it.
_RIGID_TOL = 1e-3
# Below this the stored rotation is kept bit-exact (so format → parse is the identity).
_ORTHONORMAL_EXACT_TOL = 1e-12
_LAST_ROW_TOL = 1e-6

_N_COLUMNS = len(RECORDER_HEADER)
_COL_TIME = 0
_COLS_Q_LEFT = slice(1, 8)
_COL_GRIPPER_LEFT = 8
_COLS_Q_RIGHT = slice(9, 16)
_COL_GRIPPER_RIGHT = 16
assert RECORDER_HEADER[_COLS_Q_LEFT] == JOINT_NAMES


def _frozen_array(value: Any, shape: tuple[int | None, ...], what: str) -> np.ndarray:
    """Copy ``value`` into a read-only float array, checking its shape (None = any) and values."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{what} must be numeric: {exc}") from None
    if arr.ndim != len(shape) or any(
        s is not None and s != n for s, n in zip(shape, arr.shape, strict=True)
    ):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise InvalidInputError(f"{what} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{what} contains NaN or infinite values")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class JointRecording:
    """Both arms of one recording, sample by sample (arrays are read-only copies).

    Compared by identity; compare the arrays with :func:`numpy.array_equal`.

    Attributes:
        time_s: (N,) sample times, strictly increasing [s] (need not start at 0).
        q_left: (N, 7) left-arm joints in :data:`~planner.robot.JOINT_NAMES` order [rad].
        q_right: (N, 7) right-arm joints ``right_s0 … right_w2`` [rad].
        gripper_left: (N,) left gripper opening [% open, 0 = closed].
        gripper_right: (N,) right gripper opening [% open, 0 = closed].
    """

    time_s: np.ndarray
    q_left: np.ndarray
    q_right: np.ndarray
    gripper_left: np.ndarray
    gripper_right: np.ndarray

    def __post_init__(self) -> None:
        time_s = _frozen_array(self.time_s, (None,), "time_s")
        n = time_s.shape[0]
        if n < 2:
            raise InvalidInputError(f"a recording needs at least 2 samples, got {n}")
        if np.any(np.diff(time_s) <= 0.0):
            raise InvalidInputError("time_s must be strictly increasing")
        object.__setattr__(self, "time_s", time_s)
        for name, shape in (
            ("q_left", (n, 7)),
            ("q_right", (n, 7)),
            ("gripper_left", (n,)),
            ("gripper_right", (n,)),
        ):
            object.__setattr__(self, name, _frozen_array(getattr(self, name), shape, name))

    @property
    def n_rows(self) -> int:
        """Number of samples N."""
        return int(self.time_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def rate_hz(self) -> float:
        """Median sample rate [Hz] (robust to the odd dropped or doubled sample)."""
        return float(np.median(1.0 / np.diff(self.time_s)))


@dataclass(frozen=True)
class DemonstrationTask:
    """The objects a demonstration was recorded with.

    Attributes:
        primary: Container held in the left gripper (poured from).
        passive: Container standing on the table (poured into).
        grasp: How the primary sits in the gripper.
        description: Free text from ``task.json``.
    """

    primary: Container
    passive: Container
    grasp: Grasp
    description: str = ""


DEFAULT_TASK = DemonstrationTask(
    primary=Container(0.0325, 0.0325, 2, 0.10),  # YCB tomato soup can (REFERENCE §5)
    passive=Container(0.08, 0.08, 2, 0.055),  # YCB bowl
    grasp=REFERENCE_GRASP,
)


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One demonstration: the recording, where the passive stood, and the objects.

    Compared by identity (it holds arrays).

    Attributes:
        name: Non-empty identifier (folder name unless given).
        recording: The joint recording.
        T_world_passive: (4, 4) read-only pose of the passive's base frame in ``base`` [m].
        task: The containers and grasp.
        source_dir: Folder it was read from, or ``None`` for in-memory uploads.
    """

    name: str
    recording: JointRecording
    T_world_passive: np.ndarray
    task: DemonstrationTask = DEFAULT_TASK
    source_dir: Path | None = field(default=None)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InvalidInputError(
                f"demonstration name must be a non-empty string, got {self.name!r}"
            )
        if not isinstance(self.recording, JointRecording):
            raise InvalidInputError("recording must be a JointRecording")
        if not isinstance(self.task, DemonstrationTask):
            raise InvalidInputError("task must be a DemonstrationTask")
        T = _frozen_array(self.T_world_passive, (4, 4), "T_world_passive")
        object.__setattr__(self, "T_world_passive", T)
        if self.source_dir is not None:
            object.__setattr__(self, "source_dir", Path(self.source_dir))

    @property
    def q_left(self) -> np.ndarray:
        """(N, 7) left-arm joints [rad]."""
        return self.recording.q_left

    @property
    def time_s(self) -> np.ndarray:
        """(N,) sample times [s]."""
        return self.recording.time_s


# ---------------------------------------------------------------------------------------------
# Text helpers


def _text_lines(text: str, source: str) -> list[str]:
    """Lines without BOM, line-end characters and trailing blank lines; error if none left."""
    if not isinstance(text, str):
        raise InvalidInputError(f"{source}: expected text (str), got {type(text).__name__}")
    text = text.removeprefix("\ufeff")
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = text.split("\n")
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise DemonstrationFormatError(source, "file is empty")
    return lines


def _reject_blank_lines(lines: Sequence[str], source: str, first_line: int = 1) -> None:
    for i, line in enumerate(lines):
        if not line.strip():
            raise DemonstrationFormatError(
                source,
                "blank line inside the data (only trailing blank lines are allowed)",
                first_line + i,
            )


def _number_problem(cell: str) -> str | None:
    """Why ``cell`` is not a finite number, or ``None`` if it is one."""
    stripped = cell.strip()
    if not stripped:
        return "empty cell"
    try:
        # numpy's reader refuses the digit separators float() would accept.
        if "_" in stripped:
            raise ValueError(stripped)
        value = float(stripped)
    except ValueError:
        return f"{stripped!r} is not a number"
    if math.isnan(value):
        return "value is NaN"
    if math.isinf(value):
        return f"value is infinite ({stripped})"
    return None


# ---------------------------------------------------------------------------------------------
# joint_angles.csv


def _check_header(line: str, source: str) -> None:
    got = [cell.strip() for cell in line.split(",")]
    if tuple(got) == RECORDER_HEADER:
        return
    expected_text = ",".join(RECORDER_HEADER)
    missing = [c for c in RECORDER_HEADER if c not in got]
    extra = [c for c in got if c not in RECORDER_HEADER]
    if len(missing) == _N_COLUMNS:
        problem = "first line is not the recorder header"
    elif len(got) == _N_COLUMNS:  # a renamed or moved column: point at the first one
        k = next(i for i, (g, e) in enumerate(zip(got, RECORDER_HEADER, strict=True)) if g != e)
        problem = f"header column {k + 1} is {got[k]!r}, expected {RECORDER_HEADER[k]!r}"
    else:
        parts = [f"{len(got)} columns instead of {_N_COLUMNS}"]
        if missing:
            parts.append("missing " + ", ".join(repr(c) for c in missing))
        if extra:
            parts.append("unexpected " + ", ".join(repr(c) for c in extra))
        problem = "header has " + "; ".join(parts)
    problem += f"; the header must be exactly {expected_text!r}"
    raise DemonstrationFormatError(source, problem, 1)


def _locate_bad_row(data_lines: Sequence[str], source: str) -> DemonstrationFormatError:
    """Walk the data rows cell by cell to explain why the fast conversion failed."""
    for i, line in enumerate(data_lines):
        cells = line.split(",")
        if len(cells) != _N_COLUMNS:
            return DemonstrationFormatError(
                source, f"expected {_N_COLUMNS} comma-separated cells, found {len(cells)}", i + 2
            )
        for j, cell in enumerate(cells):
            problem = _number_problem(cell)
            if problem is not None:
                return DemonstrationFormatError(
                    source, f"column {RECORDER_HEADER[j]!r}: {problem}", i + 2
                )
    return DemonstrationFormatError(source, "data could not be read as numbers")


def parse_joint_angles(
    text: str, source: str = JOINT_ANGLES_FILE, min_rows: int = 10
) -> JointRecording:
    """Parse the CSV written by Rethink's ``joint_recorder.py``.

    Args:
        text: Whole file content.
        source: File name used in error messages.
        min_rows: Fewest data rows accepted (at least 2).

    Returns:
        The recording; left-arm values within :data:`JOINT_LIMIT_SLACK_RAD` beyond a limit
        are clipped into :data:`~planner.robot.JOINT_LOWER` / :data:`~planner.robot.JOINT_UPPER`,
        and a row repeating the previous row's time stamp is dropped.

    Raises:
        DemonstrationFormatError: The text does not follow the recorder layout; carries the
            1-based line number when one line is at fault.
    """
    if min_rows < 2:
        raise InvalidInputError(f"min_rows must be at least 2, got {min_rows}")
    lines = _text_lines(text, source)
    _check_header(lines[0], source)
    data_lines = lines[1:]
    _reject_blank_lines(data_lines, source, first_line=2)

    if not data_lines:
        raise DemonstrationFormatError(
            source, f"no data rows after the header; need at least {min_rows}"
        )
    # Fast path: numpy's C reader converts the whole table at once (float parsing is the
    # cost). Only when it fails are the rows walked one by one to find the culprit.
    try:
        values = np.loadtxt(data_lines, delimiter=",", dtype=float, comments=None, ndmin=2)
    except ValueError:
        values = None
    if values is None or values.shape != (len(data_lines), _N_COLUMNS):
        raise _locate_bad_row(data_lines, source)
    finite = np.isfinite(values)
    if not finite.all():
        i, j = (int(k) for k in np.argwhere(~finite)[0])
        cell = data_lines[i].split(",")[j]
        raise DemonstrationFormatError(
            source, f"column {RECORDER_HEADER[j]!r}: {_number_problem(cell)}", i + 2
        )

    time_s = values[:, _COL_TIME]
    dt = np.diff(time_s)
    if np.any(dt < 0.0):
        k = int(np.argmax(dt < 0.0)) + 1  # row index of the offending sample
        raise DemonstrationFormatError(
            source,
            f"time {float(time_s[k])!r} s is before {float(time_s[k - 1])!r} s on the "
            "line before; time must be increasing",
            k + 2,
        )
    if len(data_lines) < min_rows:
        raise DemonstrationFormatError(
            source, f"only {len(data_lines)} data rows; need at least {min_rows}"
        )

    q_left = values[:, _COLS_Q_LEFT]
    too_low = q_left < JOINT_LOWER - JOINT_LIMIT_SLACK_RAD
    too_high = q_left > JOINT_UPPER + JOINT_LIMIT_SLACK_RAD
    bad = too_low | too_high
    if bad.any():
        i, j = (int(k) for k in np.argwhere(bad)[0])
        side, limit = ("lower", JOINT_LOWER[j]) if too_low[i, j] else ("upper", JOINT_UPPER[j])
        raise DemonstrationFormatError(
            source,
            f"{JOINT_NAMES[j]} = {float(q_left[i, j])!r} rad is beyond its {side} limit "
            f"{float(limit)!r} rad by more than the {JOINT_LIMIT_SLACK_RAD} rad allowed for "
            "sensor noise",
            i + 2,
        )

    lo, hi = GRIPPER_RANGE
    for col in (_COL_GRIPPER_LEFT, _COL_GRIPPER_RIGHT):
        g = values[:, col]
        out = (g < lo) | (g > hi)
        if out.any():
            i = int(np.argmax(out))
            raise DemonstrationFormatError(
                source,
                f"{RECORDER_HEADER[col]} = {float(g[i])!r} is outside [{lo:g}, {hi:g}] (% open)",
                i + 2,
            )

    if np.any(dt == 0.0):
        # Two samples in one clock tick (the recorder's clock has 1 µs steps, a simulated
        # /clock coarser ones): the later one carries no time of its own and is dropped.
        keep = np.r_[True, dt > 0.0]
        values, q_left, time_s = values[keep], q_left[keep], time_s[keep]
    return JointRecording(
        time_s=time_s,
        q_left=np.clip(q_left, JOINT_LOWER, JOINT_UPPER),
        q_right=values[:, _COLS_Q_RIGHT],
        gripper_left=values[:, _COL_GRIPPER_LEFT],
        gripper_right=values[:, _COL_GRIPPER_RIGHT],
    )


def format_joint_angles(recording: JointRecording) -> str:
    """The recording in the exact recorder layout (header, commas, LF line ends).

    Numbers are written with Python's shortest round-trip ``repr``, so
    ``parse_joint_angles(format_joint_angles(r))`` reproduces every float64 bit for bit.
    """
    table = np.column_stack(
        (
            recording.time_s,
            recording.q_left,
            recording.gripper_left,
            recording.q_right,
            recording.gripper_right,
        )
    )
    body = "\n".join(",".join(map(repr, row)) for row in table.tolist())
    return ",".join(RECORDER_HEADER) + "\n" + body + "\n"


# ---------------------------------------------------------------------------------------------
# object_poses.csv


def parse_object_pose(text: str, source: str = OBJECT_POSES_FILE) -> np.ndarray:
    """Parse ``T_world_passive`` from four lines of four comma-separated numbers.

    Args:
        text: Whole file content.
        source: File name used in error messages.

    Returns:
        (4, 4) read-only homogeneous transform [m]; a rotation that is off by less than 1e-3
        is replaced by the nearest rotation (SVD).

    Raises:
        DemonstrationFormatError: Wrong shape, non-numbers, not a rigid transform, or a
            passive that does not stand upright.
    """
    lines = _text_lines(text, source)
    _reject_blank_lines(lines, source)
    if len(lines) != 4:
        raise DemonstrationFormatError(
            source,
            f"expected 4 lines of 4 comma-separated numbers (a 4x4 matrix), "
            f"found {len(lines)} lines",
            5 if len(lines) > 4 else None,
        )
    T = np.empty((4, 4))
    for i, line in enumerate(lines):
        cells = line.split(",")
        if len(cells) == 5 and not cells[-1].strip():
            cells = cells[:4]  # a trailing comma, as some writers leave
        if len(cells) != 4:
            raise DemonstrationFormatError(
                source, f"expected 4 comma-separated numbers, found {len(cells)}", i + 1
            )
        for j, cell in enumerate(cells):
            problem = _number_problem(cell)
            if problem is not None:
                raise DemonstrationFormatError(source, f"column {j + 1}: {problem}", i + 1)
            T[i, j] = float(cell)

    if np.max(np.abs(T[3] - (0.0, 0.0, 0.0, 1.0))) > _LAST_ROW_TOL:
        raise DemonstrationFormatError(
            source, f"last row must be 0,0,0,1 for a homogeneous transform, got {T[3].tolist()}", 4
        )
    R = T[:3, :3]
    orth_err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if orth_err > _RIGID_TOL or det <= 0.0:
        raise DemonstrationFormatError(
            source,
            f"not a rigid transform: rotation part has max |RᵀR − I| = {orth_err:.3g} "
            f"(tolerance {_RIGID_TOL:g}) and det = {det:.4g} (must be +1)",
        )
    if orth_err > _ORTHONORMAL_EXACT_TOL:
        U, _, Vt = np.linalg.svd(R)
        T[:3, :3] = U @ Vt  # nearest rotation in the Frobenius norm; det > 0 was checked
    T[3] = (0.0, 0.0, 0.0, 1.0)

    tilt_deg = math.degrees(math.acos(min(1.0, max(-1.0, float(T[2, 2])))))
    if tilt_deg > MAX_PASSIVE_TILT_DEG:
        raise DemonstrationFormatError(
            source,
            f"passive container's z axis is {tilt_deg:.1f}° from vertical (at most "
            f"{MAX_PASSIVE_TILT_DEG:g}°); containers must stand upright on the table",
        )
    T.flags.writeable = False
    return T


def format_object_pose(T: np.ndarray) -> str:
    """``T_world_passive`` (4, 4) as four comma-separated lines (shortest round-trip floats)."""
    M = np.asarray(T, dtype=float)
    if M.shape != (4, 4):
        raise InvalidInputError(f"pose must have shape (4, 4), got {M.shape}")
    if not np.all(np.isfinite(M)):
        raise InvalidInputError("pose contains NaN or infinite values")
    return "".join(",".join(map(repr, row)) + "\n" for row in M.tolist())


# ---------------------------------------------------------------------------------------------
# task.json

_TASK_KEYS = ("name", "description", "primary", "passive", "grasp")
_CONTAINER_KEYS = ("a", "b", "n", "h", "wall_m")
_GRASP_KEYS = ("offset_m", "rpy_rad")


def _check_keys(obj: Any, allowed: Sequence[str], where: str, source: str) -> Mapping[str, Any]:
    label = f"'{where}'" if where else "task.json"
    if not isinstance(obj, Mapping):
        raise DemonstrationFormatError(
            source, f"{label} must be a JSON object, got {type(obj).__name__}"
        )
    unknown = [k for k in obj if k not in allowed]
    if unknown:
        raise DemonstrationFormatError(
            source,
            f"unknown key(s) {', '.join(repr(f'{where}.{k}' if where else k) for k in unknown)}"
            f" in {label}; allowed: {', '.join(allowed)}",
        )
    return obj


def _json_number(value: Any, key: str, source: str) -> float:
    number = math.nan
    if isinstance(value, int | float) and not isinstance(value, bool):
        with contextlib.suppress(OverflowError):  # a JSON integer too large for a float
            number = float(value)
    if not math.isfinite(number):
        raise DemonstrationFormatError(source, f"'{key}' must be a finite number, got {value!r}")
    return number


def _container_from_json(obj: Any, key: str, default: Container, source: str) -> Container:
    obj = _check_keys(obj, _CONTAINER_KEYS, key, source)
    values = {name: getattr(default, name) for name in _CONTAINER_KEYS}
    values.update({k: _json_number(v, f"{key}.{k}", source) for k, v in obj.items()})
    try:
        return Container(**values)
    except ContainerError as exc:
        raise DemonstrationFormatError(source, f"bad value in '{key}': {exc}") from None


def _vector3_from_json(value: Any, key: str, source: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise DemonstrationFormatError(
            source, f"'{key}' must be a list of 3 numbers, got {value!r}"
        )
    x, y, z = (_json_number(v, f"{key}[{i}]", source) for i, v in enumerate(value))
    return (x, y, z)


def _grasp_from_json(obj: Any, default: Grasp, source: str) -> Grasp:
    obj = _check_keys(obj, _GRASP_KEYS, "grasp", source)
    offset = (
        _vector3_from_json(obj["offset_m"], "grasp.offset_m", source)
        if "offset_m" in obj
        else default.offset_m
    )
    rpy = (
        _vector3_from_json(obj["rpy_rad"], "grasp.rpy_rad", source)
        if "rpy_rad" in obj
        else default.rpy_rad
    )
    try:
        return Grasp(offset_m=offset, rpy_rad=rpy)
    except InvalidInputError as exc:
        raise DemonstrationFormatError(source, f"bad value in 'grasp': {exc}") from None


def _task_and_name(obj: Any, source: str) -> tuple[DemonstrationTask, str | None]:
    obj = _check_keys(obj, _TASK_KEYS, "", source)
    name = obj.get("name")
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise DemonstrationFormatError(source, f"'name' must be a non-empty string, got {name!r}")
    description = obj.get("description", DEFAULT_TASK.description)
    if not isinstance(description, str):
        raise DemonstrationFormatError(
            source, f"'description' must be a string, got {description!r}"
        )
    task = DemonstrationTask(
        primary=_container_from_json(
            obj.get("primary", {}), "primary", DEFAULT_TASK.primary, source
        ),
        passive=_container_from_json(
            obj.get("passive", {}), "passive", DEFAULT_TASK.passive, source
        ),
        grasp=_grasp_from_json(obj.get("grasp", {}), DEFAULT_TASK.grasp, source),
        description=description,
    )
    return task, name


def _decode_task_json(text: str, source: str) -> tuple[DemonstrationTask, str | None]:
    try:
        obj = json.loads(text.removeprefix("\ufeff"))
    except json.JSONDecodeError as exc:
        raise DemonstrationFormatError(source, f"not valid JSON: {exc.msg}", exc.lineno) from None
    return _task_and_name(obj, source)


def task_from_json(obj: Any, source: str = TASK_FILE) -> DemonstrationTask:
    """Build a task from the decoded content of ``task.json`` (layout in the module docstring).

    Args:
        obj: The decoded JSON object (a dict). A ``"name"`` key is checked but not kept here;
            :func:`read_demonstration` uses it.
        source: File name used in error messages.

    Raises:
        DemonstrationFormatError: Unknown keys or invalid values; the message names the key.
    """
    return _task_and_name(obj, source)[0]


def container_to_json(c: Container) -> dict[str, float]:
    """``{"a", "b", "n", "h", "wall_m"}`` of a container, as in ``task.json`` [m]."""
    return {"a": c.a, "b": c.b, "n": c.n, "h": c.h, "wall_m": c.wall_m}


def task_to_json(task: DemonstrationTask) -> dict[str, Any]:
    """The task as a JSON-ready dict that :func:`task_from_json` reads back unchanged."""
    out: dict[str, Any] = {
        "primary": container_to_json(task.primary),
        "passive": container_to_json(task.passive),
        "grasp": {
            "offset_m": [float(v) for v in task.grasp.offset_m],
            "rpy_rad": [float(v) for v in task.grasp.rpy_rad],
        },
    }
    if task.description:
        out["description"] = task.description
    return out


# ---------------------------------------------------------------------------------------------
# Folders


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise DemonstrationFormatError(path, "file is missing")
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DemonstrationFormatError(path, f"not UTF-8 text ({exc.reason})") from None
    except OSError as exc:
        raise DemonstrationFormatError(path, f"cannot read file: {exc.strerror}") from None


def read_demonstration(path: str | Path, name: str | None = None) -> Demonstration:
    """Read a demonstration folder (``joint_angles.csv``, ``object_poses.csv``, ``task.json``).

    Args:
        path: The folder.
        name: Overrides the name; otherwise ``task.json``'s ``"name"``, else the folder name.

    Raises:
        DemonstrationFormatError: Missing folder or file, or a file in the wrong layout.
    """
    folder = Path(path)
    if not folder.exists():
        raise DemonstrationFormatError(folder, "demonstration folder does not exist")
    if not folder.is_dir():
        raise DemonstrationFormatError(folder, "not a folder (expected a demonstration folder)")
    joints_path = folder / JOINT_ANGLES_FILE
    pose_path = folder / OBJECT_POSES_FILE
    task_path = folder / TASK_FILE
    recording = parse_joint_angles(_read_text(joints_path), str(joints_path))
    T_world_passive = parse_object_pose(_read_text(pose_path), str(pose_path))
    task, json_name = DEFAULT_TASK, None
    if task_path.exists():
        task, json_name = _decode_task_json(_read_text(task_path), str(task_path))
    return Demonstration(
        name=name or json_name or folder.resolve().name,
        recording=recording,
        T_world_passive=T_world_passive,
        task=task,
        source_dir=folder,
    )


def load_demonstration_texts(
    joint_angles: str, object_poses: str, task_json: str | None, name: str
) -> Demonstration:
    """Build a demonstration from in-memory file contents (REST uploads).

    Args:
        joint_angles: Content of ``joint_angles.csv``.
        object_poses: Content of ``object_poses.csv``.
        task_json: Content of ``task.json``, or ``None`` for :data:`DEFAULT_TASK`.
        name: Name of the demonstration (takes precedence over ``task.json``'s).

    Raises:
        DemonstrationFormatError: A text is not in the expected layout (named by file name).
    """
    recording = parse_joint_angles(joint_angles, JOINT_ANGLES_FILE)
    T_world_passive = parse_object_pose(object_poses, OBJECT_POSES_FILE)
    task = DEFAULT_TASK
    if task_json is not None and task_json.strip():
        task, _ = _decode_task_json(task_json, TASK_FILE)
    return Demonstration(name=name, recording=recording, T_world_passive=T_world_passive, task=task)


def write_joint_angles(path: str | Path, recording: JointRecording) -> None:
    """Atomically write ``recording`` to ``path`` in the recorder layout."""
    write_text_atomic(Path(path), format_joint_angles(recording))


def write_demonstration(folder: str | Path, demo: Demonstration) -> None:
    """Write ``demo`` as a folder that :func:`read_demonstration` reads back unchanged.

    The folder is created if needed; each of the three files is replaced atomically.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    task = {"name": demo.name, **task_to_json(demo.task)}
    write_text_atomic(out / JOINT_ANGLES_FILE, format_joint_angles(demo.recording))
    write_text_atomic(out / OBJECT_POSES_FILE, format_object_pose(demo.T_world_passive))
    write_text_atomic(out / TASK_FILE, json.dumps(task, indent=2) + "\n")
