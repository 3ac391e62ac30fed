"""Path checks on constructed paths whose answers are known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from planner.cframes import frame_from_x
from planner.checks import CheckOptions, check_path
from planner.containers import Container
from planner.se3 import invert, pose_from_xyz_yaw

PRIMARY = Container(0.03, 0.03, 2, 0.10)
PASSIVE = Container(0.08, 0.08, 2, 0.05)
T_WORLD_PASSIVE = pose_from_xyz_yaw(0.9, 0.2, -0.0645, 0.3)
T_PRIMARY_CFRAME = frame_from_x(np.array([0.03, 0.0, 0.10]), np.array([1.0, 0.0, 0.0]))


def _path(
    tilts_deg: list[float], cframe_xy: list[tuple[float, float]], height: float = 0.25
) -> np.ndarray:
    """Primary base poses whose C-frame sits above ``cframe_xy`` (passive frame) at ``height``
    above the passive's base, the primary tilted by the given angles about world x."""
    poses = []
    for tilt, (x, y) in zip(tilts_deg, cframe_xy, strict=True):
        c, s = np.cos(np.radians(tilt)), np.sin(np.radians(tilt))
        T_world_cr = np.eye(4)
        T_world_cr[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
        T_world_cr[:3, 3] = (T_WORLD_PASSIVE @ np.array([x, y, height, 1.0]))[:3]
        poses.append(T_world_cr @ invert(T_PRIMARY_CFRAME))
    return np.array(poses)


def test_pours_in_when_every_tilted_step_is_over_the_opening() -> None:
    tilts = [0, 20, 50, 100, 60, 10]
    xy = [(0.3, 0.3), (0.1, 0.0), (0.02, 0.0), (0.0, 0.01), (0.05, 0.0), (0.3, 0.0)]
    checks = check_path(_path(tilts, xy), T_PRIMARY_CFRAME, PRIMARY, PASSIVE, T_WORLD_PASSIVE)
    assert checks.pour_start_index == 2
    assert checks.pours_in
    assert list(checks.inside_rim) == [False, False, True, True, True, False]
    assert checks.max_tilt_outside_deg == pytest.approx(20.0)  # steps 0, 1, 5: max 20°
    assert checks.collision_free  # far above the passive


def test_tilting_outside_the_rim_does_not_pour_in() -> None:
    tilts = [0, 50, 100, 100]
    xy = [(0.3, 0.3), (0.09, 0.0), (0.0, 0.0), (0.0, 0.0)]  # 9 cm out while tilted 50°
    checks = check_path(_path(tilts, xy), T_PRIMARY_CFRAME, PRIMARY, PASSIVE, T_WORLD_PASSIVE)
    assert checks.pour_start_index == 1
    assert not checks.pours_in
    assert checks.max_tilt_outside_deg == pytest.approx(50.0)


def test_threshold_is_a_parameter() -> None:
    tilts = [0, 50, 100]
    xy = [(0.3, 0.3), (0.09, 0.0), (0.0, 0.0)]
    options = CheckOptions(tilt_threshold_deg=60.0)
    checks = check_path(
        _path(tilts, xy), T_PRIMARY_CFRAME, PRIMARY, PASSIVE, T_WORLD_PASSIVE, options
    )
    assert checks.pour_start_index == 2 and checks.pours_in


def test_never_tilted_enough_does_not_pour() -> None:
    checks = check_path(
        _path([0, 10, 20], [(0, 0)] * 3), T_PRIMARY_CFRAME, PRIMARY, PASSIVE, T_WORLD_PASSIVE
    )
    assert checks.pour_start_index is None and not checks.pours_in
    assert checks.max_tilt_outside_deg == 0.0  # always inside the rim


def test_collision_through_the_wall_is_found_between_path_points() -> None:
    # Upright primary swept sideways through the passive's wall at mid height; only the
    # two end points are given, both clear: the sub-sampling must find the hit.
    start = _path([0], [(-0.25, 0.0)], height=0.12)[0]
    end = _path([0], [(0.25, 0.0)], height=0.12)[0]
    checks = check_path(np.array([start, end]), T_PRIMARY_CFRAME, PRIMARY, PASSIVE, T_WORLD_PASSIVE)
    assert not checks.collision_free and checks.colliding_steps == (1,)
    assert checks.collision_checks > 50


def test_near_miss_above_the_rim_is_clear() -> None:
    # The same sweep 5 mm above the passive's rim (the primary's bottom at h + 5 mm).
    lift = PASSIVE.h + 0.005 + PRIMARY.h  # C-frame height for the bottom at rim + 5 mm
    start = _path([0], [(-0.25, 0.0)], height=lift)[0]
    end = _path([0], [(0.25, 0.0)], height=lift)[0]
    checks = check_path(np.array([start, end]), T_PRIMARY_CFRAME, PRIMARY, PASSIVE, T_WORLD_PASSIVE)
    assert checks.collision_free


def test_primary_below_the_table_is_reported_separately() -> None:
    sunk = _path([0], [(0.5, 0.5)], height=0.05)  # bottom 5 cm below the passive's base
    checks = check_path(sunk, T_PRIMARY_CFRAME, PRIMARY, PASSIVE, T_WORLD_PASSIVE)
    assert checks.collision_free and not checks.table_collision_free


def test_small_cup_moved_through_the_wall_into_the_opening_collides_on_the_way() -> None:
    # Two clear poses, one beside the passive's wall and one inside it, both 2 cm above its
    # bottom: the straight move between them crosses the wall though neither end collides.
    small = Container(0.015, 0.015, 2.0, 0.03)
    cframe = frame_from_x(np.array([small.a, 0.0, small.h]), np.array([1.0, 0.0, 0.0]))

    def beside(dx: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, 3] = T_WORLD_PASSIVE[:3, 3] + np.array([dx, 0.0, 0.02])
        return T

    outside, inside = beside(PASSIVE.a + small.a + 0.01), beside(0.0)
    path = np.stack([outside, inside, inside])
    checks = check_path(path, cframe, small, PASSIVE, T_WORLD_PASSIVE)
    assert checks.colliding_steps == (1,)
    far = np.stack([beside(0.6), beside(0.7)])
    assert check_path(far, cframe, small, PASSIVE, T_WORLD_PASSIVE).collision_free


def test_first_hits_only_gives_the_same_verdicts_and_the_first_step() -> None:
    # The primary upright at mid height of the passive's wall, slid through it over several
    # steps, then sunk into the table: hits at many steps of both kinds.
    through = [_path([0], [(x, 0.0)], height=0.12)[0] for x in np.linspace(-0.25, 0.25, 11)]
    sunk = list(_path([0, 0], [(0.5, 0.5), (0.55, 0.5)], height=0.05))
    path = np.array(through + sunk)
    listed = check_path(path, T_PRIMARY_CFRAME, PRIMARY, PASSIVE, T_WORLD_PASSIVE)
    first = check_path(
        path,
        T_PRIMARY_CFRAME,
        PRIMARY,
        PASSIVE,
        T_WORLD_PASSIVE,
        CheckOptions(list_hits=False),
    )
    assert len(listed.colliding_steps) > 2 and len(listed.table_steps) > 1
    assert first.colliding_steps == listed.colliding_steps[:1]
    assert first.table_steps == listed.table_steps[:1]
    assert first.collision_checks == listed.collision_checks
