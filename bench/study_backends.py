"""Study throughput per backend (plans/s) and the scaling from 1 to 2 workers.

Runs one small study — every shipped demonstration × both lip rules × both methods, 4 groups ×
10 n values × ``--instances-per-n`` — with the local process pool and with Ray, on 1 and on
2 workers, each from an empty results file. Worker start-up (loading the arm, preparing the
demonstrations) is inside every figure; starting the local Ray itself is printed apart. Run
with ``make bench-study``. Figures, not assertions.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from planner.study import RunSummary, load_study, run_experiment
from planner.study.config import Study

CONFIG = Path(__file__).resolve().parents[1] / "assets" / "experiments" / "all_demos.json"


def _bench_study(instances_per_n: int) -> Study:
    return load_study(CONFIG).with_changes(
        name="bench",
        instances_per_n=instances_per_n,
        passive_categories=["fat_short", "thin_tall"],
        primary_categories=["fat_short", "thin_tall"],
    )


def _run(study: Study, backend: str, workers: int, folder: Path) -> RunSummary:
    out = folder / f"{backend}_{workers}.csv"
    return run_experiment(study, out, workers=workers, backend=backend, progress=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances-per-n", type=int, default=1)
    parser.add_argument("--backends", default="local,ray")
    args = parser.parse_args()
    study = _bench_study(args.instances_per_n)
    print(
        f"study: {len(study.demonstrations)} demonstrations × {len(study.variants)} variants × "
        f"{len(study.config.groups)} groups × {study.config.instances_per_group} instances = "
        f"{study.instance_count} instances; {os.cpu_count()} CPUs on this machine, load "
        f"average {os.getloadavg()[0]:.1f} (other work on the CPUs flattens the scaling)"
    )
    figures: dict[tuple[str, int], RunSummary] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for backend in args.backends.split(","):
            if backend == "ray":
                import ray

                started = time.perf_counter()
                ray.init(num_cpus=2, include_dashboard=False, logging_level="error")
                print(f"ray: local start-up {time.perf_counter() - started:.1f} s (not counted)")
            for workers in (1, 2):
                s = _run(study, backend, workers, folder)
                figures[(backend, workers)] = s
                print(
                    f"{backend:>5} × {workers}: {s.plans} plans in {s.wall_s:5.1f} s = "
                    f"{s.plans_per_s:5.1f} plans/s"
                )
            if backend == "ray":
                ray.shutdown()
    print()
    for backend in args.backends.split(","):
        one, two = figures[(backend, 1)], figures[(backend, 2)]
        print(
            f"{backend}: scaling 1 → 2 workers ×{two.plans_per_s / one.plans_per_s:.2f} "
            f"(ideal ×2.00)"
        )


if __name__ == "__main__":
    main()
