"""Tests for planner.collision: primary vs passive, primary vs table, swept sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import ATOL, MESH_GAP_ATOL_M, assert_arrays_close
from scipy.spatial.transform import Rotation

from planner.collision import TABLE_Z_M, PairChecker, swept_samples
from planner.containers import Container
from planner.errors import InvalidInputError
from planner.se3 import exp6, invert, log6, pose_from_xyz_yaw, sclerp, screw_curve

PRIMARY = Container(0.0325, 0.0325, 2.0, 0.10)  # demo primary (REFERENCE §2)
PASSIVE = Container(0.08, 0.08, 2.0, 0.055)  # demo passive
PASSIVE_XYZ = np.array([0.9, 0.2, TABLE_Z_M])
T_WORLD_PASSIVE = pose_from_xyz_yaw(*PASSIVE_XYZ, 0.3)


def pose(xyz: np.ndarray | list[float], rotvec: list[float] | None = None) -> np.ndarray:
    T = np.eye(4)
    if rotvec is not None:
        T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = xyz
    return T


def above_passive(dx: float, dy: float, z: float, rotvec: list[float] | None = None) -> np.ndarray:
    """Primary pose with its base at (dx, dy, z) relative to the passive's base [m]."""
    return pose(PASSIVE_XYZ + np.array([dx, dy, z]), rotvec)


@pytest.fixture(scope="module")
def checker() -> PairChecker:
    return PairChecker(PRIMARY, PASSIVE, T_WORLD_PASSIVE)


def test_primary_pushed_into_the_wall_collides(checker: PairChecker) -> None:
    straddling = above_passive(PASSIVE.a, 0.0, 0.02)  # the wall runs through the primary
    assert checker.collides(straddling)
    assert checker.distance(straddling) == 0.0
    # Lowered onto the rim from above: the bottom 2 mm below the rim edge.
    lowered = above_passive(-PASSIVE.a, 0.0, PASSIVE.h - 0.002)
    assert checker.collides(lowered)


def test_near_misses_by_3_mm_do_not_collide(checker: PairChecker) -> None:
    hovering = above_passive(0.0, PASSIVE.a, PASSIVE.h + 0.003)
    assert not checker.collides(hovering)
    assert checker.distance(hovering) == pytest.approx(0.003, abs=MESH_GAP_ATOL_M)

    u = np.array([math.cos(1.1), math.sin(1.1)])
    beside_xy = (PASSIVE.a + PRIMARY.a + 0.003) * u
    beside = above_passive(*beside_xy, 0.0)
    assert not checker.collides(beside)
    assert checker.distance(beside) == pytest.approx(0.003, abs=MESH_GAP_ATOL_M)
    # One more centimetre inwards closes the gap.
    assert checker.collides(above_passive(*(beside_xy - 0.01 * u), 0.0))


def test_primary_inside_the_hollow_passive_does_not_collide() -> None:
    small = Container(0.02, 0.02, 2.0, 0.04)
    checker = PairChecker(small, PASSIVE, T_WORLD_PASSIVE)
    assert not checker.collides(above_passive(0.0, 0.0, PASSIVE.wall_m + 0.005))
    assert not checker.collides(above_passive(0.01, -0.02, 0.02, [0.5, 0.0, 0.0]))
    gap = checker.distance(above_passive(0.0, 0.0, PASSIVE.wall_m + 0.005))
    assert gap == pytest.approx(0.005, abs=MESH_GAP_ATOL_M)
    # Through the floor, or against the inner wall, it does.
    assert checker.collides(above_passive(0.0, 0.0, PASSIVE.wall_m - 0.002))
    inner_wall = PASSIVE.a - PASSIVE.wall_m
    assert checker.collides(above_passive(inner_wall - small.a + 0.002, 0.0, 0.01))
    assert not checker.collides(above_passive(inner_wall - small.a - 0.002, 0.0, 0.01))


