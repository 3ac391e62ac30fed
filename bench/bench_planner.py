"""Planner benchmarks: segmentation, replay planning, full transfer plans with checks.

Prints median and p95 wall times; run with ``make bench``. Figures, not assertions.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from planner.data import DEMONSTRATIONS_DIR as DEMOS
from planner.demonstration import (
    JointRecording,
    format_joint_angles,
    parse_joint_angles,
    read_demonstration,
)
from planner.motion import plan_through_poses
from planner.presets import load_presets
from planner.robot import BaxterLeftArm, load_left_arm
from planner.segmentation import guiding_poses
from planner.transfer import Method, TaskInstance, plan_transfer, prepare_demonstration


def _timed(fn: Callable[[], object], repeat: int) -> list[float]:
    fn()  # warm up caches (meshes, colliders)
    out = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


def _line(label: str, seconds: list[float], extra: str = "") -> None:
    ms = np.array(seconds) * 1e3
    print(
        f"{label:<46} median {np.median(ms):8.2f} ms   p95 {np.percentile(ms, 95):8.2f} ms  {extra}"
    )


def _resampled(recording: JointRecording, rows: int) -> JointRecording:
    """The same motion recorded with ``rows`` rows (a slower pass at 100 Hz)."""
    t = np.linspace(recording.time_s[0], recording.time_s[-1], rows)
    q = np.column_stack([np.interp(t, recording.time_s, recording.q_left[:, j]) for j in range(7)])
    t_out = recording.time_s[0] + np.arange(rows) / 100.0
    return JointRecording(
        t_out,
        q,
        np.repeat(recording.q_right[:1], rows, 0),
        np.full(rows, recording.gripper_left[0]),
        np.full(rows, recording.gripper_right[0]),
    )


def _bench_demo(arm: BaxterLeftArm, name: str) -> None:
    demo = read_demonstration(DEMOS / name)
    T = arm.fk_batch(demo.recording.q_left)
    T_passive = np.asarray(demo.T_world_passive)
    g = guiding_poses(T, T_passive)
    _line(
        f"segment {name} ({demo.recording.n_rows} rows)",
        _timed(lambda: guiding_poses(T, T_passive), 30),
        f"{len(g)} guiding poses",
    )
    long = _resampled(demo.recording, 2000)
    T_long = arm.fk_batch(long.q_left)
    _line(
        f"segment {name} resampled to 2000 rows",
        _timed(lambda: guiding_poses(T_long, T_passive), 30),
    )
    _line("  FK of 2000 rows", _timed(lambda: arm.fk_batch(long.q_left), 30))
    text = format_joint_angles(long)
    _line("  parse joint_angles.csv, 2000 rows", _timed(lambda: parse_joint_angles(text), 30))
    q0 = demo.recording.q_left[0]
    path = plan_through_poses(arm, q0, g.T_world_gripper)
    times = _timed(lambda: plan_through_poses(arm, q0, g.T_world_gripper), 50)
    per_it = statistics.median(times) / max(1, path.iterations) * 1e6
    _line(
        f"plan through all guiding poses of {name}",
        times,
        f"{path.iterations} iterations, {per_it:.1f} µs/iteration",
    )


def main() -> None:
    arm = load_left_arm()
    print(f"numpy {np.__version__}; times per call on this machine\n")
    for name in sorted(p.name for p in DEMOS.iterdir() if p.is_dir()):
        _bench_demo(arm, name)

    prepared = prepare_demonstration(read_demonstration(DEMOS / "demo1_soup_can_bowl"))
    presets = load_presets()
    primaries = ["tomato_soup_can", "master_chef_can", "chips_can", "sugar_box", "potted_meat_can"]
    passives = ["bowl", "plate", "skillet", "pitcher"]
    rng = np.random.default_rng(0)
    instances = [
        TaskInstance.on_table(
            presets[primaries[i % len(primaries)]].container,
            presets[passives[i % len(passives)]].container,
            rng.uniform(0.706, 1.08),
            rng.uniform(-0.237, 0.783),
            np.radians(rng.uniform(-45.0, 45.0)),  # the study's yaw range
        )
        for i in range(40)
    ]
    print()
    for method in Method:
        times: dict[str, list[float]] = {"direct": [], "rerouted": [], "failed": []}
        for inst in instances:
            start = time.perf_counter()
            report = plan_transfer(prepared, inst, method).report
            outcome = (
                ("rerouted" if report.rerouted else "direct") if report.reached_goal else "failed"
            )
            times[outcome].append(time.perf_counter() - start)
        reached = len(times["direct"]) + len(times["rerouted"])
        _line(
            f"full transfer plan + checks, {method.value}",
            times["direct"] + times["rerouted"] + times["failed"],
            f"{reached}/{len(instances)} reached the goal, {len(times['rerouted'])} re-routed",
        )
        for outcome, label in (
            ("direct", "reached directly"),
            ("rerouted", "reached after re-routing"),
            ("failed", "missed"),
        ):
            if times[outcome]:
                _line(f"  {label}", times[outcome], f"{len(times[outcome])} plans")


if __name__ == "__main__":
    main()
