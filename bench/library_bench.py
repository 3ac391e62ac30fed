"""Library planning against each recording alone, and ``library evaluate``'s figures.

For the shipped demonstrations (and with ``--demo`` the real pours of /work/real/pour, read
where they are and never copied), one evaluation over the regions (every instance planned
from the library with every check, and with every recording alone, on the same seeded
instances) prints:

- library plans that pass every check against the best single recording of the library (the
  library must pass at least as often), and the instances where the recording it ranked
  first passes alone while the library plan does not (must be 0);
- the region table (instances, passed, p̂, p_lower, recordings, dominant failure), the
  coverage curve against library size, keep / redo / drop, where to record next;
- the wall time on ``--workers`` local processes and, with ``--ray``, on Ray actors (the rows
  must be the same).

Run with ``make bench-library``. Figures, not timed assertions; the load average is printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import sys
from pathlib import Path

from planner.data import DEMONSTRATIONS_DIR
from planner.library import RegionGrid
from planner.library.config import EvaluationConfig, sources_of
from planner.library.coverage import coverage_from_rows
from planner.library.evaluate import EvaluationRun, run_evaluation
from planner.library.report import compare_with_single
from planner.library.results import read_rows, rows_in_order
from planner.library.sampling import InstanceDistribution
from planner.library.selection import greedy_selection
from planner.presets import parse_container

REAL_POURS = Path("/work/real/pour")


def _complete(folder: Path) -> bool:
    """A recording another process may still be writing: both files present, ending in a
    newline."""
    files = [folder / "joint_angles.csv", folder / "object_poses.csv"]
    return all(f.is_file() and f.stat().st_size > 0 and f.read_bytes()[-1:] == b"\n" for f in files)


def _libraries(args: argparse.Namespace) -> dict[str, list[Path]]:
    # The shipped pours: demo5 is a scoop, and a library holds one task kind.
    shipped = sorted(
        p for p in DEMONSTRATIONS_DIR.glob("demo[1-4]_*") if (p / "joint_angles.csv").is_file()
    )
    libraries = {"shipped": shipped}
    if args.demo:
        real = [REAL_POURS / f"d{k}" for k in (3, 14, 28)]
        ready = [f for f in real if _complete(f)]
        for f in sorted(set(real) - set(ready)):
            print(f"skipping {f}: not complete yet", file=sys.stderr)
        if ready:
            libraries["real pours"] = ready
    return libraries


def _evaluate(
    config: EvaluationConfig, out: Path, backend: str, workers: int
) -> tuple[EvaluationRun, list]:
    shutil.rmtree(out, ignore_errors=True)
    run = run_evaluation(config, out, workers=workers, backend=backend, progress=False)
    return run, rows_in_order(read_rows(run.rows_path))


def _print_library(name: str, config: EvaluationConfig, rows: list, run: EvaluationRun) -> None:
    names = config.names
    versus = compare_with_single(rows, names)
    best_name, best = versus.best_single
    n = versus.instances
    ok = versus.library_passed >= best and versus.lost == 0
    print(
        f"\n## {name}: {len(names)} recordings, {n} instances ({config.grid.label} regions × "
        f"{config.instances_per_region}, seed {config.seed})"
    )
    print(
        f"time: {run.wall_s:.1f} s with {run.workers} {run.backend} worker(s), "
        f"{sum(r.plans_computed for r in rows)} candidate plans"
    )
    print(
        f"library passes every check: {versus.library_passed}/{n}; best single recording "
        f"{best_name}: {best}/{n} → library ≥ best single: {versus.library_passed >= best}"
    )
    print(
        f"first-ranked recording passes alone: {versus.first_ranked_passed}/{n}; library "
        f"failed on {versus.lost} of those (must be 0)  [{'OK' if ok else 'VIOLATED'}]"
    )
    for rec in names:
        print(f"  alone {rec}: {versus.alone[rec]}/{n}")
    cov = coverage_from_rows(rows, config.grid, names, config.confidence, config.bound)
    print(f"\nregions ({config.bound.value}, {config.confidence:.0%}):")
    print(
        f"  {'region':7} {'x [m]':13} {'y [m]':15} {'n':>3} {'pass':>4} {'p̂':>5} "
        f"{'p_low':>5}  recordings that pass (alone/used); dominant failure"
    )
    for rc in cov.regions:
        r = rc.region
        covering = ", ".join(f"{c.demonstration} {c.passed}/{c.used}" for c in rc.covering)
        print(
            f"  {r.label:7} {r.x_range[0]:.3f}–{r.x_range[1]:.3f}  "
            f"{r.y_range[0]:+.3f}–{r.y_range[1]:+.3f}  {rc.instances:3d} {rc.passed:4d} "
            f"{rc.p_hat:5.2f} {rc.p_lower:5.2f}  {covering or 'none'}; "
            f"{rc.dominant_failure or '–'}"
        )
    sel = greedy_selection(
        rows, names, config.grid, config.confidence, config.bound, config.budget.max_recordings
    )
    print(f"\ncoverage curve (greedy; certified = p_lower ≥ {sel.target:g}):")
    for s in sel.steps:
        print(
            f"  size {s.size}: mean p_lower {s.mean_p_lower:.3f}, min {s.min_p_lower:.3f}, "
            f"certified {s.certified}/{len(config.grid)}, passed {s.passed}/{n}"
            + (f"  (+{s.added})" if s.added else "")
        )
    print(f"keep {list(sel.keep)}; redo {list(sel.redo)}; drop {list(sel.drop)}")
    nxt = cov.next_demonstration
    print(
        f"next demonstration: region {nxt.region.label}, bowl at x {nxt.x_m:.3f}, "
        f"y {nxt.y_m:.3f}, yaw {nxt.yaw_rad:.3f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demo", action="store_true", help="also the real pours")
    parser.add_argument("--ray", action="store_true", help="also time the Ray backend")
    parser.add_argument("--regions", default="4x4")
    parser.add_argument("--instances-per-region", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--primary", default="tomato_soup_can")
    parser.add_argument("--passive", default="bowl")
    parser.add_argument("--out", default="build/library_bench")
    args = parser.parse_args()
    print(
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} before; containers "
        f"{args.primary} → {args.passive}"
    )
    distribution = InstanceDistribution(
        parse_container(args.primary), parse_container(args.passive)
    )
    for name, folders in _libraries(args).items():
        config = EvaluationConfig(
            demonstrations=sources_of(folders),
            distribution=distribution,
            grid=RegionGrid.parse(args.regions),
            instances_per_region=args.instances_per_region,
            seed=args.seed,
            name=name,
        )
        out = Path(args.out) / name.replace(" ", "_")
        run, rows = _evaluate(config, out / "local", "local", args.workers)
        _print_library(name, config, rows, run)
        if args.ray:
            ray_run, ray_rows = _evaluate(config, out / "ray", "ray", args.workers)
            same = [dataclasses.replace(r, time_s=0.0) for r in rows] == [
                dataclasses.replace(r, time_s=0.0) for r in ray_rows
            ]
            print(
                f"ray: {ray_run.wall_s:.1f} s with {ray_run.workers} actors (Ray start-up "
                f"included); same rows as local: {same}"
            )
        print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
