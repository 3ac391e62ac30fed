"""Playback CSVs of the shipped demonstrations' plans, checked as the robot would read them.

For each shipped demonstration: its own instance and the example transfers of
``bench/transfer_examples.py``, both methods. Each plan is exported at the default speed
fraction (forced where it failed its checks, marked "refused"), the CSV is parsed back and
differentiated, and the peak |q̇| and |q̈| are printed as fractions of the scaled limits
(velocity: URDF; acceleration: Rethink's MoveIt configuration), with the duration and the
time the parametrisation took, and how close any row comes to a joint limit. Exits non-zero
if any peak exceeds 1.0 or a row leaves the joint limits.
Run: ``make bench-export`` (or ``.venv/bin/python bench/bench_export.py``).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from transfer_examples import CASES

from planner.data import DEMONSTRATIONS_DIR as DEMOS
from planner.defaults import PLAYBACK_SPEED_FRACTION
from planner.demonstration import parse_joint_angles, read_demonstration
from planner.export import export_refusal, plan_to_csv
from planner.presets import parse_container
from planner.robot import ACCELERATION_LIMIT, JOINT_LOWER, JOINT_UPPER, VELOCITY_LIMIT
from planner.timing import SAMPLE_PERIOD_S
from planner.transfer import Method, TaskInstance, plan_transfer, prepare_demonstration


def main() -> int:
    f = PLAYBACK_SPEED_FRACTION
    print(
        f"speed fraction {f}: |q̇| ≤ {f} × {VELOCITY_LIMIT.tolist()} rad/s, "
        f"|q̈| ≤ {f} × {ACCELERATION_LIMIT.tolist()} rad/s²"
    )
    print("| demo | method | instance | verdict | rows | duration | peak q̇ | peak q̈ | export |")
    print("|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    margin = np.inf  # smallest distance of a CSV row to a joint limit [rad]
    for name in sorted(p.name for p in DEMOS.iterdir() if p.is_dir()):
        demo = read_demonstration(DEMOS / name)
        prepared = prepare_demonstration(demo)
        task = demo.task
        instances = [("own", TaskInstance(task.primary, task.passive, demo.T_world_passive))]
        for case_demo, primary, passive, pose in CASES:
            if case_demo == name:
                instance = TaskInstance.on_table(
                    parse_container(primary), parse_container(passive), *pose
                )
                where = "({:.2f}, {:.2f}, {:.1f})".format(*pose)
                instances.append((f"{primary} → {passive} {where}", instance))
        for label, instance in instances:
            for method in Method:
                plan = plan_transfer(prepared, instance, method)
                started = time.perf_counter()
                text = plan_to_csv(plan, demo.recording, force=True)
                elapsed = time.perf_counter() - started
                rec = parse_joint_angles(text)
                v = np.diff(rec.q_left, axis=0) / SAMPLE_PERIOD_S
                a = np.diff(v, axis=0) / SAMPLE_PERIOD_S
                peak_v = float(np.max(np.abs(v) / (f * VELOCITY_LIMIT)))
                peak_a = float(np.max(np.abs(a) / (f * ACCELERATION_LIMIT)))
                worst = max(worst, peak_v, peak_a)
                margin = min(
                    margin,
                    float(np.min(rec.q_left - JOINT_LOWER)),
                    float(np.min(JOINT_UPPER - rec.q_left)),
                )
                verdict = "passed" if export_refusal(plan.report) is None else "refused"
                cells = [
                    name.split("_")[0],
                    method.value,
                    label,
                    verdict,
                    str(rec.n_rows),
                    f"{rec.time_s[-1] - rec.time_s[0]:.2f} s",
                    f"{peak_v:.3f}",
                    f"{peak_a:.3f}",
                    f"{1000 * elapsed:.0f} ms",
                ]
                print("| " + " | ".join(cells) + " |")
    print(f"largest peak over all plans: {worst:.3f} of the limit (must be ≤ 1.0)")
    print(f"closest approach of a CSV row to a joint limit: {margin:.4f} rad (must be ≥ 0)")
    return 0 if worst <= 1.0 and margin >= 0.0 else 1


if __name__ == "__main__":
    sys.exit(main())
