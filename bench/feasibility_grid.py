"""Time of a 20 × 20 feasibility map (``make bench-feasibility``). Figures, not assertions.

For demonstration #1 (soup can → bowl) with its own containers and with the soup can poured
into the tall Master Chef can, yaw 0, both methods: the map planned in one loop in this
process (:func:`planner.feasibility.feasibility_map`), then the same map through the service's
worker pool (:func:`app.feasibility.start_feasibility`, worker processes, as
``POST /api/feasibility`` and the scene's map compute it). Prints the wall time, ms per cell
and the cells per outcome.

    .venv/bin/python bench/feasibility_grid.py [--grid 20] [--workers 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from app.feasibility import FeasibilityRequest, start_feasibility
from app.service import PlanningService
from app.settings import Settings
from planner.containers import Container
from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import read_demonstration
from planner.feasibility import Cell, Outcome, feasibility_map
from planner.presets import get_preset
from planner.robot import BaxterLeftArm
from planner.transfer import prepare_demonstration

DEMO = "demo1_soup_can_bowl"


def _counts(cells: Sequence[Cell]) -> str:
    return ", ".join(f"{o.value} {sum(c.outcome is o for c in cells)}" for o in Outcome)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=20, help="cells along x and along y")
    parser.add_argument("--workers", type=int, default=2, help="worker processes of the pool")
    args = parser.parse_args(argv)
    grid = (args.grid, args.grid)
    arm = BaxterLeftArm()
    demo = read_demonstration(DEMONSTRATIONS_DIR / DEMO)
    prepared = prepare_demonstration(demo, arm=arm)
    pairs: dict[str, tuple[Container, Container]] = {
        "soup can → bowl (the demonstration's)": (demo.task.primary, demo.task.passive),
        "soup can → Master Chef can": (
            get_preset("tomato_soup_can").container,
            get_preset("master_chef_can").container,
        ),
    }
    n = grid[0] * grid[1]
    print(f"{DEMO}, {grid[0]} × {grid[1]} = {n} cells, yaw 0")
    for label, (primary, passive) in pairs.items():
        for method in ("cframe", "baseline"):
            start = time.perf_counter()
            cells = feasibility_map(prepared, primary, passive, 0.0, method, grid, arm=arm)
            dt = time.perf_counter() - start
            print(
                f"  one loop   {method:8s} {label}: {dt:6.2f} s ({dt / n * 1e3:5.1f} ms/cell); "
                f"{_counts(cells)}"
            )
    with tempfile.TemporaryDirectory() as data:
        settings = Settings(data_dir=Path(data), workers=args.workers, executor="process")
        service = PlanningService(settings)
        try:
            demo_id = next(r.id for r in service.list_demonstrations() if r.name == DEMO)
            # The first map also starts the worker processes: warm them with a small one.
            warm = FeasibilityRequest(demo_id, *pairs[next(iter(pairs))], 0.0, "cframe", (2, 2))
            start_feasibility(service, warm).wait()
            for label, (primary, passive) in pairs.items():
                for method in ("cframe", "baseline"):
                    request = FeasibilityRequest(demo_id, primary, passive, 0.0, method, grid)
                    start = time.perf_counter()
                    cells = start_feasibility(service, request).wait()
                    dt = time.perf_counter() - start
                    print(
                        f"  pool of {args.workers} {method:8s} {label}: {dt:6.2f} s "
                        f"({dt / n * 1e3:5.1f} ms/cell); {_counts(cells)}"
                    )
        finally:
            service.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
