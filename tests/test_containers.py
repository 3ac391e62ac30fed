"""Tests for planner.containers: rim curve, normals, C-frame corner rule, areas, cup mesh."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import (
    ATOL,
    FD_ATOL,
    MESH_AREA_RTOL,
    POLYLINE_AREA_RTOL,
    assert_arrays_close,
)

from planner.containers import Container
from planner.errors import ContainerError, InvalidInputError

STUDY_EXPONENTS = [0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 4.0, 5.0, 7.0, 8.0]  # REFERENCE §2
SHAPES = [(0.04, 0.04), (0.06, 0.025), (0.02, 0.05)]  # (a, b) [m]


def level(container: Container, xy: np.ndarray) -> np.ndarray:
    """The implicit function |x/a|^n + |y/b|^n, written independently of the module."""
    return (
        np.abs(xy[..., 0] / container.a) ** container.n
        + np.abs(xy[..., 1] / container.b) ** container.n
    )


def polygon_area(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polar_angles_increase(points: np.ndarray) -> bool:
    phi = np.unwrap(np.arctan2(points[:, 1], points[:, 0]))
    return bool(np.all(np.diff(phi) > 0.0) and phi[-1] - phi[0] < 2.0 * np.pi)


# ---------------------------------------------------------------------- validation


def test_invalid_container_is_rejected() -> None:
    with pytest.raises(ContainerError, match=r"n = 0\.1"):
        Container(0.03, 0.03, 0.1, 0.1)
    with pytest.raises(ContainerError, match="wall"):
        Container(0.01, 0.01, 2.0, 0.1, wall_m=0.006)


# ---------------------------------------------------------------------- rim curve


@pytest.mark.parametrize("n", STUDY_EXPONENTS)
@pytest.mark.parametrize("ab", SHAPES)
def test_rim_points_satisfy_the_implicit_equation(n: float, ab: tuple[float, float]) -> None:
    c = Container(*ab, n, 0.1)
    rng = np.random.default_rng(1)
    s = np.concatenate([rng.uniform(-2 * np.pi, 2 * np.pi, 500), np.arange(8) * np.pi / 4])
    points = c.rim_point(s)
    assert points.shape == (len(s), 2)
    assert_arrays_close(level(c, points), np.ones(len(s)), atol=ATOL)
    assert_arrays_close(level(c, c.rim_polyline(256)), np.ones(256), atol=ATOL)


def test_rim_point_scalar_and_axis_points() -> None:
    c = Container(0.05, 0.03, 8.0, 0.1)
    assert c.rim_point(0.3).shape == (2,)
    axis = c.rim_point(np.arange(4) * np.pi / 2)
    assert_arrays_close(axis, [[0.05, 0], [0, 0.03], [-0.05, 0], [0, -0.03]], atol=ATOL)


@pytest.mark.parametrize("n", STUDY_EXPONENTS)
@pytest.mark.parametrize("ab", SHAPES)
def test_normals_are_unit_perpendicular_and_outward(n: float, ab: tuple[float, float]) -> None:
    c = Container(*ab, n, 0.1)
    rng = np.random.default_rng(2)
    # Away from the axes, where a finite-difference tangent is accurate for every n.
    s = rng.uniform(0.1, np.pi / 2 - 0.1, 200) + rng.integers(0, 4, 200) * np.pi / 2
    normals = c.rim_normal(s)
    assert_arrays_close(np.linalg.norm(normals, axis=1), np.ones(len(s)), atol=ATOL)

    step = 1e-6
    tangent = (c.rim_point(s + step) - c.rim_point(s - step)) / (2 * step)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    assert_arrays_close(np.sum(normals * tangent, axis=1), np.zeros(len(s)), atol=FD_ATOL)

    eps = 1e-6 * min(c.a, c.b)
    points = c.rim_point(s)
    assert np.all(level(c, points + eps * normals) > 1.0)
    assert np.all(level(c, points - eps * normals) < 1.0)


@pytest.mark.parametrize("n", [0.2, 0.5, 0.7, 1.0, 1.5, 2.0, 8.0, 50.0])
def test_normals_on_the_axes_are_the_axis_directions(n: float) -> None:
    c = Container(0.05, 0.03, n, 0.1)
    s = np.arange(-4, 9) * np.pi / 2  # includes floating-point images of ±π/2, 3π/2, …
    expected = np.stack([np.round(np.cos(s)), np.round(np.sin(s))], axis=1)
    assert_arrays_close(c.rim_normal(s), expected, atol=ATOL)
    dense = c.rim_normal(np.linspace(-np.pi, np.pi, 10_001))
    assert np.all(np.isfinite(dense))


@pytest.mark.parametrize("n", [0.5, 2.0, 8.0])
def test_rim_polyline_keeps_axis_and_corner_points_and_is_evenly_spaced(n: float) -> None:
    c = Container(0.06, 0.03, n, 0.1)
    ring = c.rim_polyline(64)
    assert ring.shape == (64, 2)
    assert polygon_area(ring) > 0.0  # counter-clockwise
    corner = 2.0 ** (-1.0 / n)
    for point in [
        (c.a, 0),
        (0, c.b),
        (-c.a, 0),
        (0, -c.b),
        (c.a * corner, c.b * corner),
        (-c.a * corner, -c.b * corner),
    ]:
        assert np.min(np.linalg.norm(ring - point, axis=1)) < ATOL, point
    edges = np.linalg.norm(np.diff(ring, axis=0, append=ring[:1]), axis=1)
    # Uniform in s would make this ratio > 10 for n = 0.5 and 8.
    assert edges.max() / edges.min() < 3.0


def test_rim_polyline_rejects_bad_counts() -> None:
    c = Container(0.03, 0.03, 2.0, 0.1)
    for bad in (6, 30, 0):
        with pytest.raises(InvalidInputError, match="multiple of 4"):
            c.rim_polyline(bad)


# ---------------------------------------------------------------------- opening


def test_inside_opening_is_strict_and_vectorised() -> None:
    star = Container(0.04, 0.04, 0.5, 0.1)
    box = Container(0.04, 0.04, 8.0, 0.1)
    probe = np.array([[0.0, 0.0], [0.04, 0.0], [0.0399, 0.0], [0.024, 0.024], [0.05, 0.0]])
    assert star.inside_opening(probe).tolist() == [True, False, True, False, False]
    assert box.inside_opening(probe).tolist() == [True, False, True, True, False]
    grid = np.zeros((3, 5, 2))
    assert box.inside_opening(grid).shape == (3, 5)
    with pytest.raises(InvalidInputError):
        box.inside_opening(np.zeros((4, 3)))


@pytest.mark.parametrize("n", STUDY_EXPONENTS)
def test_area_closed_form_matches_dense_polygon(n: float) -> None:
    c = Container(0.05, 0.02, n, 0.1)
    assert math.isclose(polygon_area(c.rim_polyline(4096)), c.area_m2, rel_tol=POLYLINE_AREA_RTOL)


def test_area_known_cases() -> None:
    assert math.isclose(Container(0.05, 0.02, 2.0, 0.1).area_m2, math.pi * 0.05 * 0.02)
    assert math.isclose(Container(0.05, 0.02, 1.0, 0.1).area_m2, 2 * 0.05 * 0.02)


@pytest.mark.parametrize("n", [0.5, 2.0, 3.0, 8.0])
def test_bounding_radius_contains_the_mesh_and_is_tight(n: float) -> None:
    c = Container(0.05, 0.03, n, 0.08)
    vertices = c.cup_mesh().vertices
    radius = np.linalg.norm(vertices, axis=1).max()
    assert radius <= c.bounding_radius_m
    assert radius > 0.995 * c.bounding_radius_m


def test_rim_radius_search_equals_one_over_rim_points_to_the_bit() -> None:
    """The search's scalar |rim point|² is the rim polygon's own (rim_point), bit for bit:
    the radius feeds the swept-sample counts, so a last-bit change could move a sample."""
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(7)
    for _ in range(40):
        n = float(rng.choice([2.5, 4.0, 5.0, 8.0, 50.0]))
        c = Container(float(rng.uniform(0.01, 0.3)), float(rng.uniform(0.01, 0.3)), n, 0.1)
        grid = np.linspace(0.0, np.pi / 2.0, 513)
        r2 = np.sum(c.rim_point(grid) ** 2, axis=-1)
        k = int(np.argmax(r2))
        best = minimize_scalar(
            lambda s, c=c: -float(np.sum(c.rim_point(s) ** 2)),
            bounds=(grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]),
            method="bounded",
            options={"xatol": 1e-12},
        )
        r = math.sqrt(max(float(r2[k]), -float(best.fun)))
        assert c.rim_radius_m == min(r * (1.0 + 1e-9), math.hypot(c.a, c.b))


def test_rim_radius_of_a_squircle() -> None:
    c = Container(0.04, 0.04, 8.0, 0.1)
    assert math.isclose(c.rim_radius_m, 0.04 * 2.0 ** (0.5 - 1.0 / 8.0), rel_tol=1e-8)
    assert math.isclose(c.bounding_radius_m, math.hypot(c.rim_radius_m, 0.1))


# ---------------------------------------------------------------------- C-frame corner rule


def test_corner_rule_circle_follows_the_line_to_the_passive() -> None:
    c = Container(0.05, 0.05, 2.0, 0.1)
    point, normal = c.corner_point(np.array([1.0, 0.0]))
    assert_arrays_close(point, [0.05, 0.0])
    assert_arrays_close(normal, [1.0, 0.0])
    point, normal = c.corner_point(np.array([0.0, -1.0]))
    assert_arrays_close(point, [0.0, -0.05])
    assert_arrays_close(normal, [0.0, -1.0])
    point, normal = c.corner_point(np.array([0.3, 0.3]))
    r = 0.05 / math.sqrt(2.0)
    assert_arrays_close(point, [r, r])
    assert_arrays_close(normal, [1 / math.sqrt(2.0), 1 / math.sqrt(2.0)])
    with pytest.raises(InvalidInputError, match="axis"):
        c.corner_point(np.zeros(2))


def test_corner_rule_ellipse_uses_the_longer_axis_vertex_on_the_passive_side() -> None:
    wide = Container(0.06, 0.03, 2.0, 0.1)
    assert_arrays_close(wide.corner_point(np.array([0.5, 0.4])).point, [0.06, 0.0])
    assert_arrays_close(wide.corner_point(np.array([-0.5, 0.4])).point, [-0.06, 0.0])
    # Even straight along the short axis only the long-axis vertices compete.
    assert abs(wide.corner_point(np.array([0.001, 1.0])).point[0]) == 0.06
    tall = Container(0.03, 0.06, 2.0, 0.1)
    point, normal = tall.corner_point(np.array([1.0, 0.1]))
    assert_arrays_close(point, [0.0, 0.06])
    assert_arrays_close(normal, [0.0, 1.0])
    assert_arrays_close(tall.corner_point(np.array([1.0, -0.1])).point, [0.0, -0.06])


def test_corner_rule_star_uses_the_nearest_vertex() -> None:
    star = Container(0.04, 0.04, 0.5, 0.1)
    point, normal = star.corner_point(np.array([0.1, 0.8]))
    assert_arrays_close(point, [0.0, 0.04])
    assert_arrays_close(normal, [0.0, 1.0])
    point, normal = star.corner_point(np.array([-0.9, 0.3]))
    assert_arrays_close(point, [-0.04, 0.0])
    assert_arrays_close(normal, [-1.0, 0.0])
    long_star = Container(0.06, 0.03, 0.5, 0.1)
    assert_arrays_close(long_star.corner_point(np.array([0.05, 1.0])).point, [0.06, 0.0])
    assert_arrays_close(long_star.corner_point(np.array([-0.05, -1.0])).point, [-0.06, 0.0])


def test_corner_rule_squircle_uses_the_nearest_corner() -> None:
    box = Container(0.04, 0.04, 8.0, 0.1)
    k = 2.0 ** (-1.0 / 8.0)  # (k)^8 + (k)^8 = 1 on the diagonal
    point, normal = box.corner_point(np.array([1.0, 0.9]))
    assert_arrays_close(point, [0.04 * k, 0.04 * k])
    assert_arrays_close(normal, [1 / math.sqrt(2.0), 1 / math.sqrt(2.0)])
    point, _ = box.corner_point(np.array([-0.3, -0.5]))
    assert_arrays_close(point, [-0.04 * k, -0.04 * k])

    long_box = Container(0.06, 0.03, 8.0, 0.1)
    point, normal = long_box.corner_point(np.array([0.2, -0.5]))
    assert_arrays_close(point, [0.06 * k, -0.03 * k])
    # Gradient direction of the implicit function at that point.
    grad = np.array([1 / 0.06, -1 / 0.03])
    assert_arrays_close(normal, grad / np.linalg.norm(grad))
    point, _ = long_box.corner_point(np.array([-0.2, 0.01]))
    assert_arrays_close(point, [-0.06 * k, 0.03 * k])


@pytest.mark.parametrize(
    ("n", "expected"),
    [
        (1.5, [0.04, 0.0]),  # just below 2: a vertex
        (2.0 - 1e-6, [0.04, 0.0]),
        (2.0 + 1e-6, [0.04 * 2 ** (-1 / (2 + 1e-6))] * 2),  # just above 2: a corner
        (2.5, [0.04 * 2 ** (-1 / 2.5)] * 2),
    ],
)
def test_corner_rule_switches_at_n_2(n: float, expected: list[float]) -> None:
    c = Container(0.04, 0.04, n, 0.1)
    assert_arrays_close(c.corner_point(np.array([1.0, 0.9])).point, expected)


def test_corner_rule_rejects_bad_input() -> None:
    c = Container(0.04, 0.04, 8.0, 0.1)
    with pytest.raises(InvalidInputError):
        c.corner_point(np.array([1.0, 2.0, 3.0]))
    with pytest.raises(InvalidInputError):
        c.corner_point(np.array([np.nan, 0.0]))


# ---------------------------------------------------------------------- cup mesh


@pytest.mark.parametrize("n", [0.5, 0.7, 1.0, 2.0, 4.0, 8.0])
@pytest.mark.parametrize("ab", SHAPES)
def test_cup_mesh_is_a_watertight_outward_solid_of_the_right_volume(
    n: float, ab: tuple[float, float]
) -> None:
    c = Container(*ab, n, 0.09)
    mesh = c.cup_mesh()
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.volume > 0.0
    outer = polygon_area(c.rim_polyline(96))
    inner = polygon_area(c.cavity_polyline(96))
    expected = (outer - inner) * (c.h - c.wall_m) + outer * c.wall_m
    assert math.isclose(mesh.volume, expected, rel_tol=1e-9)
    assert math.isclose(outer, c.area_m2, rel_tol=MESH_AREA_RTOL)
    lo, hi = mesh.bounds
    assert_arrays_close(lo, [-c.a, -c.b, 0.0])
    assert_arrays_close(hi, [c.a, c.b, c.h])


@pytest.mark.parametrize("n", [0.2, 0.5, 1.0, 2.0, 8.0, 50.0])
def test_cavity_stays_inside_with_the_wall_thickness(n: float) -> None:
    c = Container(0.05, 0.03, n, 0.1)
    cavity = c.cavity_polyline(96)
    assert np.all(c.inside_opening(cavity))
    assert polar_angles_increase(cavity)  # star-shaped, so the mesh cannot fold
    rim = c.rim_polyline(8192)
    gap = np.min(np.linalg.norm(cavity[:, None, :] - rim[None, :, :], axis=2), axis=1)
    centre_gap = np.min(np.linalg.norm(rim, axis=1))
    wall = min(c.wall_m, 0.5 * centre_gap)
    assert np.all(gap > 0.99 * wall)
    assert np.all(gap < 1.01 * wall + 1e-5)  # the cavity is as wide as the wall allows


def test_cup_mesh_is_cached_but_returned_as_a_copy() -> None:
    c = Container(0.03, 0.03, 2.0, 0.1)
    first = c.cup_mesh()
    first.apply_translation([1.0, 0.0, 0.0])
    second = c.cup_mesh()
    assert second.bounds[0][0] == pytest.approx(-0.03)
    assert len(second.faces) == len(Container(0.03, 0.03, 2.0, 0.1).cup_mesh().faces)
