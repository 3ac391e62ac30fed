"""SE(3) helpers against independent formulas (SciPy's matrix exponential and logarithm)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import ATOL, assert_arrays_close
from scipy.linalg import expm, logm

from planner.errors import InvalidInputError
from planner.se3 import (
    as_pose,
    as_poses,
    axis_tilt_rad,
    exp6,
    exp6_batch,
    invert,
    pose_from_xyz_yaw,
    quat_chordal_distance,
    quat_wxyz,
    sclerp,
    screw_curve,
    screw_curve_positions,
    yaw_of,
)


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    xi = np.r_[rng.normal(0, 0.3, 3), rng.normal(0, 1.0, 3)]
    return exp6(xi)


def _twist_matrix(xi: np.ndarray) -> np.ndarray:
    v, w = xi[:3], xi[3:]
    M = np.zeros((4, 4))
    M[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    M[:3, 3] = v
    return M


@pytest.mark.parametrize("seed", range(5))
def test_sclerp_matches_matrix_exponential_of_matrix_log(seed: int) -> None:
    rng = np.random.default_rng(seed)
    T0, T1 = _random_pose(rng), _random_pose(rng)
    L = np.real(logm(invert(T0) @ T1))
    for tau in (0.0, 0.25, 0.5, 0.9, 1.0):
        assert_arrays_close(sclerp(T0, T1, tau), T0 @ expm(tau * L), atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_screw_curve_matches_expm(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    T0 = _random_pose(rng)
    xi = np.r_[rng.normal(0, 0.3, 3), rng.normal(0, 1.5, 3)]
    taus = np.linspace(0, 1, 9)
    expected = np.array([T0 @ expm(t * _twist_matrix(xi)) for t in taus])
    assert_arrays_close(screw_curve(T0, xi, taus), expected, atol=1e-9)
    assert_arrays_close(screw_curve_positions(T0, xi, taus), expected[:, :3, 3], atol=1e-9)


def test_screw_curve_pure_translation_has_no_nan() -> None:
    xi = np.array([0.1, -0.2, 0.3, 0.0, 0.0, 0.0])
    curve = screw_curve(np.eye(4), xi, np.array([0.0, 0.5, 1.0]))
    assert np.all(np.isfinite(curve))
    assert_arrays_close(curve[-1, :3, 3], xi[:3])


def test_invert_round_trip_and_stacks() -> None:
    rng = np.random.default_rng(3)
    Ts = np.array([_random_pose(rng) for _ in range(4)])
    assert_arrays_close(invert(Ts) @ Ts, np.repeat(np.eye(4)[None], 4, axis=0))


def test_quaternion_order_is_wxyz_and_distance_sign_free() -> None:
    R = exp6(np.r_[0, 0, 0, 0, 0, np.pi / 2])[:3, :3]
    q = quat_wxyz(R)
    assert_arrays_close(q, [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    assert quat_chordal_distance(q, -q) == pytest.approx(0.0)


def test_tilt_of_a_frame_rotated_about_x() -> None:
    T = exp6(np.r_[0, 0, 0, 1.0, 0, 0])
    assert float(axis_tilt_rad(T)) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "bad",
    [np.eye(3), np.full((4, 4), np.nan), np.diag([2.0, 1.0, 1.0, 1.0])],
)
def test_as_pose_rejects_bad_matrices(bad: np.ndarray) -> None:
    with pytest.raises(InvalidInputError):
        as_pose(bad)


def test_yaw_of_inverts_pose_from_xyz_yaw() -> None:
    rng = np.random.default_rng(11)
    for yaw in [*rng.uniform(-math.pi, math.pi, size=20), math.pi, 0.0]:
        T = pose_from_xyz_yaw(*rng.uniform(-1, 1, size=3), yaw)
        assert yaw_of(T) == pytest.approx(yaw, abs=ATOL)
        assert yaw_of(T[:3, :3]) == yaw_of(T)


def test_as_poses_checks_a_stack_and_names_the_bad_pose() -> None:
    good = np.stack([np.eye(4), pose_from_xyz_yaw(0.1, 0.2, 0.3, 0.4)])
    assert_arrays_close(as_poses(good), good)
    bad = good.copy()
    bad[1, 0, 0] = 2.0
    with pytest.raises(InvalidInputError, match="goal 1 is not a rigid transform"):
        as_poses(bad, "goal")
    bad[1, 0, 0] = np.nan
    with pytest.raises(InvalidInputError, match="goal 1 contains NaN"):
        as_poses(bad, "goal")
    with pytest.raises(InvalidInputError, match=r"shape \(K, 4, 4\)"):
        as_poses(np.eye(4), "goal")
    # the same verdict as as_pose, pose by pose, near the tolerance
    nearly = np.eye(4)
    nearly[3, 0] = 5e-10
    as_poses(nearly[None])
    nearly[3, 0] = 2e-9
    with pytest.raises(InvalidInputError):
        as_pose(nearly)
    with pytest.raises(InvalidInputError):
        as_poses(nearly[None])


def _rigid_by_allclose(T: np.ndarray) -> bool:
    """The rigidity test as numpy.allclose states it (the reference of the fast paths)."""
    R = T[:3, :3]
    return bool(
        np.isfinite(T).all()
        and np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], rtol=1e-5, atol=1e-9)
        and np.allclose(R.T @ R, np.eye(3), rtol=1e-5, atol=1e-6)
    )


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # NaN poses
def test_as_pose_and_as_poses_refuse_what_allclose_refuses_near_the_tolerances() -> None:
    rng = np.random.default_rng(12)
    steps = [np.nan, np.inf, 1e-3, 2e-6, 1e-6, 5e-7, 2e-7, 3e-9, 1e-9, 5e-10, 1e-5, 1.2e-5]
    verdicts = set()
    for _ in range(600):
        stack = np.stack([pose_from_xyz_yaw(*rng.uniform(-1, 1, 3), rng.uniform(-3, 3))] * 3)
        k, i, j = rng.integers(3), rng.integers(4), rng.integers(4)
        stack[k, i, j] += rng.choice(steps) * rng.choice([-1.0, 1.0])
        expected = _rigid_by_allclose(stack[k])
        verdicts.add(expected)
        if expected:
            as_pose(stack[k])
            as_poses(stack, "goal")
            continue
        with pytest.raises(InvalidInputError, match=r"^pose "):
            as_pose(stack[k])
        with pytest.raises(InvalidInputError, match=rf"^goal {k} "):
            as_poses(stack, "goal")
    assert verdicts == {True, False}


def test_exp6_batch_matches_exp6() -> None:
    rng = np.random.default_rng(9)
    xis = np.r_[rng.normal(0, 1, (20, 6)), rng.normal(0, 1e-9, (3, 6))]
    batch = exp6_batch(xis)
    for xi, E in zip(xis, batch, strict=True):
        assert_arrays_close(E, exp6(xi), atol=ATOL)
