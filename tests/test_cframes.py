"""C-frames: hand-computed positions for the new-instance rules, and the demonstration's."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import assert_arrays_close

from planner.cframes import (
    RIM_SAMPLES,
    ROWS_PER_BLOCK,
    LipCandidate,
    LipRule,
    _lowest_rim_sample,
    demo_cframes,
    frame_from_x,
    frames_close,
    heading_rad,
    lip_candidates,
    passive_cframe,
    primary_cframe,
)
from planner.containers import Container
from planner.errors import InvalidInputError
from planner.se3 import pose_from_xyz_yaw

CORNER_8 = 2.0 ** (-1.0 / 8.0)  # |x/a|^8 + |y/b|^8 = 1 on the diagonal x/a = y/b


def _cframe_xy(primary: Container, passive_xy: tuple[float, float], yaw: float = 0.0) -> np.ndarray:
    T_world_primary = pose_from_xyz_yaw(0.5, 0.2, 0.0, yaw)
    offset = np.array([*passive_xy, 0.0])
    T_world_passive = pose_from_xyz_yaw(*(T_world_primary[:3, :3] @ offset + [0.5, 0.2, 0]), 0.0)
    T = primary_cframe(primary, T_world_primary, T_world_passive)
    assert T[2, 3] == pytest.approx(primary.h)
    assert_arrays_close(T[:3, 2], [0, 0, 1])  # z along the container's axis
    return T


@pytest.mark.parametrize(
    ("primary", "passive_xy", "expected_xy", "expected_x_axis"),
    [
        # circle: where the line to the passive crosses the rim
        (Container(0.04, 0.04, 2, 0.1), (0.5, 0.0), (0.04, 0.0), (1, 0)),
        (Container(0.04, 0.04, 2, 0.1), (0.0, -0.5), (0.0, -0.04), (0, -1)),
        (
            Container(0.04, 0.04, 2, 0.1),
            (0.3, 0.3),
            (0.04 / np.sqrt(2), 0.04 / np.sqrt(2)),
            (1 / np.sqrt(2), 1 / np.sqrt(2)),
        ),
        # ellipse a ≠ b: the vertex of the longer axis on the passive's side
        (Container(0.05, 0.03, 2, 0.1), (0.3, 0.5), (0.05, 0.0), (1, 0)),
        (Container(0.05, 0.03, 2, 0.1), (-0.3, 0.5), (-0.05, 0.0), (-1, 0)),
        (Container(0.03, 0.05, 2, 0.1), (0.5, -0.1), (0.0, -0.05), (0, -1)),
        # n = 0.5 (star): nearest vertex
        (Container(0.04, 0.04, 0.5, 0.1), (0.5, 0.1), (0.04, 0.0), (1, 0)),
        (Container(0.04, 0.04, 0.5, 0.1), (-0.1, -0.5), (0.0, -0.04), (0, -1)),
        # n = 8 (box-like): the corner towards the nearest of (±a, ±b)
        (
            Container(0.04, 0.04, 8, 0.1),
            (0.5, 0.45),
            (0.04 * CORNER_8, 0.04 * CORNER_8),
            (1 / np.sqrt(2), 1 / np.sqrt(2)),
        ),
        (
            Container(0.04, 0.04, 8, 0.1),
            (-0.5, -0.4),
            (-0.04 * CORNER_8, -0.04 * CORNER_8),
            (-1 / np.sqrt(2), -1 / np.sqrt(2)),
        ),
    ],
)
def test_new_primary_cframe_hand_computed(
    primary: Container,
    passive_xy: tuple[float, float],
    expected_xy: tuple[float, float],
    expected_x_axis: tuple[float, float],
) -> None:
    T = _cframe_xy(primary, passive_xy)
    assert_arrays_close(T[:2, 3], expected_xy, atol=1e-9)
    assert_arrays_close(T[:2, 0], expected_x_axis, atol=1e-6)


def test_primary_cframe_turns_with_the_primary() -> None:
    # The rule works in the primary's own frame: a primary turned by 90° picks the same
    # world-side rim point, which in its own frame is the y vertex.
    primary = Container(0.04, 0.04, 2, 0.1)
    T = _cframe_xy(primary, (0.5, 0.0), yaw=np.pi / 2)
    assert_arrays_close(T[:2, 3], (0.04, 0.0), atol=1e-9)


def test_passive_cframe_is_the_opening_centre_facing_the_primary() -> None:
    passive = Container(0.08, 0.06, 4, 0.05)
    T_world_passive = pose_from_xyz_yaw(0.9, 0.1, -0.0645, 0.4)
    cr_world = np.array([0.9, 0.5, 0.2])  # primary's C-frame straight +y of the passive
    T = passive_cframe(passive, T_world_passive, cr_world)
    assert_arrays_close(T[:3, 3], [0, 0, 0.05])
    world_x = T_world_passive[:3, :3] @ T[:3, 0]
    assert_arrays_close(world_x, [0, 1, 0], atol=1e-12)


def test_demo_cframes_find_the_lowest_rim_point() -> None:
    primary = Container(0.03, 0.03, 2, 0.1)
    passive = Container(0.08, 0.08, 2, 0.05)
    T_world_passive = pose_from_xyz_yaw(1.0, 0.0, 0.0, 0.0)
    # Primary upright at (1, 0.3), then tilted by 100° about world x so that its rim
    # point at -y goes lowest, placed over the passive.
    upright = pose_from_xyz_yaw(1.0, 0.3, 0.2, 0.0)
    c, s = np.cos(np.radians(100)), np.sin(np.radians(100))
    tilted = np.eye(4)
    tilted[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    tilted[:3, 3] = (1.0, 0.12, 0.15)
    frames = demo_cframes(np.array([upright, tilted]), primary, passive, T_world_passive)
    assert frames.lowest_row == 1
    # the lowest rim point of the tilted can is the one at -y in its own frame
    assert_arrays_close(frames.T_primary_cframe[:3, 3], [0, -0.03, 0.1], atol=1e-4)
    assert_arrays_close(frames.T_primary_cframe[:3, 0], [0, -1, 0], atol=1e-3)
    lip = tilted[:3, :3] @ np.array([0, -0.03, 0.1]) + tilted[:3, 3]
    assert_arrays_close(frames.lip_world, lip, atol=1e-4)
    # Cs^d: the lip dropped onto the opening plane, x towards the initial Cr^d (+y)
    assert_arrays_close(frames.T_passive_cframe[:3, 3], [0, lip[1], 0.05], atol=1e-4)
    assert_arrays_close(frames.T_passive_cframe[:3, 0], [0, 1, 0], atol=1e-6)


# ---------------------------------------------------------------- lip candidates (LipRule)


def _headings(candidates: list[LipCandidate]) -> list[float]:
    return [round(np.degrees(heading_rad(c.T_primary_cframe)), 6) for c in candidates]


def test_circle_demonstration_rule_keeps_the_demonstrated_heading_then_mirrors_it() -> None:
    can = Container(0.035, 0.035, 2, 0.12)
    demo_heading = np.radians(78.0)
    lips = lip_candidates(can, demo_heading, np.array([0.3, -0.4]), LipRule.DEMONSTRATION)
    # the demonstrated side, the other side, then the paper's point towards the passive
    assert _headings(lips) == pytest.approx([78.0, -78.0, np.degrees(np.arctan2(-0.4, 0.3))])
    assert [c.turn_deg for c in lips[:2]] == pytest.approx([0.0, -156.0])
    first = lips[0].T_primary_cframe
    assert_arrays_close(
        first[:2, 3], 0.035 * np.array([np.cos(demo_heading), np.sin(demo_heading)])
    )
    assert first[2, 3] == pytest.approx(can.h)
    assert lips[0].label == "demonstration side"


@pytest.mark.parametrize(
    ("primary", "expected_headings"),
    [
        # squircle: the four corners; ellipse: the longer axis' vertices; star a = b: 4 vertices
        (Container(0.04, 0.04, 6, 0.1), 4),
        (Container(0.05, 0.03, 2, 0.1), 2),
        (Container(0.03, 0.05, 2, 0.1), 2),
        (Container(0.04, 0.04, 0.7, 0.1), 4),
        (Container(0.03, 0.05, 0.7, 0.1), 2),
    ],
)
def test_discrete_candidates_are_the_papers_and_ordered_by_the_grasp_turn(
    primary: Container, expected_headings: int
) -> None:
    demo_heading = np.radians(-80.0)
    lips = lip_candidates(
        primary, demo_heading, np.array([0.4, 0.1]), LipRule.DEMONSTRATION, beyond_paper=False
    )
    assert len(lips) == expected_headings
    turns = [abs(c.turn_deg) for c in lips]
    assert turns == sorted(turns)
    for c in lips:  # each turn is the heading difference, wrapped to (−180, 180]
        diff = np.degrees(heading_rad(c.T_primary_cframe)) + 80.0
        assert c.turn_deg == pytest.approx((diff + 180.0) % 360.0 - 180.0)
        # and each candidate is a point of the rim with x along the outward normal
        xy = c.T_primary_cframe[:2, 3]
        level = abs(xy[0] / primary.a) ** primary.n + abs(xy[1] / primary.b) ** primary.n
        assert level == pytest.approx(1.0)
    # the paper's own choice is among them
    paper = primary.corner_point(np.array([0.4, 0.1]))
    assert any(np.allclose(c.T_primary_cframe[:2, 3], paper.point) for c in lips)


def test_longer_axis_vertices_of_an_ellipse_face_the_demonstrated_side() -> None:
    # b > a: the vertices lie on ±y, a quarter turn from the fingers, like a sideways pour
    lips = lip_candidates(
        Container(0.03, 0.05, 2, 0.1), np.radians(70.0), np.array([0.5, -0.2]), beyond_paper=False
    )
    assert _headings(lips) == pytest.approx([90.0, -90.0])


def test_beyond_the_paper_the_shorter_axis_vertices_follow_the_rules_pick() -> None:
    """a > b: the paper's lips (±x) are a quarter turn from a sideways pour's lip (+80°); the
    search then offers the shorter axis' +y vertex (10° away) before the other ±x vertex."""
    ellipse = Container(0.05, 0.03, 2, 0.1)
    lips = lip_candidates(ellipse, np.radians(80.0), np.array([0.5, -0.2]))
    assert [c.label for c in lips] == [
        "vertex +x",
        "vertex +y (shorter axis)",
        "vertex −x",
        "vertex −y (shorter axis)",
    ]
    assert [c.turn_deg for c in lips] == pytest.approx([-80.0, 10.0, 100.0, -170.0])
    assert_arrays_close(lips[1].T_primary_cframe[:3, 3], [0.0, 0.03, 0.1])
    # squircles and circles get no extra lips; the paper's rule still comes first
    assert len(lip_candidates(Container(0.05, 0.03, 6, 0.1), 1.4, np.array([0.5, 0.0]))) == 4
    paper = lip_candidates(ellipse, np.radians(80.0), np.array([-0.5, 0.2]), LipRule.PAPER)
    assert paper[0].label == "towards the passive (paper)"
    assert_arrays_close(paper[0].T_primary_cframe[:2, 3], [-0.05, 0.0])


