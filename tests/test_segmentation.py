"""Constant-screw segmentation: known screws come back, tolerances hold on every segment."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner.errors import InvalidInputError
from planner.se3 import exp6, invert, log6, screw_curve
from planner.segmentation import (
    SegmentationOptions,
    guiding_poses,
    segment_screws,
    thin_path,
)

# Three screws with sharp changes of direction: translate, turn while rising, translate back.
SCREWS = [
    np.array([0.30, 0.0, 0.0, 0.0, 0.0, 0.0]),
    np.array([0.0, 0.0, 0.15, 0.0, 0.0, 1.6]),
    np.array([0.0, -0.25, -0.05, 0.9, 0.0, 0.0]),
]


def _path_from_screws(samples: int = 300) -> tuple[np.ndarray, list[int]]:
    T = np.eye(4)
    T[:3, 3] = (0.6, 0.4, 0.2)
    poses, breaks = [T], []
    for xi in SCREWS:
        start = poses[-1]
        poses.extend(start @ exp6(t * xi) for t in np.linspace(0, 1, samples)[1:])
        breaks.append(len(poses) - 1)
    return np.array(poses), breaks


def test_known_screws_are_recovered() -> None:
    path, breaks = _path_from_screws()
    rows = segment_screws(path)
    assert rows[0] == 0 and rows[-1] == len(path) - 1
    assert len(rows) == len(SCREWS) + 1
    # Each found end lies within the tolerance band past the true break: the next screw
    # can be followed for at most ~1.5 cm / 0.3 rad before the fit fails.
    for found, true in zip(rows[1:-1], breaks[:-1], strict=True):
        assert true <= found
        travel = np.linalg.norm(path[found, :3, 3] - path[true, :3, 3])
        turn = np.linalg.norm(log6(invert(path[true]) @ path[found])[3:])
        assert travel <= 0.03 and turn <= 0.3


def test_every_segment_satisfies_the_tolerance() -> None:
    path, _ = _path_from_screws()
    opt = SegmentationOptions()
    rows = segment_screws(path, opt)
    for s, e in itertools.pairwise(rows):
        xi = log6(invert(path[s]) @ path[e])
        curve = screw_curve(path[s], xi, np.linspace(0, 1, 2001))
        for T in path[s : e + 1 : 5]:
            d = np.linalg.norm(curve[:, :3, 3] - T[:3, 3], axis=1)
            assert d.min() <= opt.position_tol_m + 1e-3


def test_single_screw_gives_one_segment() -> None:
    T0 = np.eye(4)
    path = screw_curve(T0, np.array([0.2, 0.1, 0.0, 0.0, 0.3, 0.5]), np.linspace(0, 1, 400))
    assert list(segment_screws(path)) == [0, 399]


def test_thinning_drops_close_poses_and_keeps_the_last() -> None:
    positions = np.c_[np.linspace(0, 0.1, 101), np.zeros(101), np.zeros(101)]  # 1 mm apart
    kept = thin_path(positions, 0.005)
    assert kept[0] == 0 and kept[-1] == 100
    assert np.all(np.diff(positions[kept, 0])[:-1] >= 0.005 - 1e-12)


def test_guiding_poses_relative_to_passive_and_roi() -> None:
    path, _ = _path_from_screws()
    T_world_passive = np.eye(4)
    T_world_passive[:3, 3] = path[325, :3, 3] - np.array([0, 0, 0.15])  # rim 5 cm below
    full = guiding_poses(path, T_world_passive)
    assert np.allclose(T_world_passive @ full.T_passive_gripper, full.T_world_gripper)
    roi = guiding_poses(path, T_world_passive, SegmentationOptions(roi_factor=1.5), 0.10)
    # Closest approach 5 cm → radius 7.5 cm: only the pose at the first break is that close.
    assert list(roi.rows) == [325]
    wide = guiding_poses(path, T_world_passive, SegmentationOptions(roi_factor=8.0), 0.10)
    assert len(wide) > 1 and set(wide.rows) <= set(full.rows)
    k = list(full.rows).index(wide.rows[0])
    assert list(full.rows[k : k + len(wide)]) == list(wide.rows)  # a contiguous run


def test_region_of_interest_never_drops_the_rows_it_must_keep() -> None:
    """The lab's rule keeps one pose here; the pour (rows 200–520) widens it to the segments
    that cover it: the guiding pose at or before row 200 through the one at or after 520."""
    path, _ = _path_from_screws()
    T_world_passive = np.eye(4)
    T_world_passive[:3, 3] = path[325, :3, 3] - np.array([0, 0, 0.15])
    full = guiding_poses(path, T_world_passive)
    keep = np.zeros(len(path), dtype=bool)
    keep[200:521] = True
    roi = guiding_poses(path, T_world_passive, SegmentationOptions(roi_factor=1.5), 0.10, keep)
    assert roi.rows[0] <= 200 and roi.rows[-1] >= 520
    k = list(full.rows).index(roi.rows[0])
    assert list(full.rows[k : k + len(roi)]) == list(roi.rows)  # still a contiguous run
    # nothing more than needed: the next guiding poses outward are beyond the pour
    assert full.rows[k + 1] > 200 and (k + len(roi) == len(full) or roi.rows[-2] < 520)
    # with no row to keep it is the lab's rule
    none = guiding_poses(
        path, T_world_passive, SegmentationOptions(roi_factor=1.5), 0.10, np.zeros(len(path), bool)
    )
    assert list(none.rows) == [325]


def test_segmentation_of_shipped_demonstration_is_realistic(demo1, arm) -> None:  # type: ignore[no-untyped-def]
    path = arm.fk_batch(demo1.recording.q_left)
    g = guiding_poses(path, np.asarray(demo1.T_world_passive))
    assert 7 <= g.n_segments <= 18  # REFERENCE §1: real recordings give 7–18


@pytest.mark.parametrize(
    "kwargs", [{"position_tol_m": 0.0}, {"rotation_tol": -1.0}, {"roi_factor": 0.5}]
)
def test_bad_options_are_rejected(kwargs: dict[str, float]) -> None:
    with pytest.raises(InvalidInputError):
        SegmentationOptions(**kwargs)
