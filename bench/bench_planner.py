"""Planner benchmarks: per-iteration cost against the kinematics, plan times with and without
checks, batch throughput, CLI cold start — beside the figures stored in ``bench/baseline.json``.

Every figure comes from the shipped synthetic demonstrations (``assets/demonstrations/``) and
a fixed, seeded set of ``--instances`` task instances per demonstration (containers from the
presets, the passive uniform on the table area with a yaw in [-45°, 45°]). Plan times are
the thread's CPU time (wall clock for the batch and the CLI); on a shared machine compare the
ratios measured in the same run (the overhead factor per-iteration / kinematics, checks /
planning), not the absolute figures across runs.

    make bench                          # figures, and the baseline beside them
    python bench/bench_planner.py --write-baseline   # store this run as the new baseline

Figures, not assertions.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.batch import BatchPlanner
from planner.checks import approach_clearance, check_path
from planner.data import DEMONSTRATIONS_DIR as DEMOS
from planner.demonstration import read_demonstration
from planner.motion import plan_through_poses
from planner.presets import load_presets
from planner.robot import load_left_arm
from planner.segmentation import guiding_poses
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


def instances(count: int, seed: int) -> list[TaskInstance]:
    """The fixed instance set of one demonstration."""
    presets = load_presets()
    rng = np.random.default_rng(seed)
    return [
        TaskInstance.on_table(
            presets[_PRIMARIES[i % len(_PRIMARIES)]].container,
            presets[_PASSIVES[(i // len(_PRIMARIES)) % len(_PASSIVES)]].container,
            float(rng.uniform(0.706, 1.08)),
            float(rng.uniform(-0.237, 0.783)),
            float(np.radians(rng.uniform(-45.0, 45.0))),
        )
        for i in range(count)
    ]


def _ms(seconds: list[float]) -> dict[str, float]:
    a = np.asarray(seconds) * 1e3
    return {"median_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95))}


def _kinematics_us(Q: np.ndarray, repeat: int = 5) -> dict[str, float]:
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
    return {"kinematics_us": 1e6 * statistics.median(best)}


def _goals(prepared: PreparedDemonstration, T_world_gripper: np.ndarray) -> np.ndarray:
    """The first candidate's goals, as :func:`plan_transfer` plans them."""
    if prepared.guiding.rows[0] == 0 and len(T_world_gripper) > 1:
        return T_world_gripper[1:]
    return T_world_gripper


def bench_demo(name: str, count: int, seed: int) -> tuple[dict[str, object], np.ndarray]:
    """Planning, checks and full transfers of one demonstration's instance set."""
    arm = load_left_arm()
    demo = read_demonstration(DEMOS / name)
    T = arm.fk_batch(demo.recording.q_left)
    T_passive = np.asarray(demo.T_world_passive)
    started = time.thread_time()
    prepared = prepare_demonstration(demo)
    prepare_s = time.thread_time() - started
    seg = []
    for _ in range(10):
        started = time.thread_time()
        guiding_poses(T, T_passive)
        seg.append(time.thread_time() - started)
    insts = instances(count, seed)
    opt = TransferOptions()
    direct_motion = replace(opt.motion, reroute_attempts=0)
    plan_s, check_s, full_s, iterations, rows = [], [], [], 0, []
    motion_s = 0.0
    motion_list: list[float] = []
    reached = 0
    for inst in insts:
        started = time.thread_time()
        moved = transfer_guiding_poses(prepared, inst, Method.CFRAME)
        goals = _goals(prepared, moved.T_world_gripper)
        clearance = approach_clearance(
            inst.primary,
            inst.passive,
            np.asarray(inst.T_world_passive),
            moved.T_gripper_primary,
            opt.checks,
        )
        path = plan_through_poses(arm, prepared.q_start, goals, opt.motion, clearance)
        plan_s.append(time.thread_time() - started)
        # The resolved-rate loop alone (no re-routing: every iteration is counted).
        t_motion = time.thread_time()
        direct = plan_through_poses(arm, prepared.q_start, goals, direct_motion)
        motion_list.append(time.thread_time() - t_motion)
        motion_s += motion_list[-1]
        iterations += direct.iterations
        started = time.thread_time()
        check_path(
            path.T_world_gripper @ moved.T_gripper_primary,
            moved.T_primary_cframe,
            inst.primary,
            inst.passive,
            np.asarray(inst.T_world_passive),
            opt.checks,
        )
        check_s.append(time.thread_time() - started)
        rows.append(path.q)
        started = time.thread_time()
        report = plan_transfer(prepared, inst, Method.CFRAME).report
        full_s.append(time.thread_time() - started)
        reached += report.reached_goal
    with_checks = [p + c for p, c in zip(plan_s, check_s, strict=True)]
    ratio = [w / p for w, p in zip(with_checks, plan_s, strict=True)]
    figures: dict[str, object] = {
        "instances": count,
        "segmentation_ms": 1e3 * statistics.median(seg),
        "prepare_ms": 1e3 * prepare_s,
        "iterations": iterations,
        "per_iteration_us": 1e6 * motion_s / max(1, iterations),
        "screws": _ms(motion_list),
        "plan": _ms(plan_s),
        "plan_with_checks": _ms(with_checks),
        "checks_over_plan_median": float(np.median(ratio)),
        "full_transfer": _ms(full_s),
        "full_reached": reached,
    }
    return figures, np.concatenate(rows)


