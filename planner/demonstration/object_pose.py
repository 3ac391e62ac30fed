"""``object_poses.csv``: where the passive container stood, ``T_world_passive``.

A 4×4 homogeneous matrix in Baxter's ``base`` frame, one row per line, four comma-separated
numbers per line [m]. The rotation must be orthonormal within 1e-3 (small deviations are
removed by SVD) and the container's z axis must be within :data:`MAX_PASSIVE_TILT_DEG` of
world +Z, since containers stand upright on the table.
"""

from __future__ import annotations

import math

import numpy as np

from planner.demonstration._text import number_problem, reject_blank_lines, text_lines
from planner.errors import DemonstrationFormatError, InvalidInputError

__all__ = ["MAX_PASSIVE_TILT_DEG", "OBJECT_POSES_FILE", "format_object_pose", "parse_object_pose"]

OBJECT_POSES_FILE = "object_poses.csv"

# The passive stands on the table, so its axis must be close to world +Z [deg].
MAX_PASSIVE_TILT_DEG = 10.0
# Rotation part of object_poses.csv: reject beyond this, re-orthonormalise below it.
_RIGID_TOL = 1e-3
# Below this the stored rotation is kept bit-exact (so format → parse is the identity).
_ORTHONORMAL_EXACT_TOL = 1e-12
_LAST_ROW_TOL = 1e-6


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
    lines = text_lines(text, source)
    reject_blank_lines(lines, source)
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
            problem = number_problem(cell)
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
