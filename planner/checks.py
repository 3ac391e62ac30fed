"""Verdicts on a planned path: collisions, pouring in, and tilt while outside the rim.

REFERENCE §1 "Task completion", "Quality metric" and "Collision".
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from planner.collision import PairChecker, segment_turns_and_shifts, swept_samples
from planner.containers import Container
from planner.defaults import CONTENTS_FRACTION, LEVEL_TOLERANCE_DEG, TILT_THRESHOLD_DEG
from planner.errors import InvalidInputError
from planner.robot import TABLE_Z_M
from planner.se3 import axis_tilt_rad, invert

__all__ = [
    "POUR_NEAR_MARGIN_M",
    "ApproachFigures",
    "CheckOptions",
    "PathChecks",
    "SweptHits",
    "approach_clearance",
    "approach_figures",
    "approach_summary",
    "check_path",
    "lowest_point_z",
    "pour_rows",
    "swept_hits",
]


# A tilted primary counts as pouring "near" the passive while its rim centre is within the
# passive's half-width + the primary's width + this margin of the passive's axis [m].
POUR_NEAR_MARGIN_M = 0.05


@dataclass(frozen=True)
class CheckOptions:
    """Attributes:
    tilt_threshold_deg: Tilt of the primary's axis from vertical at which contents pour [deg].
    max_point_step_m: Collision checks are sub-sampled so that no point of the primary
        moves more than this between two checks [m].
    table_z_m: Height of the table surface [m].
    level_tolerance_deg: Scoops: largest tilt of the tool's bowl from vertical that counts
        as carried level [deg].
    contents_fraction: Scoops: the passive's contents fill its cavity to this fraction of
        its depth; the tip must reach below their surface.
    list_hits: List every step that hits the passive and the table (``False``: each
        swept check stops at its first hit, so ``colliding_steps`` and ``table_steps``
        hold at most that step; the verdicts are the same. The candidate search checks
        its candidates so and lists the hits of the plan it returns).
    """

    tilt_threshold_deg: float = TILT_THRESHOLD_DEG
    max_point_step_m: float = 0.005
    table_z_m: float = TABLE_Z_M
    level_tolerance_deg: float = LEVEL_TOLERANCE_DEG
    contents_fraction: float = CONTENTS_FRACTION
    list_hits: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.level_tolerance_deg) and 0.0 < self.level_tolerance_deg < 90.0):
            raise InvalidInputError(
                f"level_tolerance_deg must be in (0, 90), got {self.level_tolerance_deg!r}"
            )
        if not (math.isfinite(self.contents_fraction) and 0.0 < self.contents_fraction <= 1.0):
            raise InvalidInputError(
                f"contents_fraction must be in (0, 1], got {self.contents_fraction!r}"
            )


@dataclass(frozen=True)
class PathChecks:
    """Per-step geometry and the verdicts derived from it.

    Attributes:
        tilt_deg: Angle of the primary's axis from world +Z at each path step (M,) [deg].
        cframe_xy_passive: Primary C-frame origin projected on the passive's rim plane, in
            the passive's frame (M, 2) [m].
        inside_rim: Whether that projection is inside the opening (M,).
        colliding_steps: Path steps at or after which the primary hits the passive (sorted).
        table_steps: Path steps at which the primary hits the table.
        pour_start_index: First step tilted past the threshold (``i0``), or ``None``.
        pours_in: Tilted past the threshold at least once, and inside the rim at every step
            from ``i0`` on at which it is tilted past the threshold.
        max_tilt_outside_deg: Largest tilt while the C-frame is outside the rim [deg]
            (0 when it never is).
        collision_checks: Sub-sampled poses checked (those of the path's segments near the
            passive or the table, :func:`swept_hits`); most never reach FCL.
    """

    tilt_deg: np.ndarray
    cframe_xy_passive: np.ndarray
    inside_rim: np.ndarray
    colliding_steps: tuple[int, ...]
    table_steps: tuple[int, ...]
    pour_start_index: int | None
    pours_in: bool
    max_tilt_outside_deg: float
    collision_checks: int

    @property
    def collision_free(self) -> bool:
        return not self.colliding_steps

    @property
    def table_collision_free(self) -> bool:
        return not self.table_steps


def check_path(
    T_world_primary: np.ndarray,
    T_primary_cframe: np.ndarray,
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
    options: CheckOptions | None = None,
    checker: PairChecker | None = None,
) -> PathChecks:
    """Evaluate the primary's base poses along a path (M, 4, 4) against the passive."""
    opt = options or CheckOptions()
    tilt = np.degrees(axis_tilt_rad(T_world_primary))
    cr_world = T_world_primary @ T_primary_cframe[:, 3]
    cr_passive = np.einsum("ij,mj->mi", invert(T_world_passive), cr_world)
    xy = cr_passive[:, :2]
    inside = np.asarray(passive.inside_opening(xy), dtype=bool)
    tilted = tilt >= opt.tilt_threshold_deg
    i0 = int(np.argmax(tilted)) if tilted.any() else None
    pours_in = i0 is not None and bool(np.all(inside[i0:][tilted[i0:]]))
    outside = ~inside
    max_tilt_outside = float(tilt[outside].max()) if outside.any() else 0.0

    pair = checker or PairChecker(primary, passive, T_world_passive)
    swept = swept_hits(T_world_primary, pair, None, opt)
    return PathChecks(
        tilt_deg=tilt,
        cframe_xy_passive=xy,
        inside_rim=inside,
        colliding_steps=swept.colliding_steps,
        table_steps=swept.table_steps,
        pour_start_index=i0,
        pours_in=pours_in,
        max_tilt_outside_deg=max_tilt_outside,
        collision_checks=swept.checks,
    )