def bench_batch(count: int, workers: int) -> dict[str, float]:
    """Full plans (candidate search and checks) per second of one demonstration, ``workers``
    processes, pool start excluded; both methods as the study plans them."""
    prepared = prepare_demonstration(read_demonstration(DEMOS / "demo1_soup_can_bowl"))
    insts = instances(count, 7)
    with BatchPlanner(prepared, workers=workers) as planner:
        planner.plan(insts[: 2 * workers])  # warm the workers
        started = time.perf_counter()
        planner.plan(insts, Method.CFRAME)
        planner.plan(insts, Method.BASELINE)
        wall = time.perf_counter() - started
    return {"plans": 2 * count, "workers": workers, "plans_per_s": 2 * count / wall}


def _cli(argv: list[str], repeat: int) -> float:
    exe = (
        shutil.which("motion-transfer", path=str(Path(sys.executable).parent)) or "motion-transfer"
    )
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        subprocess.run([exe, *argv], check=True, capture_output=True, cwd=ROOT)
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def bench_cli(repeat: int) -> dict[str, float]:
    plan = [
        "plan",
        "demo1_soup_can_bowl",
        "--primary",
        "tomato_soup_can",
        "--passive",
        "bowl",
        "--x",
        "0.85",
        "--y",
        "0.3",
    ]
    return {"help_s": _cli(["--help"], repeat), "plan_s": _cli(plan, repeat)}


def bench_study(workers: int) -> dict[str, float]:
    """The paper's study (``make study``: assets/experiments/paper.json) from an empty file."""
    import tempfile

    from planner.study import load_study, run_experiment

    study = load_study(ROOT / "assets" / "experiments" / "paper.json")
    with tempfile.TemporaryDirectory() as tmp:
        summary = run_experiment(study, Path(tmp) / "results.csv", workers=workers, progress=False)
    return {
        "plans": summary.plans,
        "wall_s": summary.wall_s,
        "plans_per_s": summary.plans / summary.wall_s,
        "workers": workers,
    }


def _fmt(now: float, before: float | None, unit: str, digits: int = 2) -> str:
    text = f"{now:10.{digits}f} {unit:<6}"
    if before is None:
        return text + "  (no baseline)"
    return text + f"  before {before:10.{digits}f} {unit:<6} ({now / before:5.2f} ×)"


def _get(d: dict[str, object] | None, *path: str) -> float | None:
    value: object = d
    for p in path:
        if not isinstance(value, dict) or p not in value:
            return None
        value = value[p]
    return float(value) if isinstance(value, int | float) else None