def test_paper_rule_puts_the_papers_lip_first_whatever_the_demonstration_did() -> None:
    can = Container(0.035, 0.035, 2, 0.12)
    towards = np.array([0.5, 0.0])
    lips = lip_candidates(can, np.radians(85.0), towards, LipRule.PAPER)
    assert_arrays_close(lips[0].T_primary_cframe[:2, 3], [0.035, 0.0])
    assert lips[0].turn_deg == pytest.approx(-85.0)
    box = Container(0.04, 0.06, 8, 0.15)
    lips = lip_candidates(box, np.radians(85.0), np.array([-0.2, -0.5]), LipRule.PAPER)
    paper = box.corner_point(np.array([-0.2, -0.5]))
    assert_arrays_close(lips[0].T_primary_cframe[:2, 3], paper.point)
    assert len(lips) == 4  # the paper's corner is not repeated


def test_paper_rule_frame_equals_primary_cframe() -> None:
    """The paper rule's first candidate is exactly what ``primary_cframe`` gave before."""
    box = Container(0.045, 0.03, 5, 0.14)
    T_world_primary = pose_from_xyz_yaw(0.5, 0.2, 0.1, 0.4)
    T_world_passive = pose_from_xyz_yaw(0.9, -0.1, -0.06, 0.0)
    expected = primary_cframe(box, T_world_primary, T_world_passive)
    towards = (np.linalg.inv(T_world_primary) @ T_world_passive[:, 3])[:2]
    first = lip_candidates(box, 0.3, towards, LipRule.PAPER)[0]
    assert_arrays_close(first.T_primary_cframe, expected)


