"""Shared test helpers; every numeric tolerance used by the tests lives here."""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from planner.data import DEMONSTRATIONS_DIR

__all__ = [
    "ATOL",
    "FD_ATOL",
    "JACOBIAN_FD_ATOL",
    "MESH_AREA_RTOL",
    "MESH_GAP_ATOL_M",
    "PLAN_REGRESSION_ATOL_RAD",
    "PLAYBACK_LIMIT_RTOL",
    "PLAYBACK_STEP_ATOL_S",
    "POLYLINE_AREA_RTOL",
    "REPLAY_ATOL_M",
    "RTOL",
    "TRACK_ATOL_M",
    "assert_arrays_close",
    "assert_imports_point_down",
    "jumping_arm_texts",
    "package_imports",
    "python_output",
]

ATOL = 1e-9  # absolute tolerance for values of order 1 [m, rad]
RTOL = 0.0
FD_ATOL = 1e-5  # central finite differences with step 1e-6 (tangents, derivatives)
POLYLINE_AREA_RTOL = 1e-4  # dense (4096-point) rim polygon area vs the closed form
MESH_AREA_RTOL = 5e-3  # 96-section cup mesh footprint vs the closed-form opening area
MESH_GAP_ATOL_M = 2e-4  # mesh-to-mesh distance vs the exact gap of the curved shapes [m]


def assert_arrays_close(
    actual: object, expected: object, atol: float = ATOL, rtol: float = RTOL, err_msg: str = ""
) -> None:
    """Assert two arrays have the same shape and agree within ``atol + rtol·|expected|``."""
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    assert a.shape == e.shape, f"shape {a.shape} != {e.shape}. {err_msg}"
    np.testing.assert_allclose(a, e, atol=atol, rtol=rtol, err_msg=err_msg)


JACOBIAN_FD_ATOL = 1e-6  # Jacobian vs central differences of FK with step 1e-6 rad
TRACK_ATOL_M = 0.005  # tool within this of the ScLERP screw at every planner step [m]
REPLAY_ATOL_M = 0.02  # replay through the guiding poses vs the recorded tool path [m]
# Finite differences of a trajectory never exceed its continuous peaks (mean-value theorem:
# |Δq/Δt| ≤ max|q̇|, |Δ²q/Δt²| ≤ max|q̈|), so the only slack the playback checks need is
# floating-point rounding of the differences, relative to the limit.
PLAYBACK_LIMIT_RTOL = 1e-9
PLAYBACK_STEP_ATOL_S = 1e-9  # the CSV's time column is k / 100 written to full precision


def jumping_arm_texts(
    rows: int, folder: Path | None = None, hold_rows: int = 1
) -> tuple[str, str, str]:
    """(joint_angles.csv, object_poses.csv, task.json) of a recording whose arm jumps between
    two real poses of demonstration 1 (its first and its middle row) every ``hold_rows`` rows,
    at 100 Hz.

    Well-formed and small (~210 bytes a row), it is the input that once made the replay, and
    the lip search over it, grow without bound.
    """
    folder = folder or DEMONSTRATIONS_DIR / "demo1_soup_can_bowl"
    header, *recorded = (folder / "joint_angles.csv").read_text(encoding="utf-8").splitlines()
    poses = [recorded[0].split(","), recorded[len(recorded) // 2].split(",")]
    lines = [header]
    for i in range(rows):
        lines.append(",".join([f"{0.01 * i:.2f}", *poses[(i // hold_rows) % 2][1:]]))
    return (
        "\n".join(lines) + "\n",
        (folder / "object_poses.csv").read_text(encoding="utf-8"),
        (folder / "task.json").read_text(encoding="utf-8"),
    )


# Joint paths planned before and after the speed-ups of issue 14 (same algorithm, reordered
# floating-point operations) [rad].
PLAN_REGRESSION_ATOL_RAD = 1e-6


def python_output(code: str) -> str:
    """What a fresh interpreter running ``code`` prints, stripped (it must exit 0)."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return done.stdout.strip()


def package_imports(path: Path, package: str) -> set[str]:
    """The modules of ``package`` (dotted: ``planner.study``) that the source file at
    ``path`` imports from (``from planner.study.config import …`` → ``config``)."""
    prefix = f"{package}."
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(prefix):
            found.add((node.module or "").removeprefix(prefix).split(".")[0])
    return found


def assert_imports_point_down(folder: Path, package: str, order: Sequence[str]) -> None:
    """Every module of the package ``package`` in ``folder`` is placed in ``order`` (lowest
    first) and imports only modules before it."""
    modules = {p.stem for p in folder.glob("*.py")} - {"__init__"}
    assert modules == set(order)
    for name in order:
        lower = set(order[: order.index(name)])
        assert package_imports(folder / f"{name}.py", package) <= lower, name
