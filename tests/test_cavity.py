"""Tests for planner.cavity: the compiled cavity outline against the k-d tree it replaced."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from planner import cavity
from planner.containers import Container, _rim_polyline


def kd_tree_cavity(container: Container, count: int) -> np.ndarray:
    """The cavity outline as planner.containers built it with a k-d tree (main of
    2026-12-20): an independent search over the same dense rim samples."""
    outer = _rim_polyline(container, count)
    perimeter = float(np.sum(np.linalg.norm(np.diff(outer, axis=0, append=outer[:1]), axis=1)))
    dense_count = int(np.clip(4 * math.ceil(perimeter / (container.wall_m / 4.0) / 4), 2048, 65536))
    tree = cKDTree(_rim_polyline(container, dense_count))
    centre_gap = float(tree.query(np.zeros(2))[0])
    erosion_m = min(container.wall_m, 0.5 * centre_gap)
    r_outer = np.linalg.norm(outer, axis=1)
    u = outer / r_outer[:, None]
    fractions = np.linspace(0.0, 1.0, 65)
    samples = fractions[None, :, None] * outer[:, None, :]

    def is_clear(points: np.ndarray) -> np.ndarray:
        return np.isinf(tree.query(points, distance_upper_bound=erosion_m)[0])

    clear = is_clear(samples.reshape(-1, 2)).reshape(len(outer), -1)
    sure = np.linalg.norm(samples.reshape(-1, 2), axis=1).reshape(len(outer), -1) < (
        centre_gap - erosion_m - 1e-9 * centre_gap
    )
    clear |= sure
    clear[:, 0] = True
    clear[:, -1] = False
    first_bad = np.argmin(clear, axis=1)
    lo = fractions[first_bad - 1] * r_outer
    hi = fractions[first_bad] * r_outer
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        ok = is_clear(mid[:, None] * u)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return lo[:, None] * u


def seeded_containers(count: int, seed: int) -> list[Container]:
    """Containers over the accepted ranges: stars, ellipses, boxes, thin and thick walls."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        n = float(rng.choice([0.2, 0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 4.0, 8.0, 50.0]))
        a = float(rng.uniform(0.01, 0.2))
        b = a if rng.random() < 0.4 else float(rng.uniform(0.01, 0.2))
        wall = float(rng.uniform(0.0005, 0.5 * min(a, b))) if rng.random() < 0.3 else 0.003
        out.append(Container(a, b, n, 0.1, min(wall, 0.5 * min(a, b))))
    return out


@pytest.mark.parametrize("count", [8, 96, 256])
def test_outline_equals_the_k_d_tree_search_to_the_bit(count: int) -> None:
    for container in seeded_containers(12, seed=count):
        expected = kd_tree_cavity(container, count)
        assert container.cavity_polyline(count).tobytes() == expected.tobytes(), container


def test_extreme_shapes_equal_the_k_d_tree_search() -> None:
    for container in (
        Container(0.01, 0.01, 0.2, 0.05),  # thinnest star: the erosion radius shrinks
        Container(0.6, 0.6, 50.0, 0.1),  # largest box: many dense samples
        Container(0.2, 0.01, 2.0, 0.1, 0.005),  # long thin ellipse, the wall half its width
    ):
        assert container.cavity_polyline(96).tobytes() == kd_tree_cavity(container, 96).tobytes()


def test_interpreted_kernel_equals_the_compiled_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel's Python source (what numba compiles) gives the same radii: numba changed
    no arithmetic (no fused multiply-adds, the same order)."""
    container = Container(0.03, 0.02, 0.7, 0.1)
    outer = _rim_polyline(container, 16)
    dense = _rim_polyline(container, 2048)
    gap = float(np.sqrt(np.min(np.sum(dense * dense, axis=1))))
    erosion = min(container.wall_m, 0.5 * gap)
    compiled = cavity.cavity_radii(outer, dense, gap, erosion)
    r_outer = np.linalg.norm(outer, axis=1)
    u = outer / r_outer[:, None]
    interpreted = np.empty(len(outer))
    monkeypatch.setattr(cavity, "_clear", cavity.PYTHON_CLEAR)
    start, stop = cavity._windows(dense, u, gap, erosion)
    cavity._cavity_radii_kernel(
        outer,
        r_outer,
        u,
        dense,
        start,
        stop,
        np.linspace(0.0, 1.0, 65),
        erosion,
        gap - erosion - 1e-9 * gap,
        interpreted,
    )
    assert compiled.tobytes() == interpreted.tobytes()
    assert np.all((compiled > 0.0) & (compiled < r_outer))
