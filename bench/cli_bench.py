"""The command line's wall time on one recording, each command a new process (issue 24).

Figures beside their targets (an idle machine) and the figures before this session's work:

- ``demo inspect <folder>``, first look (an empty content cache: it prepares the recording
  and probes its quality) and second look (the values shown are read from the cache);
- ``plan <folder> --method both --out f.json`` of a new instance (the prepared recording read
  from the cache; the kernels loaded, two plans made and their playback timed by TOPP-RA) and
  of the same request again (answered from the disk cache of plan requests, app.cli.plan).

Wall time is the median over ``--repeat`` runs, the child's CPU time (user + system) beside
it; the load average before and after is printed (on a shared machine compare CPU times, and
runs of the same session). ``--compare DIR`` runs the same commands, interleaved, with
another checkout of the project first on the path (e.g. ``git archive`` of the base commit
unpacked in /tmp): before and after in one run. ``--imports`` adds ``python -X importtime``'s
top-level table of the second look and of the repeated plan; ``--phases`` where a new
instance's plan goes (imports, numba's start and kernel loads, planning, TOPP-RA), for each
tree (a tree whose ``plan`` runs the kernels interpreted, planner.resolved_rate's ``auto``,
shows their CPU time and whether numba was imported at all; ``MOTION_TRANSFER_KERNELS`` in
the environment reaches every child). numba's kernel cache is used as it is (compiled once
after an install; a checkout without one compiles for ~20 s on its first plan, which the
first warm-up run absorbs).

    python bench/cli_bench.py                                # /work/real/pour/d3
    python bench/cli_bench.py --recording assets/demonstrations/demo1_soup_can_bowl
    python bench/cli_bench.py --compare /tmp/base --imports --phases

A measurement that fails prints a one-line note; the others are still measured.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_RECORDING = Path("/work/real/pour/d3")
FALLBACK_RECORDING = ROOT / "assets" / "demonstrations" / "demo1_soup_can_bowl"
# (figure, label, target [s], before this work [s]: idle machine, real pour d3, main 52b2f4c
# as the second session of 2026-12-20 measured it, a new instance's plan main a90d6d7 as the
# third measured it; the first look as issue 24 gives it)
FIGURES = (
    ("inspect_first", "demo inspect, first look", None, "1.8–2.3"),
    ("inspect_second", "demo inspect, second look", 0.5, "0.25"),
    ("plan_new", "plan --method both --out, new instance", 1.0, "1.35"),
    ("plan_again", "plan --method both --out, same again", 1.0, "1.34"),
)


def run(tree: Path, argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU time [s] of ``motion-transfer argv`` with ``tree`` first on the path: the
    runner of bench/bench_planner.py (imported here only: it loads the planner), one run.

    Raises:
        subprocess.CalledProcessError: The command exited with a non-zero status (a plan that
            failed a check exits 1: the default recording's pass).
    """
    from bench_planner import _cli

    return _cli(argv, 1, {**env, "PYTHONPATH": str(tree)})


def measure(
    trees: dict[str, Path], recording: Path, repeat: int, work: Path
) -> dict[str, dict[str, list[tuple[float, float]]]]:
    """Every figure for every tree, the trees interleaved run by run."""
    from bench_planner import NEW_X_M  # the passive x of each run's new instance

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


# A child process that runs ``plan`` itself with timers around its phases: the imports first,
# in the order the command makes them, then the command with the planner's steps wrapped.
# numba's share is its import and the time inside each kernel's first call (the compiler
# target's start and loading the kernel from the on-disk cache), outermost calls only.
_PHASES_CODE = """
import json, sys, time
def clock():
    return time.perf_counter(), time.process_time()
start = clock()
spent, depth = {}, {}
def add(name, t0):
    t1 = clock()
    wall, cpu = spent.get(name, (0.0, 0.0))
    spent[name] = (wall + t1[0] - t0[0], cpu + t1[1] - t0[1])
def imported(name, modules):
    t0 = clock()
    for module in modules:
        __import__(module)
    add(name, t0)
def timed(owner, attr, name):
    fn = getattr(owner, attr)
    def wrapper(*args, **kwargs):
        if depth.get(name):  # an inner call (a kernel compiling the kernels it calls)
            return fn(*args, **kwargs)
        depth[name] = 1
        t0 = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            depth[name] = 0
            add(name, t0)
    setattr(owner, attr, wrapper)
imported("import numpy", ["numpy"])
imported("import app.cli (the parser's modules)", ["app.cli"])
imported("import planner.demonstration", ["planner.demonstration"])
import os, planner.resolved_rate as rr
# A tree whose plan command runs the kernels interpreted (auto or python) imports numba only if
# auto switches to the compiled kernels (scipy's BLAS loaded then); a tree that compiles them
# loads scipy's BLAS and imports numba here.
kernels = os.environ.get("MOTION_TRANSFER_KERNELS", "").strip().lower()
interpreted = hasattr(rr, "prefer_kernels") and kernels in ("", "auto", "python")
if not interpreted:
    from app.cli.startup import preload_numba_blas
    preload_numba_blas()
imported("import planner.transfer (pinocchio, coal, the planner)",
         ["planner.transfer", "planner.options", "planner.document", "planner.export"])
imported("import planner.topp (toppra)", ["planner.topp"])
if interpreted:
    timed(rr, "_compile_kernels", "auto's switch to compiled")
else:
    imported("import numba", ["numba", "numba.core.dispatcher"])
    import numba.core.dispatcher
    timed(numba.core.dispatcher.Dispatcher, "_compile_for_args", "kernels' first calls")
import planner.prepared_cache, planner.timing, planner.transfer.search
timed(planner.prepared_cache, "prepare_cached", "prepare_cached")
timed(planner.transfer.search, "plan_transfer", "plan_transfer")
planner.transfer.plan_transfer = planner.transfer.search.plan_transfer
timed(planner.timing, "time_parametrize", "TOPP-RA (time_parametrize)")
from app.cli import main
t0 = clock()
status = main(sys.argv[1:])
add("command", t0)
end = clock()
if interpreted:  # thread CPU time of the interpreted kernels under auto (no wall time kept)
    spent["kernels interpreted"] = (float("nan"), getattr(rr, "_interpreted_s", float("nan")))
    spent["numba loaded"] = (float("nan"), float("numba" in sys.modules))
print(json.dumps({"status": status, "spent": spent, "all": [end[0] - start[0], end[1] - start[1]]}))
"""
# The phases printed, in order; the command's share is what its wrapped steps leave.
_IMPORTS = (
    "import numpy",
    "import app.cli (the parser's modules)",
    "import planner.demonstration",
    "import planner.transfer (pinocchio, coal, the planner)",
    "import planner.topp (toppra)",
    "import numba",
)


