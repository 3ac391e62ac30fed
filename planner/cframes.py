"""Motion-transfer frames (C-frames) on the primary's lip and the passive's opening.

REFERENCE §1 Step 3. Every C-frame has z vertical (the container's axis, containers
upright) and its x axis in the rim plane:

* demonstration primary ``Cr^d``: the rim point that reaches the lowest z along the replayed
  demonstration (the pouring lip), x along the outward rim normal, fixed to the object;
* demonstration passive ``Cs^d``: where that lowest point, dropped vertically, meets the
  plane of the passive's opening; x towards the initial position of ``Cr^d``;
* new primary ``Cr^n``: one of the geometrically valid lips of the paper (corners for n ≠ 2,
  the longer axis' vertices for ellipses, any rim point for circles), chosen by a
  :class:`LipRule`: the paper's (the candidate towards the passive, :meth:`Container.corner_point`)
  or the demonstration's (the candidate whose outward normal is turned least about the axis
  from the demonstrated lip's, so the grasp keeps its relation to the lip); x along the outward
  rim normal there;
* new passive ``Cs^n``: the centre of the opening; x towards ``Cr^n``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from planner.containers import SHAPE_RTOL, Container, RimPoint
from planner.errors import InvalidInputError
from planner.se3 import invert

__all__ = [
    "DemoCFrames",
    "LipCandidate",
    "LipRule",
    "PassiveHeading",
    "demo_cframes",
    "frame_from_x",
    "frames_close",
    "heading_rad",
    "lip_candidates",
    "passive_cframe",
    "primary_cframe",
]

RIM_SAMPLES = 720
# Path poses per block of the lowest-lip search: 256 × 720 z values = 1.5 MB at a time.
ROWS_PER_BLOCK = 256


class LipRule(StrEnum):
    """How the new primary's C-frame (its pouring lip) is chosen.

    ``paper``: the rim point the paper's rule gives from the passive's position.
    ``demonstration``: among the paper's geometrically valid lips, the one placed relative to
    the grasp like the demonstrated lip (least turn of the grasp about the container's axis).
    """

    DEMONSTRATION = "demonstration"
    PAPER = "paper"


class PassiveHeading(StrEnum):
    """Which way the new passive C-frame's x axis points (it fixes the pour's heading).

    ``towards_primary``: towards the new primary's C-frame at the start (the paper).
    ``demonstration``: the demonstrated passive C-frame's heading in the world, so the pour
    keeps the direction it had in the demonstration (the arm's reach depends on it).
    ``from_shoulder``: the demonstrated heading turned about the vertical by the change of
    the passive C-frame's bearing seen from the arm's shoulder (the ``left_s0`` axis), so the
    arm meets the pour as it did in the demonstration, as if only that joint had turned.
    """

    TOWARDS_PRIMARY = "towards_primary"
    DEMONSTRATION = "demonstration"
    FROM_SHOULDER = "from_shoulder"

    @property
    def words(self) -> str | None:
        """How a verdict names this heading when a plan used it; ``None`` for the paper's."""
        return _HEADING_WORDS[self]


_HEADING_WORDS: dict[PassiveHeading, str | None] = {
    PassiveHeading.TOWARDS_PRIMARY: None,
    PassiveHeading.DEMONSTRATION: "the demonstrated heading",
    PassiveHeading.FROM_SHOULDER: "the demonstrated heading seen from the shoulder",
}


def frame_from_x(origin: np.ndarray, x_dir: np.ndarray) -> np.ndarray:
    """Upright frame (4, 4) at ``origin`` (3,) with x along the horizontal part of ``x_dir``
    ((3,), or its horizontal part (2,))."""
    x = np.array([x_dir[0], x_dir[1], 0.0], dtype=float)
    norm = float(np.linalg.norm(x))
    if norm < 1e-12:
        raise InvalidInputError("C-frame x direction is vertical or zero; frames are undefined")
    x /= norm
    x0, x1 = float(x[0]), float(x[1])
    # y = z × x with z = (0, 0, 1), each term as np.cross computes it (products, then the
    # difference), so the frame is the same to the bit at a tenth of np.cross's cost.
    T = np.array(
        [
            [x0, 0.0 * 0.0 - 1.0 * x1, 0.0, 0.0],
            [x1, 1.0 * x0 - 0.0 * 0.0, 0.0, 0.0],
            [0.0, 0.0 * x1 - 0.0 * x0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    T[:3, 3] = origin
    return T


@dataclass(frozen=True)
class DemoCFrames:
    """C-frames found on a demonstration.

    Attributes:
        T_primary_cframe: ``Cr^d`` in the primary's base frame (4, 4).
        T_passive_cframe: ``Cs^d`` in the passive's base frame (4, 4).
        lowest_row: Row of the replayed path where the lip is lowest.
        rim_parameter: Super-ellipse parameter s of the lip.
        lip_world: World position of the lip at that row (3,) [m].
    """

    T_primary_cframe: np.ndarray
    T_passive_cframe: np.ndarray
    lowest_row: int
    rim_parameter: float
    lip_world: np.ndarray


def _rim_frame(container: Container, s: float) -> np.ndarray:
    point = np.asarray(container.rim_point(s), dtype=float)
    normal = np.asarray(container.rim_normal(s), dtype=float)
    return frame_from_x(np.array([point[0], point[1], container.h]), normal)


def _lowest_rim_sample(T_world_primary: np.ndarray, rim_local: np.ndarray) -> tuple[int, int]:
    """(path row, rim sample) of the lowest rim point over the poses (M, 4, 4); rim (S, 3).

    The grid of z (M × S) is searched in blocks of :data:`ROWS_PER_BLOCK` rows, so the memory
    is O(S · ROWS_PER_BLOCK) whatever the path length; the first lowest sample in row-major
    order wins, as ``argmin`` over the whole grid would choose.
    """
    best_z, best = math.inf, (0, 0)
    for start in range(0, len(T_world_primary), ROWS_PER_BLOCK):
        block = T_world_primary[start : start + ROWS_PER_BLOCK]
        # z of every rim sample at every pose of the block: R[2, :] · p + t_z.
        z = np.einsum("mj,sj->ms", block[:, 2, :3], rim_local) + block[:, 2, 3:4]
        i = int(np.argmin(z))
        row, k = np.unravel_index(i, z.shape)
        if z.flat[i] < best_z:
            best_z, best = float(z.flat[i]), (start + int(row), int(k))
    return best


def demo_cframes(
    T_world_primary: np.ndarray,
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
) -> DemoCFrames:
    """C-frames of a demonstration from the primary's base poses along its replay (M, 4, 4)."""
    s = np.linspace(-np.pi, np.pi, RIM_SAMPLES, endpoint=False)
    rim = np.asarray(primary.rim_point(s), dtype=float)  # (S, 2)
    rim_local = np.c_[rim, np.full(len(s), primary.h)]  # (S, 3) in the primary's base
    row, k = _lowest_rim_sample(T_world_primary, rim_local)
    T_primary_cframe = _rim_frame(primary, float(s[k]))
    lip_world = T_world_primary[row, :3, :3] @ rim_local[k] + T_world_primary[row, :3, 3]
    # Drop the lip vertically onto the passive's opening plane.
    T_passive_world = invert(T_world_passive)
    lip_in_passive = T_passive_world[:3, :3] @ lip_world + T_passive_world[:3, 3]
    origin = np.array([lip_in_passive[0], lip_in_passive[1], passive.h])
    cr_start_world = (T_world_primary[0] @ T_primary_cframe)[:3, 3]
    cr_start = T_passive_world[:3, :3] @ cr_start_world + T_passive_world[:3, 3]
    T_passive_cframe = frame_from_x(origin, cr_start - origin)
    return DemoCFrames(
        T_primary_cframe=T_primary_cframe,
        T_passive_cframe=T_passive_cframe,
        lowest_row=int(row),
        rim_parameter=float(s[k]),
        lip_world=lip_world,
    )


def primary_cframe(
    primary: Container, T_world_primary: np.ndarray, T_world_passive: np.ndarray
) -> np.ndarray:
    """``Cr^n`` in the primary's base frame, from the start pose of the primary (4, 4)."""
    passive_in_primary = invert(T_world_primary) @ T_world_passive[:, 3]
    point, normal = primary.corner_point(np.asarray(passive_in_primary[:2], dtype=float))
    return frame_from_x(np.array([point[0], point[1], primary.h]), normal)


def passive_cframe(
    passive: Container,
    T_world_passive: np.ndarray,
    cr_world: np.ndarray,
    origin_xy: np.ndarray | None = None,
) -> np.ndarray:
    """``Cs`` in the passive's base frame: at ``origin_xy`` (default the opening centre) on
    the rim plane, x towards the primary's C-frame at ``cr_world`` (3,)."""
    xy = np.zeros(2) if origin_xy is None else np.asarray(origin_xy, dtype=float)
    origin = np.array([xy[0], xy[1], passive.h])
    cr_local = invert(T_world_passive) @ np.array([cr_world[0], cr_world[1], cr_world[2], 1.0])
    return frame_from_x(origin, cr_local[:3] - origin)


@dataclass(frozen=True)
class LipCandidate:
    """A rim point that may serve as the new primary's lip.

    Attributes:
        T_primary_cframe: ``Cr^n`` in the primary's base frame (4, 4).
        label: Where it is, for people ("demonstration side", "corner (+,−)", …).
        turn_deg: Turn of the grasp about the container's axis that this lip asks for,
            relative to the demonstrated lip (signed, in (−180, 180]) [deg].
    """

    T_primary_cframe: np.ndarray
    label: str
    turn_deg: float


def heading_rad(T_primary_cframe: np.ndarray) -> float:
    """Heading of a C-frame's x axis (the lip's outward normal) about the primary's axis,
    from the base's +x (fingers → centre) [rad]."""
    return float(np.arctan2(T_primary_cframe[1, 0], T_primary_cframe[0, 0]))


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def _shorter_axis_vertices(primary: Container) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The vertices the paper leaves out of an ellipse's (or n < 2 rim's) lips when a ≠ b."""
    if primary.n > 2.0 + SHAPE_RTOL * 2.0 or abs(primary.a - primary.b) <= SHAPE_RTOL * max(
        primary.a, primary.b
    ):
        return []
    if primary.a > primary.b:
        return [
            ("vertex +y (shorter axis)", np.array([0.0, primary.b]), np.array([0.0, 1.0])),
            ("vertex −y (shorter axis)", np.array([0.0, -primary.b]), np.array([0.0, -1.0])),
        ]
    return [
        ("vertex +x (shorter axis)", np.array([primary.a, 0.0]), np.array([1.0, 0.0])),
        ("vertex −x (shorter axis)", np.array([-primary.a, 0.0]), np.array([-1.0, 0.0])),
    ]


def lip_candidates(
    primary: Container,
    demo_heading: float,
    passive_in_primary_xy: np.ndarray,
    rule: LipRule = LipRule.DEMONSTRATION,
    beyond_paper: bool = True,
) -> list[LipCandidate]:
    """Lips of a new primary in the order they should be tried.

    Args:
        primary: The new primary container.
        demo_heading: Heading of the demonstrated lip's normal in the demonstration
            primary's base frame (:func:`heading_rad`) [rad].
        passive_in_primary_xy: The passive's base position in the new primary's base frame at
            the start (2,) [m], for the paper's rule.
        rule: Which lip comes first. ``paper``: the paper's rule, then the rest; the
            ``demonstration`` rule orders by the grasp turn each lip asks for.
        beyond_paper: Also offer, after the rule's pick, the shorter axis' vertices of an
            ellipse or an n < 2 rim with a ≠ b. The paper's lips there lie on the longer axis;
            when the demonstration poured a quarter turn from the fingers, both are a quarter
            turn from its lip, and carrying the pour over turns the grasp into the wrist's
            limits (half the such transfers of a sideways pour miss the goal).

    Returns:
        The candidates, first the one the rule picks, then the others by the grasp turn; for
        a circular rim: the demonstrated heading, its mirror about the fingers' axis (the
        other side) and the paper's lip.
    """
    rule = LipRule(rule)
    demo_heading, beyond_paper = float(demo_heading), bool(beyond_paper)
    if _is_circle(primary):
        paper = primary.corner_point(np.asarray(passive_in_primary_xy, dtype=float))
        return list(_ordered_lips(primary, demo_heading, paper, rule, beyond_paper))
    # Elsewhere the paper's lip is one of a finite set: the order, built once per choice.
    k = _paper_lip_index(primary, passive_in_primary_xy)
    return list(_ordered_lips_of_choice(primary, demo_heading, k, rule, beyond_paper))


def _is_circle(primary: Container) -> bool:
    round_exponent = abs(primary.n - 2.0) <= SHAPE_RTOL * 2.0
    return round_exponent and abs(primary.a - primary.b) <= SHAPE_RTOL * max(primary.a, primary.b)


@functools.lru_cache(maxsize=1024)
def _paper_lips(primary: Container) -> tuple[tuple[str, RimPoint], ...]:
    """:meth:`Container.paper_lips` of a rim that is not a circle, built once (read-only)."""
    lips = tuple(primary.paper_lips())
    for _, lip in lips:
        lip.point.flags.writeable = False
        lip.normal.flags.writeable = False
    return lips


@functools.lru_cache(maxsize=1024)
def _paper_points(primary: Container) -> np.ndarray:
    points = np.array([lip.point for _, lip in _paper_lips(primary)])
    points.flags.writeable = False
    return points


def _paper_lip_index(primary: Container, towards_xy: np.ndarray) -> int:
    """Which of :func:`_paper_lips` :meth:`Container.corner_point` picks for a rim that is
    not a circle (the same test, on the same points)."""
    p = np.asarray(towards_xy, dtype=float)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"towards_xy must be a finite (2,) vector, got {p!r}")
    return int(np.argmin(np.linalg.norm(_paper_points(primary) - p, axis=1)))


@functools.lru_cache(maxsize=4096)
def _ordered_lips_of_choice(
    primary: Container, demo_heading: float, k: int, rule: LipRule, beyond_paper: bool
) -> tuple[LipCandidate, ...]:
    """:func:`_ordered_lips` with the paper's lip the k-th of :func:`_paper_lips`, built once
    per container, heading, choice and rule: every plan of the same containers asks for it."""
    lip = _paper_lips(primary)[k][1]
    return _ordered_lips(primary, demo_heading, RimPoint(lip.point, lip.normal), rule, beyond_paper)


def _ordered_lips(
    primary: Container, demo_heading: float, paper: RimPoint, rule: LipRule, beyond_paper: bool
) -> tuple[LipCandidate, ...]:
    """The lips of :func:`lip_candidates` in order, the paper's lip at ``paper``."""
    circle, candidates, extras = _fixed_lips(primary, demo_heading, beyond_paper)
    paper_label = "towards the passive (paper)"
    paper_lip = _lip(paper.point, paper.normal, primary, paper_label, demo_heading)
    paper_lip.T_primary_cframe.flags.writeable = False
    if rule is LipRule.PAPER:
        ordered = [paper_lip, *sorted([*candidates, *extras], key=lambda c: abs(c.turn_deg))]
    elif circle:
        # Circle: the demonstrated heading, then the other side, then the paper's point.
        ordered = [*candidates, paper_lip]
    else:
        # The paper's lip is one of the discrete candidates: order them by the turn, the
        # rule's pick first.
        valid = sorted(candidates, key=lambda c: abs(c.turn_deg))
        ordered = [valid[0], *sorted([*valid[1:], *extras], key=lambda c: abs(c.turn_deg))]
    # Each candidate unless close to one kept before it; every pair's test in one go.
    close = frames_close(np.stack([c.T_primary_cframe for c in ordered]), atol=1e-9)
    kept: list[int] = []
    for i in range(len(ordered)):
        if not close[i, kept].any():
            kept.append(i)
    return tuple(ordered[i] for i in kept)


def frames_close(A: np.ndarray, B: np.ndarray | None = None, atol: float = 1e-8) -> np.ndarray:
    """``np.allclose(A[i], B[j], atol=atol)`` for every pair of finite frames of ``A`` (N, 4, 4)
    and ``B`` (M, 4, 4) (default ``A``) → bool (N, M): the same elementwise test
    ``|A − B| ≤ atol + 1e-5·|B|``, without its overhead."""
    B = A if B is None else B
    return np.asarray(
        (np.abs(A[:, None] - B[None]) <= atol + 1e-5 * np.abs(B[None])).all(axis=(2, 3))
    )


def _lip(
    point: np.ndarray, normal: np.ndarray, primary: Container, label: str, demo_heading: float
) -> LipCandidate:
    """The lip at rim ``point`` (2,) with outward ``normal`` (2,), its turn from the
    demonstrated heading [rad]."""
    return LipCandidate(
        frame_from_x(np.array([point[0], point[1], primary.h]), normal),
        label,
        math.degrees(_wrap(math.atan2(normal[1], normal[0]) - demo_heading)),
    )


@functools.lru_cache(maxsize=1024)
def _fixed_lips(
    primary: Container, demo_heading: float, beyond_paper: bool
) -> tuple[bool, tuple[LipCandidate, ...], tuple[LipCandidate, ...]]:
    """(circle, the geometrically valid lips, the shorter axis' vertices) of a primary: the
    candidates that do not depend on where the passive is, built once per container and
    demonstrated heading (the candidate search asks for them every plan). Their frames are
    read-only: every plan shares them."""
    circle = _is_circle(primary)
    raw: list[tuple[str, np.ndarray, np.ndarray]]
    if circle:
        raw = []
        for label, heading in (("demonstration side", demo_heading), ("other side", -demo_heading)):
            u = np.array([np.cos(heading), np.sin(heading)])
            raw.append((label, primary.a * u, u))
    else:
        raw = [(label, lip.point, lip.normal) for label, lip in _paper_lips(primary)]
    extras = _shorter_axis_vertices(primary) if beyond_paper else []
    candidates = tuple(_lip(p, n, primary, label, demo_heading) for label, p, n in raw)
    shorter = tuple(_lip(p, n, primary, label, demo_heading) for label, p, n in extras)
    for lip in (*candidates, *shorter):
        lip.T_primary_cframe.flags.writeable = False
    return circle, candidates, shorter