def test_tilted_lip_dipping_into_the_opening_is_free(checker: PairChecker) -> None:
    # Primary tipped 100° about world y, mouth towards −x, its rim dipping below the passive's.
    T = above_passive(0.05, 0.0, PASSIVE.h + 0.04, [0.0, -math.radians(100.0), 0.0])
    world = PRIMARY.cup_mesh().vertices @ T[:3, :3].T + T[:3, 3]
    assert world[:, 2].min() < PASSIVE_XYZ[2] + PASSIVE.h - 0.005
    assert not checker.collides(T)
    # Lowered by 5 cm the lip reaches the passive's floor.
    lowered = T.copy()
    lowered[2, 3] -= 0.05
    assert checker.collides(lowered)


def poses_near_passive(
    rng: np.random.Generator, M: int, rotation_seed: int, low: list[float], high: list[float]
) -> np.ndarray:
    """M poses (M, 4, 4) of random orientation, placed uniformly in the box [low, high) [m]
    around the passive's base."""
    T_seq = np.tile(np.eye(4), (M, 1, 1))
    T_seq[:, :3, :3] = Rotation.random(M, random_state=rotation_seed).as_matrix()
    T_seq[:, :3, 3] = PASSIVE_XYZ + rng.uniform(low, high, (M, 3))
    return T_seq


def test_first_hits_agree_with_fcl_without_the_sphere_prefilter(checker: PairChecker) -> None:
    M = 400
    T_seq = poses_near_passive(np.random.default_rng(7), M, 8, [-0.2, -0.2, -0.05], [0.2] * 3)
    hits = checker.first_hits(T_seq)
    assert hits.shape == (M,) and hits.dtype == bool
    assert 0.1 < hits.mean() < 0.9  # the sample exercises both answers
    # distance() runs fcl on every pose, with no bounding-sphere shortcut.
    expected = np.array([checker.distance(T) == 0.0 for T in T_seq])
    assert np.array_equal(hits, expected)
    assert [checker.collides(T) for T in T_seq[:50]] == hits[:50].tolist()


def test_bad_poses_are_rejected(checker: PairChecker) -> None:
    with pytest.raises(InvalidInputError):
        checker.collides(np.eye(3))
    with pytest.raises(InvalidInputError):
        checker.first_hits(np.eye(4))
    with pytest.raises(InvalidInputError):
        PairChecker(PRIMARY, PASSIVE, np.full((4, 4), np.nan))


# ---------------------------------------------------------------------- table


def test_table_check_upright_and_lying(checker: PairChecker) -> None:
    assert not checker.table_collides(pose([0.8, 0.0, TABLE_Z_M + 0.001]))
    assert checker.table_collides(pose([0.8, 0.0, TABLE_Z_M - 0.001]))
    lying = [math.pi / 2, 0.0, 0.0]
    assert not checker.table_collides(pose([0.8, 0.0, TABLE_Z_M + PRIMARY.a + 0.001], lying))
    assert checker.table_collides(pose([0.8, 0.0, TABLE_Z_M + PRIMARY.a - 0.002], lying))
    assert not checker.table_collides(pose([0.8, 0.0, 0.0]), table_z=-0.001)
    assert checker.table_collides(pose([0.8, 0.0, 0.0]), table_z=0.001)


def test_table_check_matches_the_lowest_mesh_vertex(checker: PairChecker) -> None:
    rng = np.random.default_rng(3)
    vertices = PRIMARY.cup_mesh().vertices
    M = 300
    rotations = Rotation.random(M, random_state=4).as_matrix()
    positions = np.column_stack(
        [rng.uniform(0.6, 1.0, M), rng.uniform(-0.3, 0.3, M), rng.uniform(-0.2, 0.1, M)]
    )
    got, expected = [], []
    for R, p in zip(rotations, positions, strict=True):
        lowest = float(np.min(vertices @ R[2] + p[2]))
        if abs(lowest - TABLE_Z_M) < 1e-6:
            continue  # touching: either answer is fine
        T = pose(p)
        T[:3, :3] = R
        got.append(checker.table_collides(T))
        expected.append(lowest < TABLE_Z_M)
    assert got == expected
    assert 0.1 < np.mean(expected) < 0.9