def report(figures: dict[str, object], base: dict[str, object] | None) -> None:
    demos = figures["demos"]
    assert isinstance(demos, dict)
    for name, f in demos.items():
        n = _get(f, "instances")
        print(f"\n{name} ({n:.0f} instances, C-frame method)")

        def line(label: str, *path: str, unit: str = "ms", name: str = name) -> None:
            now = _get(figures, "demos", name, *path)
            assert now is not None
            print(f"  {label:<44}{_fmt(now, _get(base, 'demos', name, *path), unit)}")

        line("segmentation (median)", "segmentation_ms")
        line("one resolved-rate iteration", "per_iteration_us", unit="µs")
        line("screws alone (no re-routing): median", "screws", "median_ms")
        line("plan, no checks: median", "plan", "median_ms")
        line("plan, no checks: p95", "plan", "p95_ms")
        line("plan + checks: median", "plan_with_checks", "median_ms")
        line("plan + checks: p95", "plan_with_checks", "p95_ms")
        line("(plan + checks) / plan, median", "checks_over_plan_median", unit="×")
        line("full transfer (candidate search): median", "full_transfer", "median_ms")
        line("full transfer (candidate search): p95", "full_transfer", "p95_ms")
        print(f"  reached the goal: {_get(f, 'full_reached'):.0f}/{n:.0f}")
    print("\nall demonstrations")
    for label, key, unit in (
        ("one resolved-rate iteration", "per_iteration_us", "µs"),
        ("kinematics (FK + Jacobian) from Python", "kinematics_us", "µs"),
        ("overhead factor iteration / kinematics", "overhead_factor", "×"),
    ):
        now = _get(figures, key)
        assert now is not None
        print(f"  {label:<44}{_fmt(now, _get(base, key), unit)}")
    batch, cli = figures.get("batch"), figures.get("cli")
    if isinstance(batch, dict):
        now = _get(batch, "plans_per_s")
        assert now is not None
        label = f"batch: full plans/s on {batch['workers']} processes"
        print(f"  {label:<44}{_fmt(now, _get(base, 'batch', 'plans_per_s'), 'plans/s', 1)}")
    study = figures.get("study")
    if isinstance(study, dict):
        n = f"{study['plans']:.0f} plans, {study['workers']:.0f} processes"
        print(f"  {'study (make study), ' + n:<44}", end="")
        print(_fmt(float(study["wall_s"]), _get(base, "study", "wall_s"), "s", 1))
        print(f"  {'  plans/s':<44}", end="")
        print(_fmt(float(study["plans_per_s"]), _get(base, "study", "plans_per_s"), "plans/s", 1))
    if isinstance(cli, dict):
        for label, key in (
            ("CLI cold: motion-transfer --help", "help_s"),
            ("CLI cold: plan once", "plan_s"),
        ):
            now = _get(cli, key)
            assert now is not None
            print(f"  {label:<44}{_fmt(now, _get(base, 'cli', key), 's')}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=200, help="instances per demonstration")
    parser.add_argument("--batch-instances", type=int, default=300)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cli-repeat", type=int, default=3)
    parser.add_argument("--no-batch", action="store_true")
    parser.add_argument("--no-cli", action="store_true")
    parser.add_argument(
        "--study", action="store_true", help="also run the paper's study (minutes) and time it"
    )
    parser.add_argument("--write-baseline", action="store_true", help=f"store as {BASELINE.name}")
    parser.add_argument("--json", type=Path, help="also write this run's figures here")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    print(
        f"numpy {np.__version__}, pinocchio {pin.__version__}; {os.cpu_count()} CPUs, "
        f"load average {load:.1f} before (a shared machine flattens every figure)"
    )
    names = sorted(p.name for p in DEMOS.iterdir() if p.is_dir())
    demos: dict[str, object] = {}
    all_q = []
    total_iterations, total_motion_us = 0, 0.0
    for k, name in enumerate(names):
        f, Q = bench_demo(name, args.instances, 100 + k)
        demos[name] = f
        all_q.append(Q)
        its = int(f["iterations"])  # type: ignore[call-overload]
        total_iterations += its
        total_motion_us += float(f["per_iteration_us"]) * its  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    Q = np.concatenate(all_q)
    Q = Q[rng.choice(len(Q), size=min(len(Q), 20000), replace=False)]
    per_it = total_motion_us / max(1, total_iterations)
    kin = _kinematics_us(np.ascontiguousarray(Q))["kinematics_us"]
    figures: dict[str, object] = {
        "demos": demos,
        "per_iteration_us": per_it,
        "kinematics_us": kin,
        "overhead_factor": per_it / kin,
        "load_average": load,
    }
    if not args.no_batch:
        figures["batch"] = bench_batch(args.batch_instances, args.workers)
    if not args.no_cli:
        figures["cli"] = bench_cli(args.cli_repeat)
    if args.study:
        figures["study"] = bench_study(args.workers)
    base = json.loads(BASELINE.read_text()) if BASELINE.exists() else None
    if base is not None:
        print(f"baseline: {base.get('label', BASELINE.name)}")
    report(figures, base)
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1))
    if args.write_baseline:
        figures["label"] = (
            f"main b0a4547 before issue 14, measured {time.strftime('%Y-%m-%d %H:%M')}"
        )
        BASELINE.write_text(json.dumps(figures, indent=1) + "\n")
        print(f"wrote {BASELINE}")


if __name__ == "__main__":
    main()