class SweptHits(NamedTuple):
    """Where a held body sweeping along a path hits the passive and the table.

    Attributes:
        colliding_steps: Path steps at which it hits the passive (sorted).
        table_steps: Path steps at which it hits the table (sorted).
        checks: Poses given to FCL.
    """

    colliding_steps: tuple[int, ...]
    table_steps: tuple[int, ...]
    checks: int


def swept_hits(
    T_world_held: np.ndarray, pair: PairChecker, radius_m: float | None, options: CheckOptions
) -> SweptHits:
    """Collisions of the held body along a path (M, 4, 4) of its frame, sub-sampled so that
    no point within ``radius_m`` of that frame moves more than ``options.max_point_step_m``
    between two checks, mapped back to path steps (:func:`_flagged_steps`). ``None``: the held
    body's ``bounding_radius_m``, asked only when some segment is sub-sampled (a container's
    needs its rim radius).

    Only the segments near the passive or the table are sub-sampled
    (:meth:`~planner.collision.PairChecker.unsure_segments`): the others' samples would all be
    cleared by the prefilters, so the hits are the same; ``checks`` counts the samples made.
    Without ``options.list_hits`` only the first hit on the passive and on the table is
    found (one FCL call per sample up to it, none after).
    """
    # The turn and shift of each segment, made once for both (the same arrays, so the same
    # samples as each would make).
    turns = segment_turns_and_shifts(T_world_held)
    keep = pair.unsure_segments(T_world_held, table_z=options.table_z_m, turns=turns)
    if not keep.any():
        return SweptHits((), (), 0)
    radius = pair.primary.container.bounding_radius_m if radius_m is None else radius_m
    dense, step_of = swept_samples(
        T_world_held,
        max_point_step_m=options.max_point_step_m,
        radius_m=radius,
        keep=keep,
        turns=turns,
    )
    # Only which steps are hit is kept: once a step is hit, its other samples are not asked.
    steps = _flagged_steps(step_of, len(T_world_held))
    # One group for every sample: the first hit decides, the others are not asked.
    groups = steps if options.list_hits else np.zeros(len(steps), dtype=np.intp)
    hits = np.asarray(pair.first_hits(dense, groups=groups), dtype=bool)
    table = pair.table_hits(dense, table_z=options.table_z_m, groups=groups)
    return SweptHits(_unique_steps(steps[hits]), _unique_steps(steps[table]), len(dense))


def _unique_steps(steps: np.ndarray) -> tuple[int, ...]:
    return tuple(np.unique(steps).tolist())


def _flagged_steps(step_of: np.ndarray, count: int) -> np.ndarray:
    """The path step a hit on each sample flags (K,): a hit at a path point flags that
    step; a hit on the motion from step i towards step i + 1 flags step i + 1, the step the
    motion is heading to."""
    step_of = np.asarray(step_of)
    # the first sample of a segment is its point
    at_point = np.concatenate(([True], step_of[1:] != step_of[:-1]))
    return np.where(at_point, step_of, np.minimum(step_of + 1, count - 1))


def pour_rows(
    T_world_primary: np.ndarray,
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
    tilt_threshold_deg: float,
) -> np.ndarray:
    """Steps of a path (M, 4, 4) at which the primary pours near the passive (M,) bool.

    Pouring: the primary's axis is tilted past ``tilt_threshold_deg`` from vertical. Near:
    the centre of its rim is within ``max(a, b)`` of the passive + ``2 max(a, b)`` of the
    primary + :data:`POUR_NEAR_MARGIN_M` of the passive's axis, horizontally, and below
    the passive's rim + the primary's height + that margin. This does not depend on which
    rim point is the lip, so it can be computed before the C-frames are known.
    """
    T = np.asarray(T_world_primary, dtype=float)
    tilted = np.degrees(axis_tilt_rad(T)) >= tilt_threshold_deg
    rim_centre = T[:, :3, :3] @ np.array([0.0, 0.0, primary.h]) + T[:, :3, 3]
    local = (rim_centre - T_world_passive[:3, 3]) @ T_world_passive[:3, :3]
    reach = max(passive.a, passive.b) + 2.0 * max(primary.a, primary.b) + POUR_NEAR_MARGIN_M
    near = np.hypot(local[:, 0], local[:, 1]) <= reach
    low = local[:, 2] <= passive.h + primary.h + POUR_NEAR_MARGIN_M
    return np.asarray(tilted & near & low)