# ---------------------------------------------------------------------- swept sampling


def random_path(seed: int, M: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    T_seq = np.tile(np.eye(4), (M, 1, 1))
    T_seq[:, :3, :3] = Rotation.random(M, random_state=seed).as_matrix()
    T_seq[:, :3, 3] = rng.uniform(-0.3, 0.3, (M, 3))
    return T_seq


def test_swept_samples_bound_the_point_step_and_keep_the_poses() -> None:
    T_seq = random_path(11, 6)
    step, radius = 0.01, 0.12
    dense, segment = swept_samples(T_seq, step, radius_m=radius)
    assert dense.shape[1:] == (4, 4) and len(dense) == len(segment)
    assert np.all(np.diff(segment) >= 0)
    assert segment[-1] == len(T_seq) - 1
    for j in range(len(T_seq)):
        first = int(np.flatnonzero(segment == j)[0])
        assert_arrays_close(dense[first], T_seq[j], atol=ATOL)
    assert_arrays_close(dense[-1], T_seq[-1], atol=ATOL)

    rng = np.random.default_rng(12)
    body = rng.normal(size=(500, 3))
    body *= radius * rng.uniform(0.0, 1.0, (500, 1)) / np.linalg.norm(body, axis=1, keepdims=True)
    body[:100] *= radius / np.linalg.norm(body[:100], axis=1, keepdims=True)  # on the sphere
    world = np.einsum("kij,pj->kpi", dense[:, :3, :3], body) + dense[:, None, :3, 3]
    moves = np.linalg.norm(np.diff(world, axis=0), axis=2)
    assert moves.max() <= step + ATOL
    assert moves.max() > 0.5 * step  # and not absurdly conservative


def test_swept_samples_lie_on_the_screw_geodesic() -> None:
    T_seq = random_path(21, 3)
    dense, segment = swept_samples(T_seq, 0.02, radius_m=0.1)
    for j in range(len(T_seq) - 1):
        on_segment = dense[segment == j]
        k = len(on_segment)
        for i, T in enumerate(on_segment):
            assert_arrays_close(T, sclerp(T_seq[j], T_seq[j + 1], i / k), atol=1e-9)


def test_swept_samples_edge_cases() -> None:
    T = random_path(5, 1)
    dense, segment = swept_samples(T, radius_m=0.1)
    assert_arrays_close(dense, T)
    assert segment.tolist() == [0]
    still, segment = swept_samples(np.stack([T[0], T[0]]), radius_m=0.1)
    assert len(still) == 2
    assert segment.tolist() == [0, 1]
    with pytest.raises(InvalidInputError):
        swept_samples(T, 0.0, radius_m=0.1)
    with pytest.raises(InvalidInputError):
        swept_samples(T, radius_m=-1.0)
    with pytest.raises(InvalidInputError):
        swept_samples(np.zeros((0, 4, 4)), radius_m=0.1)


def test_swept_samples_skip_the_logarithm_only_where_it_would_give_one_sample() -> None:
    """Dense and sparse steps mixed: the fast path for close poses gives exactly the samples
    of the per-pair screw bound (an independent loop over log6 here)."""
    rng = np.random.default_rng(3)
    T = [np.eye(4)]
    for k in range(300):
        step = 0.0005 if k % 7 else 0.03  # mostly sub-millimetre, now and then 3 cm
        twist = np.r_[rng.normal(0.0, step, 3), rng.normal(0.0, 20 * step, 3)]
        T.append(T[-1] @ exp6(twist))
    T_all = np.array(T)
    radius = 0.12
    dense, segment = swept_samples(T_all, 0.005, radius_m=radius)
    expected, expected_segment = [], []
    for j in range(len(T_all) - 1):
        xi = log6(invert(T_all[j]) @ T_all[j + 1])
        k = max(1, math.ceil((np.linalg.norm(xi[:3]) + np.linalg.norm(xi[3:]) * radius) / 0.005))
        curve = screw_curve(T_all[j], xi, np.arange(k) / k)
        curve[0] = T_all[j]
        expected.append(curve)
        expected_segment.append(np.full(k, j))
    expected.append(T_all[-1:])
    expected_segment.append(np.array([len(T_all) - 1]))
    assert_arrays_close(dense, np.concatenate(expected), atol=1e-12)
    assert np.array_equal(segment, np.concatenate(expected_segment))


def test_table_hits_equal_the_per_pose_fcl_check(checker: PairChecker) -> None:
    rng = np.random.default_rng(5)
    M = 300
    T_seq = np.tile(np.eye(4), (M, 1, 1))
    T_seq[:, :3, :3] = Rotation.random(M, random_state=6).as_matrix()
    T_seq[:, :3, 3] = np.column_stack(
        [rng.uniform(0.6, 1.0, M), rng.uniform(-0.3, 0.3, M), rng.uniform(-0.2, 0.1, M)]
    )
    hits = checker.table_hits(T_seq)
    assert 0.1 < hits.mean() < 0.9
    assert hits.tolist() == [checker.table_collides(T) for T in T_seq]
    # a pose far above the table is decided without FCL, a pose into it by FCL
    assert checker.table_hits(
        np.stack([pose([0.8, 0.0, 0.5]), pose([0.8, 0.0, -0.1])])
    ).tolist() == [
        False,
        True,
    ]


def test_first_hits_above_the_rim_are_clear_without_fcl(checker: PairChecker) -> None:
    # Upright primaries hovering just above the passive's rim plane, and just below it.
    above = pose(PASSIVE_XYZ + np.array([0.0, 0.0, PASSIVE.h + 0.002]))
    below = pose(PASSIVE_XYZ + np.array([PASSIVE.a, 0.0, PASSIVE.h - 0.01]))
    assert checker.first_hits(np.stack([above, below])).tolist() == [
        checker.distance(above) == 0.0,
        checker.distance(below) == 0.0,
    ]


def test_collision_geometry_is_built_only_when_fcl_is_asked() -> None:
    # A container of its own (the caches are per container): the prefilters decide these
    # poses, so no BVH is built; the hull points are the cup mesh's outer wall all the same.
    primary = Container(0.031, 0.029, 3.0, 0.09)
    passive = Container(0.07, 0.09, 1.5, 0.05)
    pair = PairChecker(primary, passive, T_WORLD_PASSIVE)
    assert pair.primary._object is None and pair.passive._object is None
    far = above_passive(0.0, 0.0, 0.5)
    assert pair.first_hits(far[None]).tolist() == [False]
    assert pair.table_hits(far[None]).tolist() == [False]
    assert pair.primary._object is None and pair.passive._object is None
    for body, collider in ((primary, pair.primary), (passive, pair.passive)):
        assert_arrays_close(
            collider.hull_points_m, body.cup_mesh_arrays(96)[0][: 2 * 96], atol=0, rtol=0
        )
    # FCL asked: the passive's object is made at the pose it was given before it existed.
    wall = above_passive(passive.a, 0.0, 0.01)
    assert pair.collides(wall)
    assert pair.passive._object is not None
    fresh = PairChecker(primary, passive, T_WORLD_PASSIVE)
    assert fresh.passive.object is not None  # made before the first query, then placed
    assert fresh.collides(wall) and fresh.distance(far) == pytest.approx(pair.distance(far))


def test_grouped_hits_flag_each_hit_group_once_with_fewer_fcl_calls(checker: PairChecker) -> None:
    rng = np.random.default_rng(11)
    M = 300
    T_seq = poses_near_passive(rng, M, 12, [-0.15, -0.15, -0.06], [0.15] * 3)
    groups = np.sort(rng.integers(0, 40, M))
    every = checker.first_hits(T_seq)
    table_every = checker.table_hits(T_seq)
    calls = 0
    ask = checker._fcl_collides

    def counted(T: np.ndarray) -> bool:
        nonlocal calls
        calls += 1
        return ask(T)

    checker._fcl_collides = counted  # type: ignore[method-assign]
    try:
        grouped = checker.first_hits(T_seq, groups=groups)
    finally:
        del checker._fcl_collides
    assert set(groups[grouped]) == set(groups[every]) and len(set(groups[every])) > 3
    # one flag per hit group, its first hitting pose
    assert sorted(np.flatnonzero(grouped)) == sorted(
        int(np.flatnonzero(every & (groups == g))[0]) for g in set(groups[every])
    )
    assert calls < int(np.sum(every))  # the hits after a group's first were not asked
    table = checker.table_hits(T_seq, groups=groups)
    assert set(groups[table]) == set(groups[table_every]) and table_every.any()


def _prefilter_unsure(pair: PairChecker, T: np.ndarray, table_z: float) -> np.ndarray:
    """Poses (K, 4, 4) that the prefilters of first_hits or table_hits send to FCL, by
    their own definition (exact hull and sphere), independently of the box and bounds."""
    centres = T[:, :3, 2] * pair.primary.sphere_centre_m[2] + T[:, :3, 3]
    near = np.linalg.norm(centres - pair._passive_centre, axis=1) <= pair._reach_m
    axis = pair.T_world_passive[:3, 2]
    hull_world = (
        np.einsum("kij,pj->kpi", T[:, :3, :3], pair.primary.hull_points_m) + T[:, None, :3, 3]
    )
    lowest = np.min((hull_world - pair.T_world_passive[:3, 3]) @ axis, axis=1)
    below = lowest <= pair.passive.container.h + 1e-3
    table = np.min(hull_world[..., 2], axis=1) <= table_z + 1e-3
    return (near & below) | table


@pytest.mark.parametrize("n", [0.5, 2.0, 5.0])
def test_unsure_segments_keep_every_sample_a_prefilter_would_send_to_fcl(n: float) -> None:
    # Paths through, over and beside the passive and down to the table: every sub-sampled
    # pose the prefilters cannot clear lies on a kept segment, and the kept segments'
    # samples are those of the whole path to the bit, so the hits are the same.
    primary = Container(0.03, 0.045, n, 0.09)
    passive = Container(0.07, 0.05, n, 0.06)
    pair = PairChecker(primary, passive, T_WORLD_PASSIVE)
    rng = np.random.default_rng(int(10 * n))
    cleared = asked = 0
    for _ in range(6):
        T = [above_passive(*rng.uniform(-0.3, 0.3, 2), rng.uniform(0.0, 0.25))]
        for _ in range(80):
            twist = np.r_[rng.normal(0.0, 0.012, 3), rng.normal(0.0, 0.06, 3)]
            T.append(T[-1] @ exp6(twist))
        path = np.array(T)
        dense, segment = swept_samples(path, 0.005, radius_m=primary.bounding_radius_m)
        keep = pair.unsure_segments(path, table_z=TABLE_Z_M)
        unsure = _prefilter_unsure(pair, dense, TABLE_Z_M)
        assert np.all(keep[segment[unsure]])
        cleared += int(np.count_nonzero(~keep))
        asked += int(np.count_nonzero(unsure))
        kept, kept_segment = swept_samples(
            path, 0.005, radius_m=primary.bounding_radius_m, keep=keep
        )
        assert kept.tobytes() == dense[keep[segment]].tobytes()
        assert np.array_equal(kept_segment, segment[keep[segment]])
    assert cleared > 0, "the bound clears segments far from both"
    assert asked > 0, "and some samples are near enough to ask FCL"


def test_cheap_bounds_hold_the_exact_ones() -> None:
    # The box holds the hull, the sphere radius lies within its bounds (closed forms around
    # the rim radius's search), the body radius bounds every hull point: rims of every kind.
    rng = np.random.default_rng(4)
    for n in (0.5, 1.0, 1.5, 2.0, 2.0000001, 2.5, 4.0, 8.0, 30.0):
        c = Container(float(rng.uniform(0.01, 0.2)), float(rng.uniform(0.01, 0.2)), n, 0.08)
        collider = PairChecker(c, PASSIVE, T_WORLD_PASSIVE).primary
        hull, box = collider.hull_points_m, collider.box_points_m
        assert np.all(hull.min(axis=0) >= box.min(axis=0))
        assert np.all(hull.max(axis=0) <= box.max(axis=0))
        inner, outer = collider.sphere_radius_bounds_m
        assert inner <= collider.sphere_radius_m <= outer
        assert outer - inner <= 1e-7 * outer  # tight: the exact radius is rarely needed
        assert np.max(np.linalg.norm(hull, axis=1)) <= collider.body_radius_m


def test_first_hits_beside_the_passive_are_clear_without_fcl(
    checker: PairChecker, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Upright primaries beside the passive's wall, below its rim: 5 mm away (a vertical
    # plane separates the hulls), and 0.05 mm away (within the separation margin: FCL asks).
    asked: list[np.ndarray] = []
    fcl_collides = PairChecker._fcl_collides

    def counted(self: PairChecker, T: np.ndarray) -> bool:
        asked.append(T)
        return fcl_collides(self, T)

    monkeypatch.setattr(PairChecker, "_fcl_collides", counted)
    beside = PASSIVE.a + PRIMARY.a
    apart = above_passive(beside + 0.005, 0.0, 0.005)
    close = above_passive(beside + 5e-5, 0.0, 0.005)
    assert checker.first_hits(np.stack([apart, close])).tolist() == [False, False]
    assert len(asked) == 1 and np.array_equal(asked[0], close)
    assert checker.distance(apart) > 0.004


@pytest.mark.parametrize("n", [0.5, 2.0, 5.0])
def test_lowest_point_prefilter_is_the_whole_hulls_answer(n: float) -> None:
    # The box, then a few hull points, then the whole hull: the same verdict as the whole
    # hull asked alone, for limits on both sides of each pose's lowest point (down to a hair
    # away), with one slack for all or one per pose.
    primary = Container(0.03, 0.045, n, 0.09)
    pair = PairChecker(primary, PASSIVE, T_WORLD_PASSIVE)
    rng = np.random.default_rng(int(10 * n))
    along = Rotation.random(400, random_state=rng).as_matrix()[:, 2]
    offset = rng.uniform(-0.1, 0.1, 400)
    lowest = np.min(along @ pair.primary.hull_points_m.T, axis=1) + offset
    gap = rng.choice([-1e-2, -1e-6, -1e-11, 0.0, 1e-11, 1e-6, 1e-2], 400)
    slack = rng.uniform(0.0, 0.01, 400)
    limit = lowest + gap
    for i in range(0, 400, 40):  # one limit and slack for a block of poses
        rows = slice(i, i + 40)
        got = pair._lowest_at_most(along[rows], offset[rows], float(limit[i]))
        assert np.array_equal(got, lowest[rows] <= limit[i])
        got = pair._lowest_at_most(along[rows], offset[rows], float(limit[i]), slack[rows])
        assert np.array_equal(got, lowest[rows] <= limit[i] + slack[rows])
    # both verdicts occur, some decided by the few points alone
    assert 0 < np.count_nonzero(lowest <= limit) < 400
