"""Regions tile the workspace; the draws are a pure function of (seed, region, index)."""

from __future__ import annotations

import math

import pytest

from planner.library.errors import LibraryError
from planner.library.regions import RegionGrid
from planner.library.sampling import InstanceDistribution
from planner.presets import parse_container
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M


def test_the_default_grid_is_the_labs_four_by_four_over_the_workspace() -> None:
    grid = RegionGrid()
    assert (grid.nx, grid.ny, len(grid)) == (4, 4, 16)
    assert (grid.x_range, grid.y_range) == (PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M)
    assert RegionGrid.parse("4x4") == grid
    area = sum((r.x_range[1] - r.x_range[0]) * (r.y_range[1] - r.y_range[0]) for r in grid.regions)
    full = (grid.x_range[1] - grid.x_range[0]) * (grid.y_range[1] - grid.y_range[0])
    assert area == pytest.approx(full)


def test_every_point_belongs_to_the_region_that_contains_it() -> None:
    grid = RegionGrid(3, 2)
    for region in grid.regions:
        assert grid.region_of(*region.centre) == region
        assert region.contains(*region.centre)
    assert grid.region_of(grid.x_range[1], grid.y_range[1]) == grid.regions[-1]  # upper edge
    assert grid.region_of(0.0, 0.0) is None


@pytest.mark.parametrize("text", ["4", "4x", "x4", "0x4", "4x41", "a x b"])
def test_bad_region_grids_are_refused(text: str) -> None:
    with pytest.raises(LibraryError):
        RegionGrid.parse(text)


def test_draws_are_seeded_inside_the_region_and_within_the_stated_spread() -> None:
    soup, bowl = parse_container("tomato_soup_can"), parse_container("bowl")
    dist = InstanceDistribution(soup, bowl, size_spread=0.2, yaw_range_deg=(-10.0, 30.0))
    grid = RegionGrid(2, 2)
    region = grid.region(3)
    draws = [dist.sample(5, region, i) for i in range(40)]
    assert draws[0] == dist.sample(5, region, 0)
    assert draws[0] != dist.sample(6, region, 0)
    for d in draws:
        assert region.contains(d.x_m, d.y_m)
        assert math.radians(-10.0) <= d.yaw_rad <= math.radians(30.0)
        for c, nominal in ((d.primary, soup), (d.passive, bowl)):
            for v, v0 in ((c.a, nominal.a), (c.b, nominal.b), (c.h, nominal.h)):
                assert 0.8 * v0 - 1e-12 <= v <= 1.2 * v0 + 1e-12
            assert c.n == nominal.n
    exact = InstanceDistribution(soup, bowl, size_spread=0.0).sample(5, region, 0)
    assert (exact.primary.a, exact.passive.h) == (soup.a, bowl.h)
