"""``joint_angles.csv``: the recording, in the layout Rethink's ``joint_recorder.py`` writes.

Comma separated, header exactly :data:`RECORDER_HEADER`, one row per sample. ``time`` is
seconds since the recorder started (the first row is usually not 0), joints are radians, the
gripper columns are 0–100 (% open, 0 = closed). CRLF line ends, a UTF-8 BOM, whitespace around
cells and trailing blank lines are tolerated. Left-arm values up to
:data:`JOINT_LIMIT_SLACK_RAD` beyond a joint limit are sensor noise and are clipped into the
limits; anything further is rejected.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.demonstration._text import (
    frozen_array,
    number_problem,
    reject_blank_lines,
    text_lines,
)
from planner.errors import DemonstrationFormatError, InvalidInputError
from planner.files import write_text_atomic
from planner.robot import JOINT_LOWER, JOINT_NAMES, JOINT_UPPER

__all__ = [
    "GRIPPER_RANGE",
    "JOINT_ANGLES_FILE",
    "JOINT_LIMIT_SLACK_RAD",
    "RECORDER_HEADER",
    "JointRecording",
    "format_joint_angles",
    "parse_joint_angles",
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

# Encoder noise seen at the joint stops; more than this is a wrong file, not noise [rad].
JOINT_LIMIT_SLACK_RAD = 0.1
# Gripper columns are % open (0–100); allow 1 % calibration overshoot either side.
GRIPPER_RANGE: tuple[float, float] = (-1.0, 101.0)

_N_COLUMNS = len(RECORDER_HEADER)
_COL_TIME = 0
_COLS_Q_LEFT = slice(1, 8)
_COL_GRIPPER_LEFT = 8
_COLS_Q_RIGHT = slice(9, 16)
_COL_GRIPPER_RIGHT = 16
assert RECORDER_HEADER[_COLS_Q_LEFT] == JOINT_NAMES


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
        time_s = frozen_array(self.time_s, (None,), "time_s")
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
            object.__setattr__(self, name, frozen_array(getattr(self, name), shape, name))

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
        # np.median's value, sorted by hand: np.median imports numpy.ma (~20 ms), which
        # nothing else of a second look at a recording needs.
        rates = np.sort(1.0 / np.diff(self.time_s))
        mid = len(rates) // 2
        return float(rates[mid] if len(rates) % 2 else (rates[mid - 1] + rates[mid]) / 2.0)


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
            problem = number_problem(cell)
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
    lines = text_lines(text, source)
    _check_header(lines[0], source)
    data_lines = lines[1:]
    reject_blank_lines(data_lines, source, first_line=2)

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
            source, f"column {RECORDER_HEADER[j]!r}: {number_problem(cell)}", i + 2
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


def write_joint_angles(path: str | Path, recording: JointRecording) -> None:
    """Atomically write ``recording`` to ``path`` in the recorder layout."""
    write_text_atomic(Path(path), format_joint_angles(recording))
