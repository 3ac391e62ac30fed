"""Planner benchmarks: the figures of issue 24 beside their targets and the previous figures
(``bench/baseline.json``), with the kinematics cost measured in the same run and a per-plan
profile of where the time goes.

Instances are the kind the lab's planner is compared on: every recording (the shipped
demonstrations #1–#4 by default, or ``--recordings DIR``: a demonstration folder or a folder of
them, e.g. real recordings) × the same ``--poses`` bowl poses (seeded, uniform over the lab's
table area, yaw in [-45°, 45°]), each recording's own containers, its recorded start. Plan
times are the thread's CPU time; batch, study and CLI figures are wall time (the CLI's CPU
time beside it). On a shared machine compare ratios measured in the same run (iteration /
kinematics), not absolute figures across runs; the targets hold on an idle machine.

    make bench                                       # shipped demonstrations #1–#4
    make bench BENCH_ARGS="--recordings /work/real/pour"   # real recordings
    make bench BENCH_ARGS="--study"                  # and the whole paper study (minutes)
    make bench BENCH_ARGS="--study-instances 2"      # and a reduced one (2 instances per n)
    python bench/bench_planner.py --write-baseline   # store this run as the new previous figures

A figure that cannot be measured (a missing recording, a crashed worker pool, a broken
baseline file) prints a one-line note and the others are still measured and reported.

Figures, not assertions. kinlib (the lab's C++ planner) is measured outside the project (its
code has no licence); its planning-only median on the same kind of instances is
:data:`KINLIB_PLAN_MS`, from which two targets derive.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import planner.checks
import planner.collision
import planner.motion
import planner.tasks.pour
import planner.transfer.search
from planner.batch import BatchPlanner
from planner.checks import approach_clearance, check_path
from planner.containers import Container
from planner.data import DEMONSTRATIONS_DIR as DEMOS
from planner.demonstration import read_demonstration
from planner.motion import plan_through_poses
from planner.presets import load_presets
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, load_left_arm
from planner.transfer import (
    Method,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
    prepare_demonstration,
    transfer_guiding_poses,
)

BASELINE = Path(__file__).resolve().with_name("baseline.json")
ROOT = Path(__file__).resolve().parents[1]
_PRIMARIES = ("tomato_soup_can", "master_chef_can", "chips_can", "sugar_box", "potted_meat_can")
_PASSIVES = ("bowl", "plate", "skillet", "pitcher")
SHIPPED = ("demo1_*", "demo2_*", "demo3_*", "demo4_*")  # the shipped pours
KINLIB_PLAN_MS = 2.18  # kinlib's median plan, planning only (issue 24: 2.17–2.19 ms)

# (key, label, unit, target as text, digits): the figures of issue 24, in its order.
HEADLINE: tuple[tuple[str, str, str, str, int], ...] = (
    ("plan_ms", "median plan, planning only", "ms", f"≤ {0.6 * KINLIB_PLAN_MS:.2f}", 2),
    ("full_ms", "median plan with every check", "ms", f"≤ {KINLIB_PLAN_MS:.2f}", 2),
    ("pooled_iteration_us", "planning time per iteration, pooled", "µs", "—", 1),
    ("iteration_us", "one resolved-rate iteration alone", "µs", "—", 2),
    ("kinematics_us", "kinematics it needs (FK + Jacobian), same run", "µs", "—", 2),
    ("iteration_over_kinematics", "iteration / kinematics", "×", "—", 2),
    ("iterations_per_plan", "iterations per plan (mean)", "", "—", 1),
    ("reached_fraction", "reached the goal", "", "—", 3),
    ("passed_fraction", "passed every check", "", "—", 3),
    ("batch_plans_per_s", "batch: full plans/s on 2 processes", "/s", "≥ 1000", 0),
    ("study_s", "paper's study (6 400 counted plans), wall", "s", "≤ 30", 1),
    ("inspect_s", "demo inspect <recording>, second look, wall", "s", "≤ 0.5", 2),
    ("inspect_first_s", "demo inspect <recording>, first look, wall", "s", "—", 2),
    ("plan_cli_s", "plan <rec> --method both --out, new instance", "s", "≤ 1.0", 2),
    ("plan_again_s", "plan <rec> …, the same request again (cached)", "s", "≤ 1.0", 2),
)
# Passive x positions of the command line's "new instance" plans, one per run (inside the
# lab's workspace): each run plans and times an instance no run before it asked for.
NEW_X_M = (0.80, 0.82, 0.84, 0.86, 0.88, 0.90, 0.92, 0.94, 0.96, 0.98)


def recording_folders(dirs: list[Path] | None) -> list[Path]:
    """The recordings to plan from: each of ``dirs`` that is a demonstration folder, and the
    demonstration folders inside the others; the shipped #1–#4 when none are given."""
    if not dirs:
        return [p for pattern in SHIPPED for p in sorted(DEMOS.glob(pattern)) if p.is_dir()]
    found: list[Path] = []
    for d in dirs:
        if (d / "joint_angles.csv").is_file():
            found.append(d)
        else:
            found += sorted(p.parent for p in d.glob("*/joint_angles.csv"))
    if not found:
        raise SystemExit(f"no demonstration folder (with joint_angles.csv) in {dirs}")
    return found