def phases(tree: Path, recording: Path, work: Path) -> None:
    """Where ``plan --method both --out`` of a new instance goes, phase by phase (wall and
    CPU), in a child with ``tree`` first on the path and the prepared recording in the cache
    (as after an inspect; the kernels still load, as in any plan of a new instance)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(tree), MOTION_TRANSFER_CACHE_DIR=str(work / "phases"))
    argv = ["plan", str(recording), "--method", "both", "--out", str(work / "phases.json")]
    for x in ("0.81", "0.83"):  # the first fills the prepared recording's entry
        child = [sys.executable, "-c", _PHASES_CODE, *argv, "--x", x]
        done = subprocess.run(child, capture_output=True, text=True, cwd=tree, env=env, timeout=600)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["no output"])[-1]
            raise RuntimeError(f"exit {done.returncode}: {last}")
    got = json.loads(done.stdout.strip().splitlines()[-1])
    spent = {k: (float(w), float(c)) for k, (w, c) in got["spent"].items()}
    interpreted = spent.pop("kernels interpreted", None)
    numba_loaded = spent.pop("numba loaded", (0.0, 1.0))[1] > 0

    def minus(a: tuple[float, float], *others: tuple[float, float]) -> tuple[float, float]:
        return a[0] - sum(o[0] for o in others), a[1] - sum(o[1] for o in others)

    none = (0.0, 0.0)
    kernels = spent.get("kernels' first calls", none)
    prepare, plans = spent.get("prepare_cached", none), spent.get("plan_transfer", none)
    topp = spent.get("TOPP-RA (time_parametrize)", none)
    switch = spent.get("auto's switch to compiled", none)  # inside plan_transfer
    rows = [(name, spent.get(name, none)) for name in _IMPORTS]
    rows += [
        ("prepare_cached (read from the disk cache)", prepare),
        ("the kernels' first calls (numba's target, cache loads)", kernels),
        ("plan_transfer × 2 without the kernels' first calls", minus(plans, kernels, switch)),
        ("TOPP-RA × 2 (time_parametrize)", topp),
        ("the rest of the command", minus(spent.get("command", none), prepare, plans, topp)),
    ]
    if interpreted is not None:  # a tree that runs them interpreted (see _PHASES_CODE)
        rows.insert(-3, ("auto's switch to compiled (numba's import), if any", switch))
        rows.append(("  of plan_transfer: the kernels interpreted (auto)", interpreted))
    print(f"where a new instance's plan goes ({tree}, load {os.getloadavg()[0]:.2f}):")
    for name, (wall, cpu) in rows:
        walls = "      — ms" if math.isnan(wall) else f"{1000 * wall:7.0f} ms"
        print(f"    {walls} wall {1000 * cpu:7.0f} ms CPU  {name}")
    print(f"    numba imported: {'yes' if numba_loaded else 'no'}")
    wall, cpu = got["all"]
    print(
        f"    {1000 * wall:7.0f} ms wall {1000 * cpu:7.0f} ms CPU  all but the interpreter's start"
    )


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
    parser.add_argument(
        "--phases", action="store_true", help="where a new instance's plan goes, phase by phase"
    )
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
        if args.phases:
            for name, tree in trees.items():
                try:
                    phases(tree, recording, work / name)
                except Exception as exc:
                    print(f"note: {name}: phases not measured: {type(exc).__name__}: {exc}")
    print(f"load at the end {os.getloadavg()}")


if __name__ == "__main__":
    main()
