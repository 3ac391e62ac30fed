"""Collision checks of the held primary against the passive container and the table (FCL).

The paper's criterion (REFERENCE §1, "Collision"): the primary, rigidly attached to the
gripper, must not intersect the passive at any path point, ``β_r(θ_i) ∩ β_s = ∅``. Both
containers are hollow open cups (:meth:`~planner.containers.Container.cup_mesh`), so a primary
dipping into the passive's opening is fine as long as it touches no wall. The held object may
also be a scooping tool (:class:`~planner.tools.Tool`: its bowl's cup and its handle), which
scoops inside the passive's cavity — free space — and must touch neither its wall nor bottom.

Poses are 4×4 ``T_world_container`` of a container's base frame (bottom centre, z along the
axis) [m]. Between path points :func:`swept_samples` adds poses along the SE(3) geodesic so that
no point of the body moves more than a set distance between two checks.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import NamedTuple

import fcl
import numpy as np

from planner.containers import Container
from planner.errors import InvalidInputError
from planner.robot import TABLE_Z_M  # table surface in base (REFERENCE §3) [m]
from planner.se3 import as_pose, exp6_batch, invert, log6
from planner.tools import Tool

__all__ = [
    "TABLE_Z_M",
    "ContainerCollider",
    "PairChecker",
    "segment_turns_and_shifts",
    "swept_samples",
]

MESH_SECTIONS = 96  # rim vertices of the collision meshes

# Table slab (x, y, thickness) [m]: centred under the robot base, far wider than its reach.
_TABLE_SLAB_M = (10.0, 10.0, 1.0)

# A primary whose lowest mesh vertex is this far above the table top is clear of it without
# an FCL call; FCL decides every pose nearer than that [m].
_TABLE_MARGIN_M = 1e-3

# A primary whose lowest mesh vertex is this far above the passive's rim plane is clear of it
# without an FCL call [m].
_ABOVE_RIM_MARGIN_M = 1e-3

# Bounding spheres are inflated by this much before they may rule out a contact [m].
_SPHERE_MARGIN_M = 1e-4

# A plane must separate the two hulls by more than this before it rules out a contact [m]
# (far beyond FCL's rounding in its triangle tests).
_SEPARATION_MARGIN_M = 1e-4

# A whole path segment is cleared (:meth:`PairChecker.unsure_segments`) only this far beyond
# the bound on its motion [m], with the rotation angle (from the trace, whose arccos loses
# ~1e-8 rad near 0) taken this much larger [rad]: rounding never clears a sample that the
# prefilters would send to FCL.
_SLACK_MARGIN_M = 1e-6
_ANGLE_MARGIN_RAD = 1e-6
# Hull points the lowest-point prefilter asks before the whole hull (one in this many), and
# how far below the limit their lowest must be to decide without the others [m]: far more
# than the rounding of one 3-term dot product (~1e-17 m), far less than any margin.
_PROBE_STRIDE = 12
_PROBE_HAIR_M = 1e-12


def _mesh_arrays(body: Container | Tool, sections: int) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(body, Tool):
        return body.mesh_arrays(sections)
    return body.cup_mesh_arrays(sections)


@functools.lru_cache(maxsize=256)
def _bvh_model(container: Container | Tool, sections: int) -> fcl.BVHModel:
    """The container's cup mesh (or a tool's mesh) as an fcl BVH, built once and shared by
    all colliders."""
    vertices, faces = _mesh_arrays(container, sections)
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(faces))
    # python-fcl reads every index through Python: from a list of ints that is ~0.4 ms less
    # per mesh than from numpy scalars (the same triangles, the same BVH).
    model.addSubModel(vertices, faces.tolist())
    model.endModel()
    return model


def _support_points(container: Container | Tool, sections: int) -> np.ndarray:
    """The outer wall's vertices of the container's cup mesh (P, 3) [m], base frame: every
    other vertex lies inside their convex hull, so the lowest point of the mesh in any pose
    is one of them. A tool gives all its vertices.

    A container's are built from its rim polygon alone, exactly as the cup mesh lays out its
    first 2·sections vertices (the bottom ring, then the top ring), so the prefilters need no
    cavity outline: most plans never ask FCL anything."""
    if isinstance(container, Tool):
        return container.mesh_arrays(sections)[0]
    ring = container.rim_polyline(sections)
    points = np.ascontiguousarray(
        np.concatenate(
            [
                np.column_stack([ring, np.zeros(len(ring))]),
                np.column_stack([ring, np.full(len(ring), container.h)]),
            ]
        ),
        dtype=float,
    )
    points.flags.writeable = False
    return points


@functools.lru_cache(maxsize=256)
def _hull_points(container: Container | Tool, sections: int) -> np.ndarray:
    """:func:`_support_points`, built once per (container, sections) and shared."""
    return _support_points(container, sections)


@functools.lru_cache(maxsize=256)
def _hull_probe_points(container: Container | Tool, sections: int) -> np.ndarray:
    """Every :data:`_PROBE_STRIDE`-th of :func:`_hull_points`, built once and shared."""
    points = np.ascontiguousarray(_hull_points(container, sections)[::_PROBE_STRIDE])
    points.flags.writeable = False
    return points


@functools.lru_cache(maxsize=256)
def _sphere(container: Container | Tool, sections: int) -> tuple[np.ndarray, float]:
    """Centre (3,) [m] in the base frame and radius [m] of a sphere holding the body's mesh,
    built once (a container's needs its rim radius, not its rim polygon)."""
    if isinstance(container, Tool):
        # A tool's sphere is centred on its axis (the bowl's) like a container's, at the
        # middle of its vertices' height, and holds every vertex.
        hull = _hull_points(container, sections)
        centre = 0.5 * (hull.min(axis=0) + hull.max(axis=0))
        sphere_centre = np.array([0.0, 0.0, centre[2]])
        radius = float(np.max(np.linalg.norm(hull - sphere_centre, axis=1)))
    else:
        sphere_centre = np.array([0.0, 0.0, 0.5 * container.h])
        radius = math.hypot(container.rim_radius_m, 0.5 * container.h)
    sphere_centre.setflags(write=False)
    return sphere_centre, radius


def _rim_radius_bounds(container: Container) -> tuple[float, float]:
    """(inner, outer) bounds of :attr:`Container.rim_radius_m` [m] without its search.

    n ≤ 2: the radius itself (max(a, b), no search). n > 2: Hölder's bound, which the rim
    reaches: with u = |x/a|, v = |y/b|, uⁿ + vⁿ = 1 and p = n / (n − 2),
    a²u² + b²v² ≤ (a^(2p) + b^(2p))^(1/p) (uⁿ + vⁿ)^(2/n); the search (its r² is unimodal
    over the quadrant's parameter, and it widens its result by 1e-9) lands within
    [1 − 1e-9, 1 + 1e-8] of it, capped by hypot(a, b) as the search is; max(a, b) below too.
    """
    a, b, n = container.a, container.b, container.n
    if n <= 2.0:
        r = container.rim_radius_m
        return r, r
    p = n / (n - 2.0)
    top = max(a, b) * ((min(a, b) / max(a, b)) ** (2.0 * p) + 1.0) ** (0.5 / p)
    return max(a, b, top * (1.0 - 1e-9)), min(math.hypot(a, b), top * (1.0 + 1e-8))


class _CheapBounds(NamedTuple):
    """Bounds of a body known without its rim polygon or rim radius search (see
    :class:`ContainerCollider`): the corners of a box holding its hull, the bounding
    sphere's centre and radius within [inner, outer], and the largest distance from the
    frame's origin of any point the prefilters look at."""

    box_points_m: np.ndarray
    sphere_centre_m: np.ndarray
    sphere_radius_bounds_m: tuple[float, float]
    body_radius_m: float


@functools.lru_cache(maxsize=256)
def _cheap_bounds(container: Container | Tool, sections: int) -> _CheapBounds:
    if isinstance(container, Tool):
        box = _hull_points(container, sections)
        centre, radius = _sphere(container, sections)
        radii = (radius, radius)
    else:
        # The rim |x/a|^n + |y/b|^n = 1 lies in [−a, a] × [−b, b] (its polygon's vertices too).
        a, b, h = container.a, container.b, container.h
        box = np.array([[x, y, z] for z in (0.0, h) for x in (-a, a) for y in (-b, b)])
        box.setflags(write=False)
        centre = np.array([0.0, 0.0, 0.5 * h])
        centre.setflags(write=False)
        inner, outer = _rim_radius_bounds(container)
        # A hair wider than the rounding of hypot, so that inner ≤ exact ≤ outer.
        radii = (
            math.hypot(inner, 0.5 * h) * (1.0 - 1e-12),
            math.hypot(outer, 0.5 * h) * (1.0 + 1e-12),
        )
    body = max(float(np.max(np.linalg.norm(box, axis=1))), float(np.linalg.norm(centre)))
    return _CheapBounds(box, centre, radii, body)


class ContainerCollider:
    """An fcl collision object for one container's cup mesh, with a settable pose.

    The BVH is cached per (container, sections) and built on the first FCL query (the cavity
    outline and the BVH are most of a new container's cost, and the sphere, rim and table
    prefilters decide most plans without FCL); every collider owns its own
    :class:`fcl.CollisionObject` (which carries the pose), so two colliders of equal
    containers never disturb each other. The prefilters ask a box holding the hull and
    bounds of the sphere first: the hull (the rim polygon) and the sphere's exact radius
    (the rim radius) are made only for the poses those cannot decide, which for a container
    never seen before (every draw of the study) is often none.

    Attributes:
        container: The container.
        sphere_centre_m: Centre of a bounding sphere in the base frame (3,) [m].
        box_points_m: Corners of a box in the base frame holding the hull (8, 3) [m] (a
            tool's: its hull).
        sphere_radius_bounds_m: (inner, outer) bounds of :attr:`sphere_radius_m` [m].
        body_radius_m: Largest distance of a box corner or of the sphere centre from the
            base frame's origin [m]: no point of the hull is farther.
    """

    def __init__(self, container: Container | Tool, sections: int = MESH_SECTIONS) -> None:
        self.container = container
        self._sections = sections
        cheap = _cheap_bounds(container, sections)
        self.box_points_m = cheap.box_points_m
        self.sphere_centre_m = cheap.sphere_centre_m
        self.sphere_radius_bounds_m = cheap.sphere_radius_bounds_m
        self.body_radius_m = cheap.body_radius_m
        self._object: fcl.CollisionObject | None = None
        self._pending_pose: np.ndarray | None = None  # set before the object existed

    @property
    def hull_points_m(self) -> np.ndarray:
        """Outer-wall vertices of the mesh in the base frame (P, 3) [m], made on first use;
        the mesh's extreme point along any direction is one of them."""
        return _hull_points(self.container, self._sections)

    @property
    def hull_probe_points_m(self) -> np.ndarray:
        """Every :data:`_PROBE_STRIDE`-th of :attr:`hull_points_m` (P', 3) [m]: a few points of
        the hull whose lowest bounds the hull's lowest from above."""
        return _hull_probe_points(self.container, self._sections)

    @property
    def sphere_radius_m(self) -> float:
        """Radius of a sphere about :attr:`sphere_centre_m` holding the mesh [m], made on
        first use."""
        return _sphere(self.container, self._sections)[1]

    @property
    def geometry(self) -> fcl.BVHModel:
        """The shared fcl BVH of its cup mesh (base frame), built on first use."""
        return _bvh_model(self.container, self._sections)

    @property
    def object(self) -> fcl.CollisionObject:
        """The fcl collision object placed in the world (made on first use, at the last pose
        given to :meth:`set_pose`)."""
        if self._object is None:
            self._object = fcl.CollisionObject(self.geometry, fcl.Transform())
            if self._pending_pose is not None:
                self._object.setTransform(_transform(self._pending_pose))
                self._pending_pose = None
        return self._object

    def set_pose(self, T_world_container: np.ndarray) -> None:
        """Place the container; ``T_world_container`` (4, 4), not re-validated (hot path)."""
        if self._object is None:
            self._pending_pose = np.array(T_world_container, dtype=float)
        else:
            self._object.setTransform(_transform(T_world_container))

    def sphere_centres_world(self, T_world_container: np.ndarray) -> np.ndarray:
        """World position(s) of the bounding-sphere centre for pose(s) (..., 4, 4) → (..., 3)."""
        T = np.asarray(T_world_container)
        return T[..., :3, 2] * self.sphere_centre_m[2] + T[..., :3, 3]


def _transform(T: np.ndarray) -> fcl.Transform:
    return fcl.Transform(T[:3, :3], T[:3, 3])


class PairChecker:
    """Collision checks of a held primary against a fixed passive container and the table.

    Args:
        primary: The held container (or a scooping tool).
        passive: The receiving container.
        T_world_passive: Pose of the passive's base frame (4, 4) [m].
        sections: Rim vertices of both collision meshes.
    """

    def __init__(
        self,
        primary: Container | Tool,
        passive: Container,
        T_world_passive: np.ndarray,
        sections: int = MESH_SECTIONS,
    ) -> None:
        self.T_world_passive = as_pose(T_world_passive, "T_world_passive")
        self.primary = ContainerCollider(primary, sections)
        self.passive = ContainerCollider(passive, sections)
        self.passive.set_pose(self.T_world_passive)
        self._passive_h = passive.h
        self._passive_centre = self.passive.sphere_centres_world(self.T_world_passive)
        # Bounds of the spheres' reach first; the exact one (:attr:`_reach_m`) when they
        # cannot decide.
        (p_in, p_out), (s_in, s_out) = (
            self.primary.sphere_radius_bounds_m,
            self.passive.sphere_radius_bounds_m,
        )
        self._reach_bounds_m = (p_in + s_in + _SPHERE_MARGIN_M, p_out + s_out + _SPHERE_MARGIN_M)
        # One contact is enough to decide; no contact points needed.
        self._request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
        self._distance_request = fcl.DistanceRequest()
        self._tables: dict[float, fcl.CollisionObject] = {}

    # ------------------------------------------------------------------ primary vs passive

    def collides(self, T_world_primary: np.ndarray) -> bool:
        """Whether the primary at ``T_world_primary`` (4, 4) intersects the passive."""
        T = _pose(T_world_primary, "T_world_primary")
        if self._spheres_apart(T):
            return False
        return self._fcl_collides(T)

    def first_hits(
        self, T_world_primary_seq: np.ndarray, groups: np.ndarray | None = None
    ) -> np.ndarray:
        """Per-pose collision flags for poses (M, 4, 4) → bool (M,).

        With ``groups`` (M,) ints, poses are asked in order and a pose whose group already
        has a hit is not asked (its flag is False): the flags then mark each hit group's
        first hitting pose, which is all a caller that only wants the groups needs, at fewer
        FCL calls (a colliding stretch of a path is many poses of few groups).
        """
        T_seq = _pose_stack(T_world_primary_seq, "T_world_primary_seq")
        near = np.flatnonzero(self._within_reach(T_seq, 0.0))
        # A primary whose lowest hull vertex (along the passive's axis) is above the passive's
        # rim plane cannot touch it: the passive's mesh lies between its base and rim planes.
        ask = near[self._below_rim(T_seq[near], 0.0)]
        if len(ask):
            ask = ask[~self._separated(T_seq[ask])]
        return self._ask(ask, T_seq, groups, self._fcl_collides)

    def distance(self, T_world_primary: np.ndarray) -> float:
        """Minimum distance between the primary's and the passive's meshes [m], 0 if touching."""
        T = _pose(T_world_primary, "T_world_primary")
        if self._fcl_collides(T):
            return 0.0
        result = fcl.DistanceResult()
        d = fcl.distance(self.primary.object, self.passive.object, self._distance_request, result)
        return max(float(d), 0.0)

    # ------------------------------------------------------------------ primary vs table

    def table_collides(self, T_world_primary: np.ndarray, table_z: float = TABLE_Z_M) -> bool:
        """Whether the primary reaches into the table, the solid below the plane z = ``table_z``.

        The table is a 10 m × 10 m × 1 m slab under the robot, its top at ``table_z`` [m].
        Only the primary is checked: the passive stands on the table by design.
        """
        T = _pose(T_world_primary, "T_world_primary")
        return self._table_fcl(T, self._table(table_z))

    def table_hits(
        self,
        T_world_primary_seq: np.ndarray,
        table_z: float = TABLE_Z_M,
        groups: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`table_collides` for poses (M, 4, 4) → bool (M,); ``groups`` as in
        :meth:`first_hits`.

        A pose whose lowest mesh vertex (the lowest point of the mesh) is more than
        :data:`_TABLE_MARGIN_M` above the table top is clear without asking FCL; FCL decides
        the others.
        """
        T_seq = _pose_stack(T_world_primary_seq, "T_world_primary_seq")
        table = self._table(table_z)
        unsure = np.flatnonzero(
            self._lowest_at_most(T_seq[:, 2, :3], T_seq[:, 2, 3], table_z + _TABLE_MARGIN_M)
        )
        return self._ask(unsure, T_seq, groups, lambda T: self._table_fcl(T, table))

    # ------------------------------------------------------------------ whole segments

    def unsure_segments(
        self,
        T_world_primary_seq: np.ndarray,
        table_z: float = TABLE_Z_M,
        turns: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Which segments of a path (M, 4, 4) may hold a sub-sampled pose
        (:func:`swept_samples`) that a prefilter of :meth:`first_hits` or :meth:`table_hits`
        cannot clear → bool (M,); segment j runs from pose j towards pose j + 1, the last pose
        is a segment of its own.

        Along segment j's screw no point of the primary moves farther from where it is at pose
        j than ``1.1 ‖Δt‖ + θ · body radius`` (θ ≤ 0.5 rad: see :func:`swept_samples`): a
        segment whose pose j is farther than that from every prefilter's threshold has only
        samples the prefilters clear, so it need not be sub-sampled at all (the flags of the
        other samples do not change; most of a path is far from the passive and the table).
        ``turns``: :func:`segment_turns_and_shifts` of these poses, when the caller has them.
        """
        T = _pose_stack(T_world_primary_seq, "T_world_primary_seq")
        slack = np.full(len(T), _SLACK_MARGIN_M)
        theta, shift = segment_turns_and_shifts(T) if turns is None else turns
        # Beyond 0.5 rad the bound on ‖v‖ does not hold: such a segment is always sampled.
        slack[:-1] += np.where(
            theta <= 0.5,
            1.1 * shift + (theta + _ANGLE_MARGIN_RAD) * self.primary.body_radius_m,
            np.inf,
        )
        near = np.flatnonzero(self._within_reach(T, slack))
        passive = np.zeros(len(T), dtype=bool)
        passive[near] = self._below_rim(T[near], slack[near])
        table = self._lowest_at_most(T[:, 2, :3], T[:, 2, 3], table_z + _TABLE_MARGIN_M, slack)
        return passive | table

    # ------------------------------------------------------------------ internals

    @staticmethod
    def _ask(
        unsure: np.ndarray,
        T_seq: np.ndarray,
        groups: np.ndarray | None,
        collides: Callable[[np.ndarray], bool],
    ) -> np.ndarray:
        """Flags (M,) of the poses ``unsure`` (ascending indices) that ``collides``, skipping
        those whose group already has a hit (see :meth:`first_hits`)."""
        hits = np.zeros(len(T_seq), dtype=bool)
        if groups is None:
            for i in unsure:
                hits[i] = collides(T_seq[i])
            return hits
        hit_groups: set[int] = set()
        for i, group in zip(unsure.tolist(), np.asarray(groups)[unsure].tolist(), strict=True):
            if group not in hit_groups and collides(T_seq[i]):
                hits[i] = True
                hit_groups.add(group)
        return hits

    @functools.cached_property
    def _passive_hull_world(self) -> np.ndarray:
        """The passive's hull points (:attr:`ContainerCollider.hull_points_m`) in the world
        (P, 3) [m]."""
        T = self.T_world_passive
        return np.asarray(self.passive.hull_points_m @ T[:3, :3].T + T[:3, 3])

    def _separated(self, T_seq: np.ndarray) -> np.ndarray:
        """Poses of the primary (K, 4, 4) at which a plane separates its hull from the
        passive's by more than :data:`_SEPARATION_MARGIN_M` → bool (K,): the plane normal to
        the line from the passive's bounding-sphere centre to the primary's, or the vertical
        one normal to that line's horizontal part. Each mesh lies inside its hull, so the two
        cannot touch there (the hulls' extreme points along a direction are among their hull
        points; most poses that reach FCL without a hit are beside the passive, below its rim).
        """
        d = self.primary.sphere_centres_world(T_seq) - self._passive_centre
        apart = np.zeros(len(T_seq), dtype=bool)
        for a in (d, d * np.array([1.0, 1.0, 0.0])):
            norm = _row_norms(a)
            ok = np.flatnonzero(norm > 1e-9)
            u = a[ok] / norm[ok, None]
            # The primary's lowest point along u: u·t + min over its hull of (Rᵀu)·p.
            b = np.einsum("kji,kj->ki", T_seq[ok, :3, :3], u)
            low = np.min(b @ self.primary.hull_points_m.T, axis=1) + np.einsum(
                "ki,ki->k", u, T_seq[ok, :3, 3]
            )
            high = np.max(u @ self._passive_hull_world.T, axis=1)
            apart[ok] |= low > high + _SEPARATION_MARGIN_M
        return apart

    @functools.cached_property
    def _reach_m(self) -> float:
        """Centre distance beyond which the bounding spheres are apart [m] (the rim radii)."""
        return self.primary.sphere_radius_m + self.passive.sphere_radius_m + _SPHERE_MARGIN_M

    def _within_reach(self, T_seq: np.ndarray, slack: float | np.ndarray) -> np.ndarray:
        """Bounding-sphere centres of the primary at poses (M, 4, 4) within the reach +
        ``slack`` [m] of the passive's → bool (M,); the exact reach is made only for poses
        between its bounds."""
        d = _row_norms(self.primary.sphere_centres_world(T_seq) - self._passive_centre)
        inner, outer = self._reach_bounds_m
        sure, maybe = d <= inner + slack, d <= outer + slack
        if (sure == maybe).all():
            return np.asarray(sure)
        return np.asarray(d <= self._reach_m + slack)

    def _below_rim(self, T_seq: np.ndarray, slack: float | np.ndarray) -> np.ndarray:
        """The primary's lowest hull vertex along the passive's axis at most ``slack`` [m]
        above the passive's rim plane + :data:`_ABOVE_RIM_MARGIN_M`, at poses (M, 4, 4) →
        bool (M,)."""
        axis = self.T_world_passive[:3, 2]
        along = np.einsum("i,kij->kj", axis, T_seq[:, :3, :3])
        offset = (T_seq[:, :3, 3] - self.T_world_passive[:3, 3]) @ axis
        return self._lowest_at_most(along, offset, self._passive_h + _ABOVE_RIM_MARGIN_M, slack)

    def _lowest_at_most(
        self,
        along: np.ndarray,
        offset: np.ndarray,
        limit: float,
        slack: float | np.ndarray = 0.0,
    ) -> np.ndarray:
        """Per pose, whether ``min over the hull of (along · p) + offset ≤ limit + slack``,
        with ``along`` (M, 3) a direction in the primary's frame and ``offset`` (M,) [m] →
        bool (M,). The box holding the hull (whose lowest corner is never above the hull's
        lowest point) clears most poses; the hull is made and asked only for the others."""
        bound = limit + slack
        if not isinstance(bound, np.ndarray):
            bound = np.full(len(offset), bound)
        box_low = np.min(along @ self.primary.box_points_m.T, axis=1) + offset
        maybe = np.flatnonzero(box_low <= bound)
        out = np.zeros(len(along), dtype=bool)
        if len(maybe):
            # A few hull points first: the lowest point is at most any of them, so a pose one
            # of them puts below the bound (by more than any rounding) is below; only the
            # others (a pose near the limit, or above it) ask the whole hull. Most poses the
            # box cannot clear are well below the limit.
            probe = self.primary.hull_probe_points_m
            low = np.min(along[maybe] @ probe.T, axis=1) + offset[maybe]
            below = low <= bound[maybe] - _PROBE_HAIR_M
            out[maybe[below]] = True
            rest = maybe[~below]
            if len(rest):
                lowest = np.min(along[rest] @ self.primary.hull_points_m.T, axis=1) + offset[rest]
                out[rest] = lowest <= bound[rest]
        return out

    def _spheres_apart(self, T: np.ndarray) -> bool:
        centre = self.primary.sphere_centres_world(T)
        return bool(np.linalg.norm(centre - self._passive_centre) > self._reach_m)

    def _table(self, table_z: float) -> fcl.CollisionObject:
        if not math.isfinite(table_z):
            raise InvalidInputError(f"table_z must be finite, got {table_z!r}")
        table = self._tables.get(table_z)
        if table is None:
            # A finite slab whose top face is the table plane: fcl.Halfspace gives the same
            # answers but costs ~10× more against a mesh (no BVH pruning).
            slab = fcl.Box(_TABLE_SLAB_M[0], _TABLE_SLAB_M[1], _TABLE_SLAB_M[2])
            centre = np.array([0.0, 0.0, float(table_z) - 0.5 * _TABLE_SLAB_M[2]])
            table = fcl.CollisionObject(slab, fcl.Transform(centre))
            self._tables[table_z] = table
        return table

    def _table_fcl(self, T: np.ndarray, table: fcl.CollisionObject) -> bool:
        self.primary.set_pose(T)
        return fcl.collide(self.primary.object, table, self._request, fcl.CollisionResult()) > 0

    def _fcl_collides(self, T: np.ndarray) -> bool:
        self.primary.set_pose(T)
        contacts = fcl.collide(
            self.primary.object, self.passive.object, self._request, fcl.CollisionResult()
        )
        return contacts > 0


def _row_norms(x: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(x, axis=1)`` of a real (N, k) array, its very arithmetic (the square
    root of the sum of squares along the row) without its per-call checks (hot path)."""
    return np.asarray(np.sqrt(np.add.reduce(x * x, axis=1)))


def segment_turns_and_shifts(T_all: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation angle [rad] and origin shift [m] from each pose (M, 4, 4) to the next (M − 1,)."""
    T_all = _pose_stack(T_all, "T_all")
    R0, R1 = T_all[:-1, :3, :3], T_all[1:, :3, :3]
    cos_theta = np.minimum(np.maximum((np.einsum("mij,mij->m", R0, R1) - 1.0) / 2.0, -1.0), 1.0)
    theta = np.arccos(cos_theta)
    shift = _row_norms(T_all[1:, :3, 3] - T_all[:-1, :3, 3])
    return theta, shift


def swept_samples(
    T_seq: np.ndarray,
    max_point_step_m: float = 0.005,
    *,
    radius_m: float,
    keep: np.ndarray | None = None,
    turns: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Dense poses along the SE(3) geodesics between consecutive poses.

    Segment j is ``T_j · exp(τ ξ_j)``, ``ξ_j = log(T_j⁻¹ T_{j+1}) = (v, ω)`` (body twist), for
    τ = 0, 1/k_j, …, (k_j − 1)/k_j. A body point p (‖p‖ ≤ ``radius_m`` from the frame origin)
    moves at speed ‖v + ω × p‖ ≤ ‖v‖ + ‖ω‖·radius per unit τ, so
    ``k_j = ⌈(‖v‖ + ‖ω‖·radius) / max_point_step_m⌉`` bounds every step by
    ``max_point_step_m``. The original poses are kept exactly.

    Args:
        T_seq: Poses (M, 4, 4), M ≥ 1.
        max_point_step_m: Largest allowed displacement of a body point between samples [m].
        radius_m: Bounding radius of the body about the frame origin [m].
        keep: Segments to sample (M,) bool (segment j: pose j towards pose j + 1; the last
            pose is its own), default all; the samples of a kept segment are those it has
            when all are kept, to the bit (:meth:`PairChecker.unsure_segments` leaves out the
            segments no prefilter needs).
        turns: :func:`segment_turns_and_shifts` of ``T_seq``, when the caller has them.

    Returns:
        ``(dense, segment)``: poses (K, 4, 4) and, for each, the index j of the original pose
        that starts its segment (the last original pose gets index M − 1), non-decreasing.
    """
    T_all = _pose_stack(T_seq, "T_seq")
    if not (math.isfinite(max_point_step_m) and max_point_step_m > 0.0):
        raise InvalidInputError(f"max_point_step_m must be > 0, got {max_point_step_m!r}")
    if not (math.isfinite(radius_m) and radius_m >= 0.0):
        raise InvalidInputError(f"radius_m must be ≥ 0, got {radius_m!r}")
    M = len(T_all)
    kept = np.ones(M, dtype=bool) if keep is None else np.asarray(keep, dtype=bool)
    if kept.shape != (M,):
        raise InvalidInputError(f"keep must have shape ({M},), got {kept.shape}")
    # Most consecutive poses of a dense path are closer than one step: decide those without
    # the logarithm. For a rotation angle θ ≤ 0.5 rad the body twist's ‖v‖ ≤ 1.1 ‖Δt‖ (the
    # inverse of the SE(3) left Jacobian differs from the identity by O(θ), < 5 % there), so
    # 1.1 ‖Δt‖ + θ·radius ≤ step proves k = 1 exactly as the bound below would.
    theta, shift = segment_turns_and_shifts(T_all) if turns is None else turns
    single = (theta <= 0.5) & (1.1 * shift + theta * radius_m <= max_point_step_m)
    split = np.flatnonzero(~single & kept[:-1])
    counts = kept.astype(np.intp)  # samples per segment; the last pose is one sample
    xis = np.empty((len(split), 6))
    if len(split):
        # The relative poses of the split segments in one product, their logarithms from
        # pinocchio (one call each, ~1 µs), and all curve points in one vectorised exp.
        T_rel = invert(T_all[split]) @ T_all[split + 1]
        for i, T in enumerate(T_rel):
            xis[i] = log6(T)
        bound_m = _row_norms(xis[:, :3]) + _row_norms(xis[:, 3:]) * radius_m
        counts[split] = np.maximum(1, np.ceil(bound_m / max_point_step_m)).astype(np.intp)
    segment = np.repeat(np.arange(M, dtype=np.intp), counts)
    dense = T_all[segment]  # the first sample of every segment is its pose, exactly
    if len(split):
        starts = np.cumsum(counts) - counts
        k = counts[split]
        inner = np.repeat(np.arange(len(split)), k - 1)  # split segment of each inner sample
        offset = np.arange(len(inner)) - np.repeat(np.cumsum(k - 1) - (k - 1), k - 1)
        step = offset + 1  # τ·k of the inner samples: 1 … k − 1
        taus = step / k[inner]
        rows = starts[split][inner] + step
        dense[rows] = T_all[split][inner] @ exp6_batch(taus[:, None] * xis[inner])
    return dense, segment


def _pose(T: np.ndarray, name: str) -> np.ndarray:
    """Cheap boundary check for the per-pose hot path: shape and finiteness only."""
    A = np.asarray(T, dtype=float)
    if A.shape != (4, 4) or not np.isfinite(A).all():
        raise InvalidInputError(f"{name} must be a finite (4, 4) pose, got shape {A.shape}")
    return A


def _pose_stack(T: np.ndarray, name: str) -> np.ndarray:
    A = np.asarray(T, dtype=float)
    if A.ndim != 3 or A.shape[1:] != (4, 4) or len(A) == 0:
        raise InvalidInputError(f"{name} must have shape (M, 4, 4) with M ≥ 1, got {A.shape}")
    if not np.isfinite(A).all():
        raise InvalidInputError(f"{name} contains NaN or infinite values")
    return A