def bowl_poses(count: int, seed: int) -> list[tuple[float, float, float]]:
    """``count`` passive poses (x, y, yaw) [m, m, rad] over the lab's table area."""
    rng = np.random.default_rng(seed)
    return [
        (
            float(rng.uniform(*PASSIVE_WORKSPACE_X_M)),
            float(rng.uniform(*PASSIVE_WORKSPACE_Y_M)),
            float(np.radians(rng.uniform(-45.0, 45.0))),
        )
        for _ in range(count)
    ]


def instances(count: int, seed: int) -> list[TaskInstance]:
    """Preset containers (five primaries × four passives) at seeded poses: the batch's set."""
    presets = load_presets()
    return [
        TaskInstance.on_table(
            presets[_PRIMARIES[i % len(_PRIMARIES)]].container,
            presets[_PASSIVES[(i // len(_PRIMARIES)) % len(_PASSIVES)]].container,
            x,
            y,
            yaw,
        )
        for i, (x, y, yaw) in enumerate(bowl_poses(count, seed))
    ]


def _kinematics_us(Q: np.ndarray, repeat: int = 5) -> float:
    """FK + frame Jacobian from Python, the least an iteration must call, per configuration."""
    arm = load_left_arm()
    m = arm.model
    d = m.createData()
    tool = m.getFrameId("left_gripper")
    lwa = pin.LOCAL_WORLD_ALIGNED

    def run() -> None:
        for q in Q:
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacement(m, d, tool)
            pin.getFrameJacobian(m, d, tool, lwa)

    best = []
    for _ in range(repeat):
        start = time.thread_time()
        run()
        best.append((time.thread_time() - start) / len(Q))
    return 1e6 * statistics.median(best)


def _goals(prepared: PreparedDemonstration, T_world_gripper: np.ndarray) -> np.ndarray:
    """The first candidate's goals, as :func:`plan_transfer` plans them."""
    if prepared.guiding.rows[0] == 0 and len(T_world_gripper) > 1:
        return T_world_gripper[1:]
    return T_world_gripper


class Profile:
    """Thread CPU time of a full plan's parts, summed over plans: the kinematic planning
    (resolved-rate iterations and re-routing, :func:`planner.motion.plan_through_poses`;
    the re-routing, its approach checks included, apart too),
    the checks (:func:`planner.checks.check_path`) and, within them, the collision geometry
    (:class:`planner.collision.PairChecker`'s colliders, their hulls and spheres built when a
    prefilter first needs them, and the BVHs with their cavity outlines, built on the first
    FCL query of a container not seen before); the transfer
    set-up (C-frames, lips, transferred poses, candidates) is the rest. With more than one
    run per plan the first is left out (a warm process, as a batch worker is)."""

    PARTS = ("total", "planning", "rerouting", "checks", "geometry")

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(self.PARTS, 0.0)

    def _timed(self, part: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            started = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[part] += time.thread_time() - started

        return timed

    @contextlib.contextmanager
    def active(self) -> Iterator[None]:
        """Time the parts while inside (the planner's module names patched, then restored)."""
        patches = (
            (planner.transfer.search, "plan_through_poses", "planning"),
            (planner.motion, "_reroute", "rerouting"),  # within planning, approach checks too
            (planner.tasks.pour, "check_path", "checks"),
            (planner.checks, "PairChecker", "geometry"),
            (planner.collision, "_bvh_model", "geometry"),
            # the hull (rim polygon) and sphere (rim radius), built when a prefilter needs them
            (planner.collision, "_hull_points", "geometry"),
            (planner.collision, "_sphere", "geometry"),
        )
        saved = [(module, name, getattr(module, name)) for module, name, _ in patches]
        for module, name, part in patches:
            setattr(module, name, self._timed(part, getattr(module, name)))
        try:
            yield
        finally:
            for module, name, fn in saved:
                setattr(module, name, fn)


def bench_recording(
    folder: Path, poses: list[tuple[float, float, float]], repeat: int, profile: Profile
) -> tuple[dict[str, Any], np.ndarray]:
    """Planning alone, with one candidate's checks, and full plans of one recording at
    ``poses``; every time the fastest of ``repeat`` runs (thread CPU)."""
    arm = load_left_arm()
    demo = read_demonstration(folder)
    started = time.thread_time()
    prepared = prepare_demonstration(demo)
    prepare_s = time.thread_time() - started
    task = demo.task
    insts = [TaskInstance.on_table(task.primary, task.passive, x, y, w) for x, y, w in poses]
    opt = TransferOptions()
    direct_motion = replace(opt.motion, reroute_attempts=0)
    plan_s, checks_s, full_s, screws_s, rows = [], [], [], [], []
    iterations = full_iterations = reached = passed = 0
    for inst in insts:
        best = [np.inf] * 4
        for rep in range(repeat):
            started = time.thread_time()
            moved = transfer_guiding_poses(prepared, inst, Method.CFRAME)
            goals = _goals(prepared, moved.T_world_gripper)
            T_passive = np.asarray(inst.T_world_passive)
            clearance = approach_clearance(
                inst.primary, inst.passive, T_passive, moved.T_gripper_primary, opt.checks
            )
            path = plan_through_poses(arm, prepared.q_start, goals, opt.motion, clearance)
            best[0] = min(best[0], time.thread_time() - started)
            started = time.thread_time()
            check_path(
                path.T_world_gripper @ moved.T_gripper_primary,
                moved.T_primary_cframe,
                inst.primary,
                inst.passive,
                T_passive,
                opt.checks,
            )
            best[1] = min(best[1], time.thread_time() - started)
            # The resolved-rate loop alone (no re-routing: every iteration is counted).
            started = time.thread_time()
            direct = plan_through_poses(arm, prepared.q_start, goals, direct_motion)
            best[2] = min(best[2], time.thread_time() - started)
            # The profile leaves out the first run (unless it is the only one): a process's
            # first re-route imports scipy.optimize (~0.2–0.5 s), which is no plan's cost.
            profiled = rep > 0 or repeat == 1
            with profile.active() if profiled else contextlib.nullcontext():
                started = time.thread_time()
                report = plan_transfer(prepared, inst, Method.CFRAME).report
                elapsed = time.thread_time() - started
                if profiled:
                    profile.seconds["total"] += elapsed
                best[3] = min(best[3], elapsed)
        plan_s.append(best[0])
        checks_s.append(best[0] + best[1])
        screws_s.append(best[2])
        full_s.append(best[3])
        iterations += direct.iterations
        full_iterations += report.iterations
        reached += report.reached_goal
        passed += report.passed
        rows.append(path.q)
    figures = {
        "plans": len(insts),
        "prepare_ms": 1e3 * prepare_s,
        "plan_s": plan_s,
        "plan_checked_s": checks_s,
        "full_s": full_s,
        "screws_s": float(sum(screws_s)),
        "iterations": iterations,
        "full_iterations": full_iterations,
        "reached": reached,
        "passed": passed,
    }
    return figures, np.concatenate(rows)


def bench_new_geometry(count: int, seed: int) -> float:
    """Collision geometry of a container never seen before (collider, then the cavity
    outline, cup mesh and BVH that its first FCL query builds) [ms each, thread CPU], as the
    study meets one per instance (most checkers never ask FCL, so never build the BVH)."""
    from planner.collision import PairChecker

    rng = np.random.default_rng(seed)
    spent = 0.0
    for _ in range(count):
        primary = Container(
            float(rng.uniform(0.02, 0.05)), float(rng.uniform(0.02, 0.05)), 2.0, 0.1
        )
        passive = Container(
            float(rng.uniform(0.05, 0.12)),
            float(rng.uniform(0.05, 0.12)),
            float(rng.choice([0.5, 1.0, 2.0, 4.0, 8.0])),
            float(rng.uniform(0.03, 0.1)),
        )
        started = time.thread_time()
        pair = PairChecker(primary, passive, np.eye(4))
        pair.primary.object, pair.passive.object  # noqa: B018 - built on first use
        spent += time.thread_time() - started
    return 1e3 * spent / (2 * count)


def bench_batch(prepared: PreparedDemonstration, count: int, workers: int) -> dict[str, float]:
    """Full plans (candidate search and checks) per second of one recording, ``workers``
    processes; both methods as the study plans them. The figure is a warm pool's (the second
    pass over the instances: every worker has started and built the collision geometry of
    the 20 container pairs, as in a feasibility map or a library evaluation after its first
    plans); the first pass's is ``first_pass_plans_per_s`` (a worker's start-up — imports,
    kernels — runs while the other already plans, so it is in there too)."""
    insts = instances(count, 7)
    rates = []
    with BatchPlanner(prepared, workers=workers) as planner:
        planner.plan(insts[: 2 * workers])  # the workers started
        for _ in range(2):
            started = time.perf_counter()
            planner.plan(insts, Method.CFRAME)
            planner.plan(insts, Method.BASELINE)
            rates.append(2 * count / (time.perf_counter() - started))
    return {
        "plans": 2 * count,
        "workers": workers,
        "plans_per_s": rates[1],
        "first_pass_plans_per_s": rates[0],
    }


def _cli(argv: list[str], repeat: int, env: dict[str, str]) -> tuple[float, float]:
    """Median wall time and median CPU time (user + system of the child) of a CLI command."""
    exe = (
        shutil.which("motion-transfer", path=str(Path(sys.executable).parent)) or "motion-transfer"
    )
    walls, cpus = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        subprocess.run([exe, *argv], check=True, capture_output=True, cwd=ROOT, env=env)
        walls.append(time.perf_counter() - started)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def bench_cli(recording: Path, repeat: int) -> dict[str, float]:
    """The command line on one recording, each a new process: ``--help``; ``demo inspect``
    with an empty prepared-recording cache (first look) and again (second look); ``plan …
    --method both --out f.json`` with the prepared recording cached, each run a new instance
    (another passive x: planned and timed afresh), then one request again (answered from the
    plan requests' cache, app.cli.plan). numba's kernel cache stays as it is (compiled once
    after an install)."""
    import tempfile

    figures: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "MOTION_TRANSFER_CACHE_DIR": str(Path(tmp) / "cache")}
        figures["help_s"], figures["help_cpu_s"] = _cli(["--help"], repeat, env)
        inspect = ["demo", "inspect", str(recording)]
        cold_wall, cold_cpu = [], []
        for k in range(repeat):
            env_cold = {**env, "MOTION_TRANSFER_CACHE_DIR": str(Path(tmp) / f"cold{k}")}
            wall, cpu = _cli(inspect, 1, env_cold)
            cold_wall.append(wall)
            cold_cpu.append(cpu)
        figures["inspect_first_s"] = statistics.median(cold_wall)
        figures["inspect_first_cpu_s"] = statistics.median(cold_cpu)
        _cli(inspect, 1, env)  # fills the cache
        figures["inspect_s"], figures["inspect_cpu_s"] = _cli(inspect, repeat, env)
        plan = ["plan", str(recording), "--method", "both", "--out", str(Path(tmp) / "f.json")]
        new = [
            _cli([*plan, "--x", f"{NEW_X_M[k % len(NEW_X_M)]:.2f}"], 1, env) for k in range(repeat)
        ]
        figures["plan_s"] = statistics.median(w for w, _ in new)
        figures["plan_cpu_s"] = statistics.median(c for _, c in new)
        _cli(plan, 1, env)  # fills the plan requests' cache
        figures["plan_again_s"], figures["plan_again_cpu_s"] = _cli(plan, repeat, env)
    return figures


def bench_study(workers: int, instances_per_n: int | None = None) -> dict[str, float]:
    """The paper's study (``make study``: assets/experiments/paper.json) from an empty file;
    ``instances_per_n`` plans a reduced study (the same config with fewer instances per n).
    Wall time and the CPU time of this process and its workers."""
    import tempfile

    from planner.study import run_experiment
    from planner.study.resolved import study_from_dict

    path = ROOT / "assets" / "experiments" / "paper.json"
    config = json.loads(path.read_text(encoding="utf-8"))
    if instances_per_n is not None:
        config["instances_per_n"] = instances_per_n
    study = study_from_dict(config, source=str(path), base_dir=path.parent)
    before = [resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    with tempfile.TemporaryDirectory() as tmp:
        summary = run_experiment(study, Path(tmp) / "results.csv", workers=workers, progress=False)
    after = [resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    cpu_s = sum(
        a.ru_utime + a.ru_stime - b.ru_utime - b.ru_stime
        for a, b in zip(after, before, strict=True)
    )
    return {
        "plans": summary.plans,
        "instances_per_n": int(config["instances_per_n"]),
        "wall_s": summary.wall_s,
        "cpu_s": cpu_s,
        "plans_per_s": summary.plans / summary.wall_s,
        "plans_per_cpu_s": summary.plans / cpu_s if cpu_s > 0 else float("nan"),
        "workers": workers,
    }


def bench_kernel_iteration(folders: list[Path], poses: list[tuple[float, float, float]]) -> float:
    """Thread CPU per resolved-rate iteration inside the compiled screws
    (:func:`planner.resolved_rate.track_screws`, its kinematics included) over the direct
    plans of every recording at ``poses`` [µs]: the iteration without the Python around it,
    to set beside the kinematics it replaced (pinocchio's FK + Jacobian from Python)."""
    import planner.resolved_rate as rr

    arm, kernel, spent = load_left_arm(), rr.track_screws, [0.0, 0]
    direct = replace(TransferOptions().motion, reroute_attempts=0)

    def timed(*args: Any) -> Any:
        started = time.thread_time()
        run, rows = kernel(*args)
        spent[0] += time.thread_time() - started
        spent[1] += rows - 1  # every row after the start is an iteration
        return run, rows

    rr.track_screws = timed
    try:
        for folder in folders:
            prepared = _prepared(folder)
            task = prepared.demo.task
            for x, y, yaw in poses:
                inst = TaskInstance.on_table(task.primary, task.passive, x, y, yaw)
                moved = transfer_guiding_poses(prepared, inst, Method.CFRAME)
                goals = _goals(prepared, moved.T_world_gripper)
                plan_through_poses(arm, prepared.q_start, goals, direct)
    finally:
        rr.track_screws = kernel
    return 1e6 * spent[0] / max(1, spent[1])


def attempt(what: str, fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)``, or ``None`` with a one-line note when it fails: one failed figure must
    not cost the others (the bench is run unattended on an idle machine)."""
    try:
        return fn(*args)
    except (Exception, SystemExit) as exc:  # any failure is a note, never a traceback
        message = " ".join(str(exc).split())[:300]
        print(f"note: {what} not measured ({type(exc).__name__}: {message})", flush=True)
        return None


def _median_ms(seconds: list[float]) -> float:
    return 1e3 * float(np.median(seconds)) if seconds else float("nan")


def headline(per: dict[str, dict[str, Any]], kinematics_us: float) -> dict[str, float]:
    """The issue's figures pooled over every recording's plans."""
    plan = [t for f in per.values() for t in f["plan_s"]]
    full = [t for f in per.values() for t in f["full_s"]]
    plans = len(plan)
    iterations = sum(f["iterations"] for f in per.values())
    iteration_us = 1e6 * sum(f["screws_s"] for f in per.values()) / max(1, iterations)
    return {
        "plans": plans,
        "plan_ms": _median_ms(plan),
        "plan_checked_ms": _median_ms([t for f in per.values() for t in f["plan_checked_s"]]),
        "full_ms": _median_ms(full),
        "pooled_iteration_us": 1e6 * sum(plan) / max(1, iterations),
        "iteration_us": iteration_us,
        "kinematics_us": kinematics_us,
        "iteration_over_kinematics": iteration_us / kinematics_us,
        "iterations": iterations,
        "iterations_per_plan": iterations / max(1, plans),
        "reached_fraction": sum(f["reached"] for f in per.values()) / max(1, plans),
        "passed_fraction": sum(f["passed"] for f in per.values()) / max(1, plans),
    }


def _text(value: float | None, unit: str, digits: int) -> str:
    if value is None or not np.isfinite(value):
        return "—"
    return f"{value:.{digits}f} {unit}".rstrip()


def report(figures: dict[str, Any], base: dict[str, Any] | None) -> None:
    """Each figure beside its target and the previous figure, then per recording and the
    per-plan profile."""
    now, before = figures["headline"], (base or {}).get("headline", {})
    print(f"\n{'figure (issue 24)':<48}{'now':>12}{'target':>12}{'previous':>12}")
    for key, label, unit, target, digits in HEADLINE:
        if key not in now:
            continue
        previous = before.get(key)
        print(
            f"{label:<48}{_text(now[key], unit, digits):>12}"
            f"{target if target == '—' else f'{target} {unit}'.rstrip():>12}"
            f"{_text(previous, unit, digits):>12}"
        )
    if not figures["recordings"]:
        print("  (no recording planned: see the notes above)")
        return
    print(
        f"  ({now['plans']} plans: {len(figures['recordings'])} recordings × "
        f"{figures['poses']} bowl poses, C-frame method; plan + one candidate's checks "
        f"{now['plan_checked_ms']:.2f} ms median; new container's collision geometry "
        f"{figures['new_geometry_ms']:.1f} ms each)"
    )
    if "batch" in figures:
        b = figures["batch"]
        print(
            f"  (batch: {b['plans']} plans of the preset pairs, {b['workers']} processes, warm "
            f"pool; the first pass, with the workers' start-up and the pairs' geometry, "
            f"{b.get('first_pass_plans_per_s', float('nan')):.0f} plans/s)"
        )
    if "cli" in figures:
        c = figures["cli"]
        print(
            f"  (CLI CPU time: inspect second look {c['inspect_cpu_s']:.2f} s, first look "
            f"{c['inspect_first_cpu_s']:.2f} s, plan {c['plan_cpu_s']:.2f} s, again "
            f"{c['plan_again_cpu_s']:.2f} s, --help "
            f"{c['help_cpu_s']:.2f} s; recording {figures['cli_recording']})"
        )
    print(f"\n{'recording':<36}{'prepare':>9}{'plan':>8}{'+checks':>9}{'full':>8}  reached/passed")
    for name, f in figures["recordings"].items():
        print(
            f"{name[:35]:<36}{f['prepare_ms']:7.1f}ms{_median_ms(f['plan_s']):6.2f}ms"
            f"{_median_ms(f['plan_checked_s']):7.2f}ms{_median_ms(f['full_s']):6.2f}ms"
            f"  {f['reached']}/{f['passed']} of {f['plans']}"
        )
    if "study" in figures:
        st = figures["study"]
        print(
            f"\npaper's study ({st['instances_per_n']} instances per n, {st['workers']} workers): "
            f"{st['plans']} plans in {st['wall_s']:.1f} s wall ({st['plans_per_s']:.1f} plans/s), "
            f"{st['cpu_s']:.1f} s CPU ({st['plans_per_cpu_s']:.1f} plans per CPU second)"
        )
    p = figures["profile_ms"]
    print(
        "\nwhere a full plan's time goes (mean per plan, thread CPU; with --repeat > 1 "
        "each plan's first run left out)"
    )
    for key, label in (
        ("total", "full plan (plan_transfer)"),
        ("setup", "  transfer set-up (C-frames, lips, poses, candidates)"),
        ("planning", "  kinematic planning (resolved-rate iterations, re-routing)"),
        ("rerouting", "    of which re-routing (approach checks included)"),
        ("checks", "  checks (swept collisions, tilt, pour)"),
        ("geometry", "    of which collision geometry set-up"),
    ):
        value, total = p.get(key, 0.0), p.get("total", 0.0)
        share = 100 * value / total if total else 0.0
        print(f"  {label:<62}{value:7.3f} ms {share:5.1f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--recordings",
        type=Path,
        action="append",
        help="a demonstration folder, or a folder of them (repeatable); default: shipped #1–#4",
    )
    parser.add_argument("--poses", type=int, default=20, help="bowl poses per recording")
    parser.add_argument("--repeat", type=int, default=2, help="runs per plan, the fastest kept")
    parser.add_argument("--batch-instances", type=int, default=300)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cli-repeat", type=int, default=3)
    parser.add_argument("--no-batch", action="store_true")
    parser.add_argument("--no-cli", action="store_true")
    parser.add_argument(
        "--study", action="store_true", help="also run the paper's study (minutes) and time it"
    )
    parser.add_argument(
        "--study-instances",
        type=int,
        metavar="N",
        help="also run a reduced paper study (the same config, N instances per n) and time it",
    )
    parser.add_argument("--write-baseline", action="store_true", help=f"store as {BASELINE.name}")
    parser.add_argument("--json", type=Path, help="also write this run's figures here")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    print(
        f"numpy {np.__version__}, pinocchio {pin.__version__}; {os.cpu_count()} CPUs, "
        f"load average {load:.1f} before (a shared machine flattens every figure)"
    )
    folders = attempt("the recordings", recording_folders, args.recordings) or []
    poses = bowl_poses(args.poses, 24)
    profile = Profile()
    per: dict[str, dict[str, Any]] = {}
    all_q = []
    for folder in folders:
        measured = attempt(
            f"recording {folder}", bench_recording, folder, poses, args.repeat, profile
        )
        if measured is not None:
            per[str(folder.name)] = measured[0]
            all_q.append(measured[1])
    kinematics_us = float("nan")
    if all_q:
        rng = np.random.default_rng(0)
        Q = np.concatenate(all_q)
        Q = Q[rng.choice(len(Q), size=min(len(Q), 20000), replace=False)]
        kinematics_us = attempt("the kinematics", _kinematics_us, np.ascontiguousarray(Q))
    now = headline(per, kinematics_us if kinematics_us is not None else float("nan"))
    runs = sum(f["plans"] for f in per.values()) * max(1, args.repeat - 1)  # profiled runs
    parts = {k: 1e3 * v / max(1, runs) for k, v in profile.seconds.items()}
    geometry_ms = attempt("the new container's geometry", bench_new_geometry, 20, 3)
    figures: dict[str, Any] = {
        "headline": now,
        "recordings": per,
        "poses": args.poses,
        "load_average": load,
        "new_geometry_ms": float("nan") if geometry_ms is None else geometry_ms,
        "profile_ms": {
            **parts,
            "setup": max(
                0.0, parts.get("total", 0.0) - parts.get("planning", 0.0) - parts.get("checks", 0.0)
            ),
        },
    }
    first = folders[0] if folders else None
    if not args.no_batch and first is not None:
        prepared = attempt("the batch's recording", _prepared, first)
        batch = prepared and attempt(
            "batch plans/s", bench_batch, prepared, args.batch_instances, args.workers
        )
        if batch:
            figures["batch"] = batch
            now["batch_plans_per_s"] = batch["plans_per_s"]
    if args.study or args.study_instances is not None:
        study = attempt("the paper's study", bench_study, args.workers, args.study_instances)
        if study:
            figures["study"] = study
            if args.study_instances is None:  # the figure is the whole study
                now["study_s"] = study["wall_s"]
    if not args.no_cli and first is not None:
        cli = attempt("the command line", bench_cli, first, args.cli_repeat)
        if cli:
            figures["cli_recording"] = str(first)
            figures["cli"] = cli
            now["inspect_s"] = cli["inspect_s"]
            now["inspect_first_s"] = cli["inspect_first_s"]
            now["plan_cli_s"] = cli["plan_s"]
            now["plan_again_s"] = cli["plan_again_s"]
    base = attempt(f"the previous figures ({BASELINE.name})", _baseline)
    if base is not None:
        print(f"previous: {base.get('label', BASELINE.name)}")
    kernel_us = attempt("the compiled iteration", bench_kernel_iteration, folders, poses)
    if kernel_us is not None:
        figures["kernel_iteration_us"] = kernel_us
    attempt("the report", report, figures, base)
    if kernel_us is not None:
        ratio = kernel_us / now["kinematics_us"]
        print(
            f"  compiled resolved-rate iteration, kinematics included: {kernel_us:.2f} µs "
            f"({ratio:.2f} × pinocchio's FK + Jacobian from Python, same run)"
        )
    if args.json:
        attempt(f"writing {args.json}", args.json.write_text, json.dumps(figures, indent=1))
    if args.write_baseline:
        figures["label"] = (
            f"bench_planner.py on {', '.join(per)}, {time.strftime('%Y-%m-%d %H:%M')}, "
            f"load average {load:.1f}"
        )
        BASELINE.write_text(json.dumps(figures, indent=1) + "\n")
        print(f"wrote {BASELINE}")


def _prepared(folder: Path) -> PreparedDemonstration:
    return prepare_demonstration(read_demonstration(folder))


def _baseline() -> dict[str, Any] | None:
    if not BASELINE.exists():
        return None
    base = json.loads(BASELINE.read_text())
    return base if isinstance(base, dict) else None


if __name__ == "__main__":
    main()
