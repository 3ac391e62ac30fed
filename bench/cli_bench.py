"""The command line's wall time on one recording, each command a new process (issue 24).

Figures beside their targets (an idle machine) and the figures before this work:

- ``demo inspect <folder>``, first look (an empty content cache: it prepares the recording
  and probes its quality) and second look (the values shown are read from the cache);
- ``plan <folder> --method both --out f.json`` of a new instance (the recording prepared,
  the two plans' playback timed: TOPP-RA and its scipy imports) and of the same instance
  again (planned again, the timing read from the cache).

Wall time is the median over ``--repeat`` runs, the child's CPU time (user + system) beside
it; the load average before and after is printed (on a shared machine compare CPU times, and
runs of the same session). ``--compare DIR`` runs the same commands, interleaved, with
another checkout of the project first on the path (e.g. ``git archive`` of the base commit
unpacked in /tmp): before and after in one run. ``--imports`` adds ``python -X importtime``'s
top-level table of the second look and of the repeated plan. numba's kernel cache is used as
it is (compiled once after an install; a checkout without one compiles for ~20 s on its first
plan, which the first warm-up run absorbs).

    python bench/cli_bench.py                                # /work/real/pour/d3
    python bench/cli_bench.py --recording assets/demonstrations/demo1_soup_can_bowl
    python bench/cli_bench.py --compare /tmp/base --imports

A measurement that fails prints a one-line note; the others are still measured.
"""

from __future__ import annotations

import argparse
import functools
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_RECORDING = Path("/work/real/pour/d3")
FALLBACK_RECORDING = ROOT / "assets" / "demonstrations" / "demo1_soup_can_bowl"
# (figure, label, target [s], before this work [s]: idle machine, 2026-12-20 and issue 24)
FIGURES = (
    ("inspect_first", "demo inspect, first look", None, "1.8–2.3"),
    ("inspect_second", "demo inspect, second look", 0.5, "0.70–0.99"),
    ("plan_new", "plan --method both --out, new instance", 1.0, "2.54"),
    ("plan_again", "plan --method both --out, same again", 1.0, "2.54"),
)
# Passive x positions of the "new instance" plans, one per run (inside the lab's workspace).
NEW_X_M = (0.80, 0.82, 0.84, 0.86, 0.88, 0.90, 0.92, 0.94, 0.96, 0.98)


