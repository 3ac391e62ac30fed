"""Coverage and greedy selection from rows with known outcomes (no planning)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from library.support import synthetic_rows
from planner.library.bounds import lower_bound
from planner.library.coverage import coverage_from_rows, read_coverage, write_coverage
from planner.library.regions import RegionGrid
from planner.library.selection import greedy_selection, sublibrary_rows

GRID = RegionGrid(2, 2)
# "wide" passes regions 0-2, "corner" only region 3, "poor" region 0 only, "copy" = wide.
PASSES = {"poor": [0], "wide": [0, 1, 2], "corner": [3], "copy": [0, 1, 2]}


def test_region_figures_follow_the_rows() -> None:
    rows = synthetic_rows(GRID, {"wide": [0, 1, 2]}, per_region=4)
    cov = coverage_from_rows(rows, GRID, ["wide"], 0.95)
    first, last = cov.regions[0], cov.regions[3]
    assert (first.instances, first.passed, first.p_hat) == (4, 4, 1.0)
    assert first.p_lower == pytest.approx(lower_bound(4, 4, 0.95))
    assert [c.demonstration for c in first.covering] == ["wide"]
    assert (last.passed, last.p_lower, last.covering) == (0, 0.0, ())
    assert last.dominant_failure == "unreachable"
    assert first.dominant_failure is None


def test_next_demonstration_goes_where_the_bound_is_lowest() -> None:
    rows = synthetic_rows(GRID, {"wide": [0, 1, 2]}, per_region=4)
    nxt = coverage_from_rows(rows, GRID, ["wide"], 0.95).next_demonstration
    assert nxt.region.index == 3
    failed = [r for r in rows if r.region == 3]
    assert nxt.x_m == pytest.approx(sum(r.x_m for r in failed) / len(failed))
    assert nxt.region.contains(nxt.x_m, nxt.y_m)
    assert "no recording of the library passes" in nxt.why


def test_coverage_json_has_the_documented_keys_and_reads_back(tmp_path: Path) -> None:
    rows = synthetic_rows(GRID, PASSES, per_region=2)
    cov = coverage_from_rows(rows, GRID, list(PASSES), 0.9)
    path = tmp_path / "coverage.json"
    write_coverage(path, cov)
    doc = json.loads(path.read_text())
    keys = {"x_range", "y_range", "instances", "passed", "p_hat", "p_lower", "confidence"}
    for region in doc["regions"]:
        assert keys | {"demonstrations"} <= set(region)
    assert set(doc["next_demonstration"]["bowl_pose"]) == {"x", "y", "yaw"}
    assert "region" in doc["next_demonstration"]
    back = read_coverage(path)
    assert [r.p_lower for r in back.regions] == pytest.approx([r.p_lower for r in cov.regions])
    # As a ranking prior: the measured share of the region's instances each recording passes.
    x, y = GRID.region(3).centre
    assert back.success("corner", x, y) == 1.0
    assert back.success("wide", x, y) == 0.0
    assert back.success("wide", 5.0, 5.0) is None


def test_greedy_selection_keeps_what_adds_coverage_and_names_the_rest() -> None:
    grid = RegionGrid(3, 2)  # 6 regions: "poor" passes 1 of 6 alone
    rows = synthetic_rows(grid, PASSES, per_region=3)
    sel = greedy_selection(rows, list(PASSES), grid, 0.95, max_recordings=4)
    assert sel.keep == ("wide", "corner")
    assert [s.size for s in sel.steps] == [0, 1, 2, 3, 4]
    means = [s.mean_p_lower for s in sel.steps]
    assert means == sorted(means)  # adding a recording never lowers the library's coverage
    assert sel.steps[2].passed == 4 * 3 and sel.steps[2].certified == 0  # 3 of 3 < 0.8
    assert sel.redo == ("poor",)  # passes 3 of 18 alone, adds nothing
    assert sel.drop == ("copy",)


def test_a_sublibrary_of_everything_replays_the_library_rows() -> None:
    rows = synthetic_rows(GRID, PASSES, per_region=2)
    replayed = sublibrary_rows(rows, list(PASSES), max_recordings=4)
    assert [r.library_passed for r in replayed] == [r.library_passed for r in rows]
    assert [r.library_demonstration for r in replayed] == [r.library_demonstration for r in rows]
    # With a budget of one recording only the first-ranked ("poor") is tried.
    one = sublibrary_rows(rows, list(PASSES), max_recordings=1)
    assert sum(r.library_passed for r in one) == sum(r.region == 0 for r in rows)


def test_empty_regions_have_no_estimate() -> None:
    rows = [r for r in synthetic_rows(GRID, PASSES, per_region=1) if r.region != 2]
    cov = coverage_from_rows(rows, GRID, list(PASSES), 0.95)
    assert cov.regions[2].instances == 0 and math.isnan(cov.regions[2].p_hat)
    assert cov.regions[2].p_lower == 0.0