def test_lowest_lip_search_in_blocks_matches_the_whole_grid() -> None:
    # Paths longer than one block, with ties (repeated poses) across block boundaries: the
    # blocked search picks what argmin over the whole (M, S) grid picks.
    rng = np.random.default_rng(7)
    primary = Container(0.05, 0.03, 4, 0.1)
    s = np.linspace(-np.pi, np.pi, RIM_SAMPLES, endpoint=False)
    rim_local = np.c_[np.asarray(primary.rim_point(s)), np.full(len(s), primary.h)]
    for m in (1, ROWS_PER_BLOCK, 3 * ROWS_PER_BLOCK + 17):
        poses = [
            pose_from_xyz_yaw(*rng.uniform(-0.2, 0.2, 3), rng.uniform(-3, 3)) for _ in range(m)
        ]
        for T in poses:  # tilt each pose a little about x so the rim's heights differ
            c, sn = np.cos(rng.uniform(-0.5, 0.5)), np.sin(rng.uniform(-0.5, 0.5))
            T[:3, :3] = T[:3, :3] @ np.array([[1, 0, 0], [0, c, -sn], [0, sn, c]])
        path = np.array(poses + poses)  # every pose twice: the first copy must win
        z = np.einsum("mj,sj->ms", path[:, 2, :3], rim_local) + path[:, 2, 3:4]
        expected = tuple(int(v) for v in np.unravel_index(int(np.argmin(z)), z.shape))
        assert _lowest_rim_sample(path, rim_local) == expected
        assert expected[0] < m