def run(tree: Path, argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU time [s] of ``python -m app.cli argv`` with ``tree`` first on the path."""
    code = "import sys; from app.cli import main; sys.exit(main(sys.argv[1:]))"
    full = {**env, "PYTHONPATH": str(tree)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", code, *argv],
        capture_output=True,
        text=True,
        cwd=tree,
        env=full,
        timeout=600,
    )
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):  # 1: a plan that failed a check is still a plan
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"exit {done.returncode}: {last}")
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu


def measure(
    trees: dict[str, Path], recording: Path, repeat: int, work: Path
) -> dict[str, dict[str, list[tuple[float, float]]]]:
    """Every figure for every tree, the trees interleaved run by run."""
    base_env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    results: dict[str, dict[str, list[tuple[float, float]]]] = {
        name: {f[0]: [] for f in FIGURES} for name in trees
    }
    inspect = ["demo", "inspect", str(recording)]
    for name, tree in trees.items():  # warm-up: numba's kernel cache of each tree
        env = {**base_env, "MOTION_TRANSFER_CACHE_DIR": str(work / name / "warm")}
        attempt(f"{name}: warm-up", functools.partial(run, tree, inspect, env))
    for k in range(repeat):
        for name, tree in trees.items():
            cold = {**base_env, "MOTION_TRANSFER_CACHE_DIR": str(work / name / f"cold{k}")}
            warm = {**base_env, "MOTION_TRANSFER_CACHE_DIR": str(work / name / "warm")}
            out = str(work / name / "f.json")
            plan = ["plan", str(recording), "--method", "both", "--out", out]
            new = [*plan, "--x", f"{NEW_X_M[k % len(NEW_X_M)]:.2f}"]
            steps: list[tuple[str, list[str], dict[str, str]]] = [
                ("inspect_first", inspect, cold),
                ("inspect_second", inspect, warm),
                ("plan_new", new, warm),
            ]
            if k == 0:  # the repeated plan's instance, planned once before it is timed
                attempt(f"{name}: plan", functools.partial(run, tree, plan, warm))
            steps.append(("plan_again", plan, warm))
            for figure, argv, env in steps:
                got = attempt(f"{name}: {figure}", functools.partial(run, tree, argv, env))
                if got is not None:
                    results[name][figure].append(got)
    return results


def attempt(what: str, fn: Callable[[], tuple[float, float]]) -> tuple[float, float] | None:
    try:
        return fn()
    except Exception as exc:  # a failed measurement is a note; the others go on
        print(f"note: {what} not measured: {type(exc).__name__}: {exc}")
        return None


def report(results: dict[str, dict[str, list[tuple[float, float]]]]) -> None:
    names = list(results)
    head = f"{'figure':<42}" + "".join(f"{n + ' wall (CPU)':>24}" for n in names)
    print(head + f"{'target':>9}{'before':>12}")
    for figure, label, target, before in FIGURES:
        cells = []
        for name in names:
            runs = results[name][figure]
            if runs:
                wall = statistics.median(w for w, _ in runs)
                cpu = statistics.median(c for _, c in runs)
                cells.append(f"{wall:.2f} s ({cpu:.2f} s)")
            else:
                cells.append("—")
        goal = f"≤ {target:.1f} s" if target is not None else "—"
        print(f"{label:<42}" + "".join(f"{c:>24}" for c in cells) + f"{goal:>9}{before:>10} s")


def import_table(tree: Path, argv: list[str], env: dict[str, str], top: int = 12) -> None:
    """``python -X importtime``'s top-level imports by cumulative time, and the totals of the
    heavy packages (self time of the package and its submodules)."""
    code = "import sys; from app.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", code, *argv],
        capture_output=True,
        text=True,
        cwd=tree,
        env={**env, "PYTHONPATH": str(tree)},
        timeout=600,
    )
    rows = []
    for line in done.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
        if m:
            rows.append((int(m[1]), int(m[2]), len(m[3]), m[4]))
    tops = sorted((r for r in rows if r[2] == 1), key=lambda r: -r[1])
    print(f"  imports, all top-level: {sum(r[1] for r in tops) / 1000:.0f} ms")
    for r in tops[:top]:
        print(f"    {r[1] / 1000:7.1f} ms  {r[3]}")
    packages = ("numpy", "pinocchio", "pydantic", "numba", "llvmlite", "scipy", "toppra", "fcl")
    totals = []
    for package in packages:
        ms = sum(r[0] for r in rows if r[3] == package or r[3].startswith(package + "."))
        totals.append(f"{package} {ms / 1000:.0f}" if ms else f"{package} —")
    print("    self time by package [ms]: " + ", ".join(totals))


def imports(trees: dict[str, Path], recording: Path, work: Path) -> None:
    base_env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for name, tree in trees.items():
        env = {**base_env, "MOTION_TRANSFER_CACHE_DIR": str(work / name / "warm")}
        out = str(work / name / "f.json")
        for label, argv in (
            ("demo inspect, second look", ["demo", "inspect", str(recording)]),
            ("plan, same again", ["plan", str(recording), "--method", "both", "--out", out]),
        ):
            print(f"{name}: {label}")
            try:
                import_table(tree, argv, env)
            except Exception as exc:
                print(f"note: {name}: {label}: import times not measured: {exc}")


def notes(trees: dict[str, Path]) -> None:
    """What makes these figures differ between machines and runs."""
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print(
            "note: PYTHONDONTWRITEBYTECODE is set: a tree without __pycache__/*.pyc compiles "
            "its sources in every process (python -m compileall app planner once to measure "
            "what an installed package costs)"
        )
    for name, tree in trees.items():
        if not any((tree / "planner" / "__pycache__").glob("*.pyc")):
            print(f"note: {name} ({tree}) has no .pyc of planner/: its sources are compiled")
    if "OPENBLAS_NUM_THREADS" in os.environ:
        print(f"note: OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']} is set")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recording", type=Path, default=None, help="demonstration folder")
    parser.add_argument("--repeat", type=int, default=5, help="runs per figure (median)")
    parser.add_argument("--compare", type=Path, default=None, help="another checkout")
    parser.add_argument("--imports", action="store_true", help="python -X importtime tables")
    args = parser.parse_args()
    recording = args.recording
    if recording is None:
        recording = DEFAULT_RECORDING if DEFAULT_RECORDING.is_dir() else FALLBACK_RECORDING
    if not (recording / "joint_angles.csv").is_file():
        print(f"note: {recording} has no joint_angles.csv; using {FALLBACK_RECORDING}")
        recording = FALLBACK_RECORDING
    trees = {"this": ROOT}
    if args.compare is not None:
        if (args.compare / "app" / "cli").is_dir():
            trees["compare"] = args.compare.resolve()
        else:
            print(f"note: {args.compare} is not a checkout of the project; not compared")
    print(f"recording {recording}; {args.repeat} runs per figure; load {os.getloadavg()}")
    notes(trees)
    with tempfile.TemporaryDirectory(prefix="cli-bench-") as tmp:
        work = Path(tmp)
        results = measure(trees, recording, max(1, args.repeat), work)
        report(results)
        if args.imports:
            imports(trees, recording, work)
    print(f"load at the end {os.getloadavg()}")


if __name__ == "__main__":
    main()