def lowest_point_z(
    container: Container, T_world_container: np.ndarray, count: int = 256
) -> np.ndarray:
    """Height of the container's lowest point at each pose (N, 4, 4) → (N,) [m].

    The container is a prism: its lowest point is on the outline of its base or of its rim
    (:meth:`Container.outline_points`, ``count`` points each).
    """
    points = _outline_points(container, count)
    T = np.asarray(T_world_container, dtype=float).reshape(-1, 4, 4)
    z = np.einsum("nj,pj->np", T[:, 2, :3], points) + T[:, 2, 3:4]
    return np.asarray(np.min(z, axis=1))


@functools.lru_cache(maxsize=256)
def _outline_points(container: Container, count: int) -> np.ndarray:
    """:meth:`Container.outline_points`, built once per container (read-only, shared): the
    checks and the candidate search ask for the same outlines at every plan."""
    points = container.outline_points(count)
    points.flags.writeable = False
    return points


def approach_clearance(
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
    T_gripper_primary: np.ndarray,
    options: CheckOptions | None = None,
) -> Callable[[np.ndarray], str | None]:
    """A check of a re-routed approach for :func:`planner.motion.plan_through_poses`.

    The returned callable takes the approach's tool poses (N, 4, 4) and says why it is
    unacceptable — the gripper or the held primary below the table top, or the primary
    touching the passive anywhere along it (swept as in :func:`check_path`) — or ``None``.
    """
    opt = options or CheckOptions()
    pairs: list[PairChecker] = []  # built on first use: most plans are never re-routed

    def check(T_world_gripper: np.ndarray) -> str | None:
        if float(np.min(T_world_gripper[:, 2, 3])) < opt.table_z_m:
            return "the gripper goes below the table top"
        T_world_primary = T_world_gripper @ T_gripper_primary
        if float(np.min(lowest_point_z(primary, T_world_primary))) < opt.table_z_m:
            return "the held container goes below the table top"
        if not pairs:
            pairs.append(PairChecker(primary, passive, T_world_passive))
        pair = pairs[0]
        # Only the segments near the passive or the table are sampled, as in swept_hits: the
        # others' samples would all be cleared by the prefilters.
        keep = pair.unsure_segments(T_world_primary, table_z=opt.table_z_m)
        if not keep.any():
            return None
        dense, _ = swept_samples(
            T_world_primary,
            max_point_step_m=opt.max_point_step_m,
            radius_m=primary.bounding_radius_m,
            keep=keep,
        )
        one = np.zeros(len(dense), dtype=np.intp)  # any hit decides: stop at the first
        if pair.table_hits(dense, table_z=opt.table_z_m, groups=one).any():
            return "the held container goes into the table"
        if np.any(pair.first_hits(dense, groups=one)):
            return "the held container runs into the passive"
        return None

    return check


@dataclass(frozen=True)
class ApproachFigures:
    """Measurements of an approach (for benches and tests).

    Attributes:
        length_m: Tool path length [m].
        bound_m: Longest tool path allowed (the detour bound) [m].
        table_clearance_m: Lowest point of the held container above the table top [m]
            (negative: below it).
        touches_passive: The held container touches the passive somewhere along it (swept).
    """

    length_m: float
    bound_m: float
    table_clearance_m: float
    touches_passive: bool

    @property
    def within_bound(self) -> bool:
        return self.length_m <= self.bound_m


def approach_figures(
    T_world_gripper: np.ndarray,
    bound_m: float,
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
    T_gripper_primary: np.ndarray,
    options: CheckOptions | None = None,
) -> ApproachFigures:
    """:class:`ApproachFigures` of the tool poses (N, 4, 4) of an approach."""
    opt = options or CheckOptions()
    P = np.asarray(T_world_gripper, dtype=float)[:, :3, 3]
    T_world_primary = T_world_gripper @ T_gripper_primary
    pair = PairChecker(primary, passive, T_world_passive)
    dense, _ = swept_samples(
        T_world_primary, max_point_step_m=opt.max_point_step_m, radius_m=primary.bounding_radius_m
    )
    return ApproachFigures(
        length_m=float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))),
        bound_m=float(bound_m),
        table_clearance_m=float(np.min(lowest_point_z(primary, T_world_primary))) - opt.table_z_m,
        touches_passive=bool(np.any(pair.first_hits(dense, groups=np.zeros(len(dense), int)))),
    )


def approach_summary(figures: list[ApproachFigures]) -> str:
    """One line on re-routed approaches against the detour bound, the table and the passive."""
    if not figures:
        return "re-routed approaches: none"
    over = sum(not f.within_bound for f in figures)
    below = sum(f.table_clearance_m < 0.0 for f in figures)
    touching = sum(f.touches_passive for f in figures)
    longest = max(f.length_m / f.bound_m for f in figures)
    lowest = min(f.table_clearance_m for f in figures)
    return (
        f"re-routed approaches: {len(figures)}; over the detour bound (2 × straight + 0.2 m): "
        f"{over} (longest {longest:.3f} × the bound); below the table top: {below} (held "
        f"container at least {100 * lowest:.1f} cm above it); touching the passive: {touching}"
    )