def test_frame_from_x_is_the_cross_product_frame_to_the_bit() -> None:
    # frame_from_x writes y = z × x term by term; it must equal np.cross's frame exactly
    # (signed zeros included), since plans are compared to the bit.
    rng = np.random.default_rng(5)
    directions = [
        *rng.normal(size=(500, 3)),
        np.array([-0.0, 1.0, 0.0]),
        np.array([1.0, -0.0, 2.0]),
    ]
    for x_dir in directions:
        origin = rng.normal(size=3)
        x = np.array([x_dir[0], x_dir[1], 0.0]) / np.linalg.norm(x_dir[:2])
        expected = np.eye(4)
        expected[:3, 0], expected[:3, 1] = x, np.cross([0.0, 0.0, 1.0], x)
        expected[:3, 3] = origin
        assert frame_from_x(origin, x_dir).tobytes() == expected.tobytes()


def test_frames_close_is_allclose_for_every_pair() -> None:
    rng = np.random.default_rng(6)
    base = np.stack([frame_from_x(rng.normal(size=3), rng.normal(size=3)) for _ in range(6)])
    frames = np.concatenate([base, base + rng.choice([0.0, 1e-10, 1e-6], size=base.shape)])
    close = frames_close(frames, atol=1e-9)
    for i, A in enumerate(frames):
        for j, B in enumerate(frames):
            assert close[i, j] == np.allclose(A, B, atol=1e-9)


def test_lip_candidates_share_read_only_frames_across_calls() -> None:
    box = Container(0.04, 0.03, 8.0, 0.1)
    first = lip_candidates(box, 0.3, np.array([0.2, 0.0]))
    again = lip_candidates(box, 0.3, np.array([-0.2, 0.1]))
    shared = [c for c in first if any(c is d for d in again)]
    assert shared, "the lips that do not depend on the passive are built once"
    for c in shared:
        assert not c.T_primary_cframe.flags.writeable


def test_paper_lip_is_corner_points_for_any_passive_position() -> None:
    # The ordered lips are built once per paper's choice: that choice must be the one
    # corner_point makes from the passive's position, to the bit, whatever the rim.
    rng = np.random.default_rng(8)
    for n in (0.5, 1.0, 2.0, 2.5, 8.0):
        primary = Container(float(rng.uniform(0.02, 0.05)), float(rng.uniform(0.02, 0.05)), n, 0.1)
        for towards in rng.normal(0.0, 0.3, (40, 2)):
            first = lip_candidates(primary, 0.3, towards, LipRule.PAPER)[0]
            paper = primary.corner_point(towards)
            assert (
                first.T_primary_cframe.tobytes()
                == (
                    frame_from_x(np.array([*paper.point, primary.h]), np.r_[paper.normal, 0.0])
                ).tobytes()
            )
    with pytest.raises(InvalidInputError):
        lip_candidates(Container(0.04, 0.03, 8.0, 0.1), 0.3, np.array([np.nan, 0.0]))
