"""Super-ellipse containers: rim ``|x/a|^n + |y/b|^n = 1`` at height ``h`` above the base.

The base frame sits at the bottom centre, z along the container's axis. All lengths [m].
Planar quantities (rim points, normals) are (..., 2) arrays in the base frame's x-y plane.

Rim parametrisation (REFERENCE §1 Step 3)::

    x = a · sgn(cos s) |cos s|^(2/n),    y = b · sgn(sin s) |sin s|^(2/n)

The parameter ``s`` is not the polar angle: it sweeps the corners quickly for large n and the
star arms quickly for n < 1, so :meth:`Container.rim_polyline` samples by arc length instead.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np

from planner.defaults import WALL_M
from planner.errors import ContainerError, InvalidInputError

if TYPE_CHECKING:  # trimesh takes ~0.5 s to import: only cup_mesh needs it
    import trimesh

__all__ = [
    "MAX_EXPONENT",
    "MAX_SIZE_M",
    "MIN_EXPONENT",
    "MIN_SIZE_M",
    "Container",
    "RimPoint",
    "Role",
]

# Physical bounds accepted for a container [m]; n is unitless.
MIN_SIZE_M = 0.01  # leaves room for the default 3 mm wall on both sides
MAX_SIZE_M = 0.6
MIN_EXPONENT = 0.2
MAX_EXPONENT = 50.0

# Which side of a pour a container usually plays (a preset's role in ``objects.json``).
Role = Literal["primary", "passive", "either"]

# Relative tolerance for the "n == 2" and "a == b" branches of the C-frame corner rule.
SHAPE_RTOL = 1e-9

# |cos s| or |sin s| this close to 0 (relative to |s|) is floating noise of an axis parameter
# such as s = π/2: snap it so the axis points are exact and their normals well defined.
_AXIS_SNAP = 8.0 * np.finfo(float).eps


class RimPoint(NamedTuple):
    """A point on the rim with its outward unit normal, both (2,) in the base frame [m]."""

    point: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True)
class Container:
    """A super-ellipse prism open at the top.

    Attributes:
        a: Half-width along the base x axis [m].
        b: Half-width along the base y axis [m].
        n: Super-ellipse exponent (2 = ellipse, large = box-like, < 1 = star-like).
        h: Height of the rim above the base [m].
        wall_m: Wall (and bottom) thickness of the cup mesh [m].
    """

    a: float
    b: float
    n: float
    h: float
    wall_m: float = WALL_M

    def __post_init__(self) -> None:
        for name in ("a", "b", "h"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ContainerError(f"container {name} must be a finite number, got {value!r}")
            if not MIN_SIZE_M <= value <= MAX_SIZE_M:
                raise ContainerError(
                    f"container {name} = {value} m is outside [{MIN_SIZE_M}, {MAX_SIZE_M}] m"
                )
        if not isinstance(self.n, int | float) or not math.isfinite(self.n):
            raise ContainerError(f"container n must be a finite number, got {self.n!r}")
        if not MIN_EXPONENT <= self.n <= MAX_EXPONENT:
            raise ContainerError(
                f"container n = {self.n} is outside [{MIN_EXPONENT}, {MAX_EXPONENT}]"
            )
        if not math.isfinite(self.wall_m) or not 0.0005 <= self.wall_m <= 0.5 * min(self.a, self.b):
            raise ContainerError(
                f"wall thickness {self.wall_m} m must be in [0.0005, min(a, b)/2] m"
            )

    # ------------------------------------------------------------------ rim curve

    def rim_point(self, s: float | np.ndarray) -> np.ndarray:
        """Rim point(s) for parameter(s) ``s`` [rad] → (..., 2) [m]."""
        c, sn = _snapped_cos_sin(s)
        e = 2.0 / self.n
        x = self.a * np.sign(c) * np.abs(c) ** e
        y = self.b * np.sign(sn) * np.abs(sn) ** e
        return np.stack([x, y], axis=-1)

    def rim_normal(self, s: float | np.ndarray) -> np.ndarray:
        """Outward unit normal(s) of the rim at parameter(s) ``s`` → (..., 2).

        Direction of ∇(|x/a|^n + |y/b|^n), which at the rim point is proportional to
        ``(sgn(cos s)|cos s|^p / a, sgn(sin s)|sin s|^p / b)`` with ``p = 2 − 2/n``. For n < 1,
        p < 0 and that blows up on the axes; multiplying both components by
        ``(|cos s||sin s|)^(−p)`` gives the same direction without a singularity. At the
        axis points themselves the gradient vanishes (star cusps, n < 1) and the normal is taken
        as the axis direction — the direction the cusp points, the symmetric limit.
        """
        c, sn = _snapped_cos_sin(s)
        p = 2.0 - 2.0 / self.n
        ac, asn = np.abs(c), np.abs(sn)
        if p >= 0.0:
            gx = np.sign(c) * ac**p / self.a
            gy = np.sign(sn) * asn**p / self.b
        else:
            gx = np.sign(c) * asn ** (-p) / self.a
            gy = np.sign(sn) * ac ** (-p) / self.b
        norm = np.hypot(gx, gy)
        degenerate = norm == 0.0
        gx = np.where(degenerate, np.sign(c), gx)
        gy = np.where(degenerate, np.sign(sn), gy)
        norm = np.where(degenerate, 1.0, norm)
        return np.stack([gx / norm, gy / norm], axis=-1)

    def rim_polyline(self, count: int = 256) -> np.ndarray:
        """Closed rim polygon (count, 2) [m], counter-clockwise, last point ≠ first.

        Sampled uniformly by arc length within each eighth of the curve, and always containing
        the four axis points (±a, 0), (0, ±b) and the four corner points (on the rays to
        (±a, ±b)), so box corners and star tips stay sharp for any n. ``count`` must be a
        multiple of 4 and at least 8. Point 0 is (a, 0).
        """
        _check_ring_size("rim polyline count", count)
        return _rim_polyline(self, int(count)).copy()

    def outline_points(self, count: int = 256) -> np.ndarray:
        """The prism's base and rim outlines (2 · count, 3) [m] in the base frame: its lowest
        (or highest) point in any pose is one of these (the rim polygon at z = 0, then at h)."""
        ring = self.rim_polyline(count)
        return np.r_[np.c_[ring, np.zeros(len(ring))], np.c_[ring, np.full(len(ring), self.h)]]

    def inside_opening(self, xy: np.ndarray) -> np.ndarray:
        """Strict test ``|x/a|^n + |y/b|^n < 1`` for points (..., 2) [m] → bool (...)."""
        pts = np.asarray(xy, dtype=float)
        if pts.shape[-1:] != (2,):
            raise InvalidInputError(f"points must have shape (..., 2), got {pts.shape}")
        level = np.abs(pts[..., 0] / self.a) ** self.n + np.abs(pts[..., 1] / self.b) ** self.n
        return np.asarray(level < 1.0)

    def corner_point(self, towards_xy: np.ndarray) -> RimPoint:
        """Rim point where the C-frame of a NEW primary sits (REFERENCE §1 Step 3, Crⁿ).

        Rule of the motion-transfer-frame paper for the new primary container, given the
        passive's base position ``towards_xy`` (2,) [m] in this (primary's) base frame:

        - n > 2: the "corner" of the squircle nearest to the passive, i.e. of the four rim
          points on the rays from the centre to (±a, ±b);
        - n < 2: the nearest vertex (axis point); only the two vertices of the longer axis
          compete when a ≠ b;
        - n = 2, a ≠ b: the vertex of the longer axis nearest to the passive;
        - n = 2, a = b (circle): where the line from the centre to the passive crosses the rim.

        "n = 2" and "a = b" are decided with relative tolerance :data:`SHAPE_RTOL`; ties
        between equally near candidates go to the first in the order +x, +y, −x, −y (vertices)
        or (+,+), (−,+), (−,−), (+,−) (corners).

        Returns:
            The rim point (2,) [m] and the outward unit normal there (2,); the normal at a
            vertex is the axis direction.

        Raises:
            InvalidInputError: ``towards_xy`` is not a finite (2,) vector, or (circle only) it
                lies on the axis so the direction is undefined.
        """
        p = np.asarray(towards_xy, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise InvalidInputError(f"towards_xy must be a finite (2,) vector, got {p!r}")
        round_exponent = abs(self.n - 2.0) <= SHAPE_RTOL * 2.0
        equal_axes = abs(self.a - self.b) <= SHAPE_RTOL * max(self.a, self.b)

        if round_exponent and equal_axes:
            dist = float(np.hypot(*p))
            if dist <= SHAPE_RTOL * self.a:
                raise InvalidInputError(
                    "the passive is on the primary's axis: the circle rule has no direction"
                )
            u = p / dist
            return RimPoint(self.a * u, u)

        lips = [lip for _, lip in self.paper_lips()]
        points = np.array([lip.point for lip in lips])
        k = int(np.argmin(np.linalg.norm(points - p, axis=1)))
        return RimPoint(lips[k].point.copy(), lips[k].normal.copy())

    def paper_lips(self) -> list[tuple[str, RimPoint]]:
        """The finite set of lips the paper's rule chooses from, for a rim that is not a
        circle, labelled for people: the four corners (n > 2); the four vertices (n ≤ 2,
        a = b); the longer axis' two vertices (n ≤ 2, a ≠ b). In the tie-break order of
        :meth:`corner_point`."""
        round_exponent = abs(self.n - 2.0) <= SHAPE_RTOL * 2.0
        if self.n > 2.0 and not round_exponent:
            s = np.array([1.0, 3.0, 5.0, 7.0]) * (np.pi / 4.0)
            labels = ["corner (+,+)", "corner (−,+)", "corner (−,−)", "corner (+,−)"]
            pairs = zip(labels, self.rim_point(s), self.rim_normal(s), strict=True)
            return [(label, RimPoint(pt, nm)) for label, pt, nm in pairs]
        vertices = [
            ("vertex +x", RimPoint(np.array([self.a, 0.0]), np.array([1.0, 0.0]))),
            ("vertex +y", RimPoint(np.array([0.0, self.b]), np.array([0.0, 1.0]))),
            ("vertex −x", RimPoint(np.array([-self.a, 0.0]), np.array([-1.0, 0.0]))),
            ("vertex −y", RimPoint(np.array([0.0, -self.b]), np.array([0.0, -1.0]))),
        ]
        if abs(self.a - self.b) <= SHAPE_RTOL * max(self.a, self.b):
            return vertices
        return [vertices[i] for i in ((0, 2) if self.a > self.b else (1, 3))]

    # ------------------------------------------------------------------ derived sizes

    @property
    def area_m2(self) -> float:
        """Area of the opening [m²]: ``4ab Γ(1 + 1/n)² / Γ(1 + 2/n)``."""
        n = self.n
        return 4.0 * self.a * self.b * math.gamma(1.0 + 1.0 / n) ** 2 / math.gamma(1.0 + 2.0 / n)

    @property
    def rim_radius_m(self) -> float:
        """Largest distance of a rim point from the container's axis [m]."""
        return _rim_radius(self)

    @property
    def bounding_radius_m(self) -> float:
        """Radius of a sphere about the base origin that contains the whole container [m]."""
        return math.hypot(self.rim_radius_m, self.h)

    # ------------------------------------------------------------------ cup mesh

    def cavity_polyline(self, count: int = 256) -> np.ndarray:
        """Inner wall of the cup mesh (count, 2) [m], one point on the ray of each rim point.

        The cavity is the opening eroded by the wall thickness — every cavity point is at
        least ``wall_m`` from the rim curve — so the wall has constant thickness where the
        shape allows it. Unlike an offset along the normals this cannot fold over at box
        corners (large n) or cross itself inside thin star arms (n < 1): those arms are just
        solid near their tips. When the opening is narrower than ``2·wall_m`` at the centre
        (thin stars) the erosion radius drops to half the centre's distance to the rim so the
        cavity stays one star-shaped piece. Along each ray the cavity ends at the first point
        closer than the erosion radius to the rim.
        """
        _check_ring_size("cavity polyline count", count)
        return _cavity_polyline(self, int(count)).copy()

    def cup_mesh(self, sections: int = 96) -> trimesh.Trimesh:
        """Watertight open-top cup in the base frame, outward-wound (volume > 0).

        Outer wall along :meth:`rim_polyline` from z = 0 to h, inner wall along
        :meth:`cavity_polyline` from z = wall_m to h, a bottom slab of thickness ``wall_m``
        and a flat annular lip at z = h. Its volume is
        ``A_out·wall + (A_out − A_in)·(h − wall)`` with the two polygon areas. The mesh is
        built once per (container, sections); a copy is returned so callers may transform it.
        """
        import trimesh

        vertices, faces = self.cup_mesh_arrays(sections)
        return trimesh.Trimesh(vertices=vertices.copy(), faces=faces.copy(), process=False)

    def cup_mesh_arrays(self, sections: int = 96) -> tuple[np.ndarray, np.ndarray]:
        """The vertices (V, 3) [m] and triangles (F, 3) of :meth:`cup_mesh`, read-only (the
        collision checks build their BVH from these without loading trimesh)."""
        _check_ring_size("cup mesh sections", sections)
        return _cup_mesh(self, int(sections))


