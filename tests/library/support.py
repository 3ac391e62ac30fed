"""Synthetic evaluation rows: known outcomes per recording, no planning."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from planner.library.regions import RegionGrid
from planner.library.results import InstanceRow, RecordingResult

SOUP = (0.0325, 0.0325, 2.0, 0.10)
BOWL = (0.08, 0.08, 2.0, 0.055)


def synthetic_rows(
    grid: RegionGrid,
    passes: Mapping[str, Sequence[int]],
    per_region: int,
    failure: str = "unreachable",
) -> list[InstanceRow]:
    """``per_region`` instances in every region of ``grid``; recording ``name`` passes every
    instance of the regions listed in ``passes[name]`` and fails the others with ``failure``.
    Ranks follow the order of ``passes``; the library plan replays them with no budget limit.
    """
    names = list(passes)
    rows = []
    for region in grid.regions:
        for i in range(per_region):
            results = tuple(
                RecordingResult(
                    name,
                    rank,
                    region.index in passes[name],
                    "none" if region.index in passes[name] else failure,
                    1,
                )
                for rank, name in enumerate(names)
            )
            winner = next((r for r in results if r.passed), results[0])
            x0, x1 = region.x_range
            y0, y1 = region.y_range
            rows.append(
                InstanceRow(
                    region=region.index,
                    index=i,
                    x_m=x0 + (x1 - x0) * (i + 0.5) / per_region,
                    y_m=(y0 + y1) / 2,
                    yaw_rad=0.0,
                    primary=SOUP,
                    passive=BOWL,
                    library_demonstration=winner.demonstration,
                    library_passed=winner.passed,
                    library_failure=winner.failure,
                    library_tried=tuple(r.demonstration for r in results),
                    library_plans=len(results),
                    recordings=results,
                    plans_computed=len(results),
                    time_s=0.0,
                )
            )
    return rows
