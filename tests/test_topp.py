"""planner.topp: TOPP-RA's joint paths in numpy, equal to scipy's, and toppra without scipy's
interpolation, sparse matrices or matplotlib in the process."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from planner import topp
from planner.robot import JOINT_UPPER, START_CONFIGURATION
from planner.timing import time_parametrize


def _path(seed: int, rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows (rows, 7) [rad] of a random walk and their cumulative distance ``s`` [rad]."""
    rng = np.random.default_rng(seed)
    q = START_CONFIGURATION + np.cumsum(rng.normal(0.0, 0.02, (rows, 7)), axis=0)
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))], q


def _saturated(rows: int = 40) -> np.ndarray:
    """A joint ramped in big steps to its limit and held there while another moves: the
    corner a cubic spline overshoots (the PCHIP path's case)."""
    q = np.tile(START_CONFIGURATION, (rows, 1))
    q[:, 1] = np.minimum(START_CONFIGURATION[1] + 0.08 * np.arange(rows), JOINT_UPPER[1] - 0.001)
    q[:, 0] += 0.03 * np.arange(rows)
    return q


def _where(s: np.ndarray) -> np.ndarray:
    """Points to evaluate at: the knots, between them, and beyond both ends."""
    between = np.linspace(s[0] - 0.05, s[-1] + 0.05, 997)
    return np.concatenate([s, between, [s[-1]], (s[:-1] + s[1:]) / 2])


@pytest.mark.parametrize(("seed", "rows"), [(0, 2), (1, 4), (2, 5), (3, 40), (4, 300)])
def test_the_paths_are_scipys_to_the_last_bit(seed: int, rows: int) -> None:
    s, q = _path(seed, rows)
    at = _where(s)
    pairs = [
        (topp.spline_path(s, q), topp.scipy_spline_path(s, q)),
        (topp.shape_preserving_path(s, q), topp.scipy_shape_preserving_path(s, q)),
    ]
    for own, scipys in pairs:
        assert np.array_equal(own.path_interval, scipys.path_interval) and own.dof == 7
        for order in (0, 1, 2):
            assert np.array_equal(own(at, order), scipys(at, order)), order
        assert np.array_equal(own(float(s[1]) / 3), scipys(float(s[1]) / 3))
        assert own(float(s[1]) / 3).shape == (7,)
    assert np.allclose(pairs[0][0](s), q, rtol=0, atol=1e-12)  # through every row


def test_three_rows_make_scipys_parabola() -> None:
    s, q = _path(5, 3)
    at = _where(s)
    own, scipys = topp.spline_path(s, q), topp.scipy_spline_path(s, q)
    for order in (0, 1, 2):  # a dense 3 × 3 solve: numpy's LAPACK, not scipy's
        np.testing.assert_allclose(own(at, order), scipys(at, order), rtol=1e-12, atol=1e-12)
    assert np.ptp(own(at, 2), axis=0) == pytest.approx(np.zeros(7), abs=1e-9)  # one parabola


@pytest.mark.parametrize("q", [_path(6, 150)[1], _saturated()], ids=["wandering", "saturated"])
def test_timings_are_those_of_scipys_paths(q: np.ndarray, monkeypatch: pytest.MonkeyPatch) -> None:
    """The playback is the one TOPP-RA makes along scipy's paths (before these paths were
    the module's own), sample for sample."""
    own = time_parametrize(q, 0.3)
    monkeypatch.setattr(topp, "spline_path", topp.scipy_spline_path)
    monkeypatch.setattr(topp, "shape_preserving_path", topp.scipy_shape_preserving_path)
    scipys = time_parametrize(q, 0.3)
    for name in ("time_s", "q", "row_time_s"):
        assert np.array_equal(getattr(own, name), getattr(scipys, name)), name


def _run(code: str) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    return done.stdout.split("\n")


def test_timing_a_path_imports_no_scipy_interpolate_sparse_or_matplotlib() -> None:
    """And what toppra took as stand-ins still works afterwards: its own spline path (scipy's
    CubicSpline, imported then), scipy.sparse as an attribute of scipy and as an import."""
    code = (
        "import sys\n"
        "import numpy as np\n"
        "from planner.timing import time_parametrize\n"
        "time_parametrize(np.linspace(np.zeros(7), np.ones(7), 30))\n"
        "heavy = ('scipy.interpolate', 'scipy.sparse', 'scipy.special', 'matplotlib')\n"
        "print('toppra' in sys.modules, sorted(set(heavy) & set(sys.modules)))\n"
        "import scipy, toppra\n"
        "print(type(scipy.sparse).__name__, scipy.sparse.csr_matrix(np.eye(2)).nnz)\n"
        "print(toppra.SplineInterpolator([0.0, 1.0, 2.0], [[0.0], [1.0], [0.0]])(1.0))\n"
        "import scipy.interpolate, toppra.interpolator\n"
        "print(scipy.interpolate.CubicSpline([0.0, 1.0, 2.0], [0.0, 1.0, 4.0])(3.0))\n"
    )
    loaded, sparse, spline, cubic, _ = _run(code)
    assert loaded == "True []"
    assert sparse == "module 2"
    assert spline == "[1.]"
    assert cubic == "9.0"


def test_toppra_takes_the_real_modules_when_they_are_imported_already() -> None:
    code = (
        "import scipy.interpolate, scipy.sparse\n"
        "import planner.topp, toppra.interpolator, toppra.solverwrapper.ecos_solverwrapper as e\n"
        "print(toppra.interpolator.CubicSpline is scipy.interpolate.CubicSpline)\n"
        "print(e.scipy.sparse is scipy.sparse)\n"
    )
    assert _run(code)[:2] == ["True", "True"]


def test_the_trajectory_is_toppras_at_every_sample_time() -> None:
    """The vectorised evaluation equals toppra's own (point by point), sample for sample."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    s, q = _path(7, 60)
    path = topp.spline_path(s, q)
    limits = np.column_stack([-np.ones(7), np.ones(7)])
    problem = toppra.algorithm.TOPPRA(
        [
            toppra.constraint.JointVelocityConstraint(limits),
            toppra.constraint.JointAccelerationConstraint(2 * limits),
        ],
        path,
        gridpoints=np.linspace(0.0, s[-1], 300),
        parametrizer="ParametrizeConstAccel",
    )
    toppras = problem.compute_trajectory(0.0, 0.0)
    ours = topp._ConstantAcceleration(toppras)
    assert ours.duration == toppras.duration > 0
    times = np.r_[np.arange(0.0, ours.duration, 0.01), ours.duration, ours.duration + 0.5]
    assert np.array_equal(ours(times), toppras(times))