# ---------------------------------------------------------------------- implementation


def _check_ring_size(what: str, count: object) -> None:
    if not isinstance(count, int | np.integer) or isinstance(count, bool) or count < 8 or count % 4:
        raise InvalidInputError(f"{what} must be a multiple of 4 ≥ 8, got {count!r}")


def _snapped_cos_sin(s: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s_arr = np.asarray(s, dtype=float)
    tol = _AXIS_SNAP * np.maximum(1.0, np.abs(s_arr))
    c, sn = np.cos(s_arr), np.sin(s_arr)
    c = np.where(np.abs(c) <= tol, 0.0, c)
    sn = np.where(np.abs(sn) <= tol, 0.0, sn)
    return c, sn


def _graph_points(container: Container, u: np.ndarray, along_y: bool) -> np.ndarray:
    """Rim points of the first quadrant written as a graph over one coordinate."""
    a, b, n = container.a, container.b, container.n
    if along_y:
        t = np.clip(u / b, 0.0, 1.0)
        x = a * np.clip(1.0 - t**n, 0.0, 1.0) ** (1.0 / n)
        return np.stack([x, u], axis=-1)
    t = np.clip(u / a, 0.0, 1.0)
    y = b * np.clip(1.0 - t**n, 0.0, 1.0) ** (1.0 / n)
    return np.stack([u, y], axis=-1)


def _quadrant_arcs(container: Container) -> list[tuple[np.ndarray, bool]]:
    """Graph coordinates of the two first-quadrant sub-arcs, from (a, 0) to (0, b).

    Each sub-arc is written over the coordinate whose derivative stays bounded: for n ≥ 1 the
    arc from (a, 0) to the corner is a graph over y (vertical tangent at (a, 0)) and the arc
    from the corner to (0, b) a graph over x; for n < 1 it is the other way round (the star
    arms leave the cusps tangent to the axes). |slope| ≤ max(a/b, b/a) in both cases.
    """
    a, b, n = container.a, container.b, container.n
    corner = 2.0 ** (-1.0 / n)
    m = 2049
    if n >= 1.0:
        first = (np.linspace(0.0, b * corner, m), True)
        second = (np.linspace(a * corner, 0.0, m), False)
    else:
        first = (np.linspace(a, a * corner, m), False)
        second = (np.linspace(b * corner, b, m), True)
    return [first, second]


@functools.lru_cache(maxsize=256)
def _arc_tables(container: Container) -> tuple[tuple[np.ndarray, bool, np.ndarray], ...]:
    """Each first-quadrant sub-arc's graph coordinates, axis and cumulative chord length: the
    same for every polyline size, so the rim, the hull and the dense rim of the cavity
    outline of one container share them."""
    arcs = []
    for u, along_y in _quadrant_arcs(container):
        pts = _graph_points(container, u, along_y)
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        u.setflags(write=False)
        cum.setflags(write=False)
        arcs.append((u, along_y, cum))
    return tuple(arcs)


@functools.lru_cache(maxsize=256)
def _rim_polyline(container: Container, count: int) -> np.ndarray:
    q = count // 4
    arcs = _arc_tables(container)
    lengths = [cum[-1] for _, _, cum in arcs]
    q1 = int(np.clip(round(q * lengths[0] / (lengths[0] + lengths[1])), 1, q - 1))
    quarter = []
    for (u, along_y, cum), k in zip(arcs, (q1, q - q1), strict=True):
        targets = np.linspace(0.0, cum[-1], k + 1)[:-1]
        quarter.append(_graph_points(container, np.interp(targets, cum, u), along_y))
    quarter.append(np.array([[0.0, container.b]]))
    Q = np.concatenate(quarter)  # (q + 1, 2) from (a, 0) to (0, b) inclusive
    Q[0] = (container.a, 0.0)
    mirrored = Q[:0:-1]  # (0, b) back to just before (a, 0)
    ring = np.concatenate(
        [
            Q[:-1],
            mirrored * (-1.0, 1.0),
            Q[:-1] * (-1.0, -1.0),
            mirrored * (1.0, -1.0),
        ]
    )
    ring.setflags(write=False)
    return ring


@functools.lru_cache(maxsize=256)
def _rim_radius(container: Container) -> float:
    if container.n <= 2.0:
        # For n ≤ 2: x² + y² ≤ max(a, b)² (|x/a|² + |y/b|²) ≤ max(a, b)² (|x/a|^n + |y/b|^n).
        return max(container.a, container.b)
    from scipy.optimize import minimize_scalar  # ~0.5 s of imports: only for a squarish rim

    a, b, e = container.a, container.b, 2.0 / container.n

    def neg_r2(s: float) -> float:
        # −|rim_point(s)|², the same operations on one parameter without the arrays (~10×
        # faster, the same bits: numpy's cos and sin, libm's pow as numpy's scalars use it).
        tol = _AXIS_SNAP * max(1.0, abs(s))
        c, sn = float(np.cos(s)), float(np.sin(s))
        c = 0.0 if abs(c) <= tol else c
        sn = 0.0 if abs(sn) <= tol else sn
        x = a * math.copysign(1.0, c) * abs(c) ** e if c else 0.0
        y = b * math.copysign(1.0, sn) * abs(sn) ** e if sn else 0.0
        return -(x * x + y * y)

    grid = np.linspace(0.0, np.pi / 2.0, 513)
    r2 = np.sum(container.rim_point(grid) ** 2, axis=-1)
    k = int(np.argmax(r2))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    best = minimize_scalar(neg_r2, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    r = math.sqrt(max(float(r2[k]), -float(best.fun)))
    return min(r * (1.0 + 1e-9), math.hypot(container.a, container.b))


@functools.lru_cache(maxsize=256)
def _cavity_polyline(container: Container, count: int) -> np.ndarray:
    from planner.cavity import cavity_radii  # numba: only when a cavity is needed

    outer = _rim_polyline(container, count)
    # Dense rim samples stand in for the curve in the distance tests; a vertex spacing of
    # wall/4 overestimates a distance by < spacing²/(8·wall) ≈ wall/128.
    perimeter = float(np.sum(np.linalg.norm(np.diff(outer, axis=0, append=outer[:1]), axis=1)))
    dense_count = int(np.clip(4 * math.ceil(perimeter / (container.wall_m / 4.0) / 4), 2048, 65536))
    dense = _rim_polyline(container, dense_count)
    centre_gap = float(np.sqrt(np.min(dense[:, 0] * dense[:, 0] + dense[:, 1] * dense[:, 1])))
    erosion_m = min(container.wall_m, 0.5 * centre_gap)
    radii = cavity_radii(outer, dense, centre_gap, erosion_m)
    inner = radii[:, None] * (outer / np.linalg.norm(outer, axis=1)[:, None])
    inner.setflags(write=False)
    return inner


def _signed_area2(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
        r[..., 0] - p[..., 0]
    )


@functools.lru_cache(maxsize=256)
def _cup_mesh(container: Container, sections: int) -> tuple[np.ndarray, np.ndarray]:
    N = sections
    outer = _rim_polyline(container, N)
    inner = _cavity_polyline(container, N)
    h, w = container.h, container.wall_m

    def lift(xy: np.ndarray, z: float) -> np.ndarray:
        return np.column_stack([xy, np.full(len(xy), z)])

    vertices = np.concatenate(
        [
            lift(outer, 0.0),  # 0..N-1     outer bottom ring
            lift(outer, h),  # N..2N-1    outer top ring
            lift(inner, h),  # 2N..3N-1   inner top ring
            lift(inner, w),  # 3N..4N-1   cavity floor ring
            [[0.0, 0.0, 0.0], [0.0, 0.0, w]],  # 4N, 4N+1  fan centres
        ]
    )
    k = np.arange(N)
    k1 = (k + 1) % N
    ob, ot, it, fl = k, N + k, 2 * N + k, 3 * N + k
    ob1, ot1, it1, fl1 = k1, N + k1, 2 * N + k1, 3 * N + k1
    c_bottom, c_floor = 4 * N, 4 * N + 1

    # Lip quads (outer_k, outer_k+1, inner_k+1, inner_k) are simple (two points on each of two
    # rays) but not always convex: split along the diagonal that keeps both halves positive.
    use_a = (_signed_area2(outer[k], outer[k1], inner[k1]) > 0) & (
        _signed_area2(outer[k], inner[k1], inner[k]) > 0
    )
    lip = np.where(
        use_a[:, None, None],
        np.stack([np.column_stack([ot, ot1, it1]), np.column_stack([ot, it1, it])], axis=1),
        np.stack([np.column_stack([ot, ot1, it]), np.column_stack([ot1, it1, it])], axis=1),
    ).reshape(-1, 3)

    faces = np.concatenate(
        [
            np.column_stack([ob, ob1, ot1]),  # outer wall, normals outward
            np.column_stack([ob, ot1, ot]),
            np.column_stack([fl, it1, fl1]),  # inner wall, normals into the cavity
            np.column_stack([fl, it, it1]),
            lip,  # lip, normals +z
            np.column_stack([np.full(N, c_bottom), ob1, ob]),  # bottom, normals −z
            np.column_stack([np.full(N, c_floor), fl, fl1]),  # cavity floor, normals +z
        ]
    )
    vertices = np.ascontiguousarray(vertices, dtype=float)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    vertices.flags.writeable = False
    faces.flags.writeable = False
    return vertices, faces
