"""Study throughput per backend (plans/s) and the scaling from 1 to 2 workers.

Runs one small study — every shipped demonstration × both lip rules × both methods, 4 groups ×
10 n values × ``--instances-per-n`` — with the local process pool and with Ray, on 1 and on
2 workers, each from an empty results file, and once more with twice the instances. The
first figure is the run's wall-clock rate, worker start-up (spawning, loading the arm,
preparing the demonstrations) included; the *marginal* rate is the extra plans of the larger
run over its extra time, which is the throughput a long study sees. Starting the local Ray
itself is printed apart. Run with ``make bench-study``. Figures, not assertions; other work on
the CPUs (see the load average printed) flattens the scaling.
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


def _run(study: Study, backend: str, workers: int, out: Path) -> RunSummary:
    return run_experiment(study, out, workers=workers, backend=backend, progress=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances-per-n", type=int, default=1)
    parser.add_argument("--backends", default="local,ray")
    args = parser.parse_args()
    small, large = _bench_study(args.instances_per_n), _bench_study(2 * args.instances_per_n)
    print(
        f"study: {len(small.demonstrations)} demonstrations × {len(small.variants)} variants × "
        f"{len(small.config.groups)} groups × {small.config.instances_per_group} instances = "
        f"{small.instance_count} instances (then {large.instance_count}); "
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} before"
    )
    marginal: dict[tuple[str, int], float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for backend in args.backends.split(","):
            if backend == "ray":
                import ray

                started = time.perf_counter()
                ray.init(num_cpus=2, include_dashboard=False, logging_level="error")
                print(f"ray: local start-up {time.perf_counter() - started:.1f} s (not counted)")
            for workers in (1, 2):
                a = _run(small, backend, workers, Path(tmp) / f"{backend}_{workers}_a.csv")
                b = _run(large, backend, workers, Path(tmp) / f"{backend}_{workers}_b.csv")
                rate = (b.plans - a.plans) / (b.wall_s - a.wall_s)
                marginal[(backend, workers)] = rate
                print(
                    f"{backend:>5} × {workers}: {a.plans} plans in {a.wall_s:5.1f} s = "
                    f"{a.plans_per_s:5.1f} plans/s; {b.plans} in {b.wall_s:5.1f} s; "
                    f"marginal {rate:5.1f} plans/s"
                )
            if backend == "ray":
                ray.shutdown()
    print(f"load average {os.getloadavg()[0]:.1f} after")
    for backend in args.backends.split(","):
        scaling = marginal[(backend, 2)] / marginal[(backend, 1)]
        print(f"{backend}: scaling 1 → 2 workers ×{scaling:.2f} (marginal rates; ideal ×2.00)")


if __name__ == "__main__":
    main()
