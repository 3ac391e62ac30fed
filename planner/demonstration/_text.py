"""Line and cell checks shared by the readers of ``joint_angles.csv`` and ``object_poses.csv``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from planner.errors import DemonstrationFormatError, InvalidInputError

__all__ = ["frozen_array", "number_problem", "reject_blank_lines", "text_lines"]


def frozen_array(value: Any, shape: tuple[int | None, ...], what: str) -> np.ndarray:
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


def text_lines(text: str, source: str) -> list[str]:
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


def reject_blank_lines(lines: Sequence[str], source: str, first_line: int = 1) -> None:
    for i, line in enumerate(lines):
        if not line.strip():
            raise DemonstrationFormatError(
                source,
                "blank line inside the data (only trailing blank lines are allowed)",
                first_line + i,
            )


def number_problem(cell: str) -> str | None:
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
