"""Transfer robustness: every demonstration × ten container pairs × seeded bowl poses.

For each demonstration (the shipped ones, plus any folder given with ``--demo``), each of the
ten (primary, passive) preset pairs of ``bench/transfer_examples.py`` and ``--poses`` passive
poses drawn uniformly over the workspace with a yaw in [−45°, 45°] (seeded), plan with

* ``cframe``: C-frames with the demonstration lip rule and the candidate search (the
  default of the API and the CLI),
* ``cframe-paper``: C-frames with the paper's lip rule, no search (the paper's method),
* ``baseline``: the baseline of Mahalingam et al. (lip for the checks: demonstration rule),

and print, per demonstration and variant: reached the goal, collision-free, table clear,
pours in, every check passed, and how often a plan that misses had a transferred guiding pose
that 40-start IK cannot reach (for C-frames: with the first candidate's frames); then the
issue's targets, plan times with the candidate search and the identity transfer of every
demonstration.

Run: ``.venv/bin/python bench/transfer_robustness.py [--poses 10] [--demo DIR ...]``
(``make bench-transfer``). Ctrl-C stops it; nothing is written.
"""

from __future__ import annotations

import argparse
import math
import statistics
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from tqdm import tqdm

from planner.demonstration import read_demonstration
from planner.export import export_refusal
from planner.motion import solve_ik_multistart
from planner.presets import parse_container
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, load_left_arm
from planner.transfer import (
    Method,
    Plan,
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
    prepare_demonstration,
    transfer_guiding_poses,
)

DEMOS = Path(__file__).resolve().parents[1] / "assets" / "demonstrations"

# The ten (primary, passive) pairs of bench/transfer_examples.py and the README.
PAIRS = [
    ("tomato_soup_can", "bowl"),
    ("chips_can", "bowl"),
    ("master_chef_can", "bowl"),
    ("potted_meat_can", "pitcher"),
    ("sugar_box", "skillet"),
    ("tomato_soup_can", "master_chef_can"),
    ("cracker_box", "plate"),
    ("sugar_box", "bowl"),
    ("chips_can", "skillet"),
    ("potted_meat_can", "bowl"),
]
VARIANTS: dict[str, tuple[Method, TransferOptions]] = {
    "cframe": (Method.CFRAME, TransferOptions()),
    "cframe-paper": (Method.CFRAME, TransferOptions(lip_rule="paper", candidate_search=False)),
    "baseline": (Method.BASELINE, TransferOptions()),
}


@dataclass(frozen=True)
class Outcome:
    demo: str
    case: int
    variant: str
    report: PlanReport
    feasible: bool  # every transferred guiding pose has an IK solution (checked on misses)
    upright_approach: bool  # planned through the pour's upright pre-pour pose
    approach_spill: bool  # reached, and tilted past the threshold outside the rim on the way
    # to the first transferred guiding pose (the approach)


@cache
def _label(folder: str) -> str:
    """A recording's name in the tables: its folder's name, with the parent's in front so
    ``real/pour/d3`` and ``real/scoop/d3`` stay apart."""
    path = Path(folder)
    return path.name if path.parent == DEMOS else f"{path.parent.name}/{path.name}"


def _prepared(folder: str) -> PreparedDemonstration:
    return prepare_demonstration(read_demonstration(folder))


def _poses(count: int, seed: int) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(seed)
    return [
        (
            float(rng.uniform(*PASSIVE_WORKSPACE_X_M)),
            float(rng.uniform(*PASSIVE_WORKSPACE_Y_M)),
            float(rng.uniform(-math.pi / 4, math.pi / 4)),
        )
        for _ in range(count)
    ]


def _run(job: tuple[str, int, str, str, tuple[float, float, float]]) -> list[Outcome]:
    folder, case, primary, passive, (x, y, yaw) = job
    prepared = _prepared(folder)
    arm = load_left_arm()
    instance = TaskInstance.on_table(parse_container(primary), parse_container(passive), x, y, yaw)
    out = []
    for name, (method, options) in VARIANTS.items():
        plan = plan_transfer(prepared, instance, method, options, arm)
        report = plan.report
        upright, spill = _approach(plan, prepared)
        feasible = True
        if not report.reached_goal:
            goals = transfer_guiding_poses(
                prepared, instance, method, arm, lip_rule=options.lip_rule
            ).T_world_gripper[1:]
            rng = np.random.default_rng(case)
            feasible = all(solve_ik_multistart(arm, T, rng) is not None for T in goals)
        out.append(Outcome(_label(folder), case, name, report, feasible, upright, spill))
    return out


def _approach(plan: Plan, prepared: PreparedDemonstration) -> tuple[bool, bool]:
    """Whether the plan went through approach poses, and whether it reached and tilted past
    the threshold outside the rim before its first transferred guiding pose."""
    extra = len(plan.guiding_T_world_gripper) - len(prepared.guiding)
    approach_rows = plan.segment <= extra  # heading to the approach poses or the first pose
    c = plan.checks
    tilted_outside = (c.tilt_deg >= plan.report.tilt_threshold_deg) & ~c.inside_rim
    spill = plan.report.reached_goal and bool(np.any(tilted_outside & approach_rows))
    return extra > 0, spill


def _identity(folder: str) -> list[str]:
    prepared = _prepared(folder)
    demo = prepared.demo
    instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    rec = prepared.recorded
    lines = [
        f"  {demo.name}: recorded path pours in {rec.pours_in}, collision-free "
        f"{rec.collision_free}, table clear {rec.table_collision_free}"
    ]
    for name, (method, options) in VARIANTS.items():
        r = plan_transfer(prepared, instance, method, options).report
        verdict = "passes every check" if r.passed else f"FAILS: {export_refusal(r)}"
        lines.append(f"    identity {name:<13} {verdict}")
    return lines


def _pct(k: int, n: int) -> str:
    return f"{k:4d}/{n:<4d} {100.0 * k / max(n, 1):5.1f} %"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=10, help="passive poses per pair")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--demo", action="append", default=[], help="extra demonstration folder")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-shipped", action="store_true", help="only the --demo folders")
    args = parser.parse_args()
    folders = [] if args.no_shipped else sorted(str(p) for p in DEMOS.iterdir() if p.is_dir())
    folders += [str(Path(d).resolve()) for d in args.demo]
    poses = _poses(args.poses, args.seed)
    jobs = [
        (folder, k, primary, passive, pose)
        for folder in folders
        for k, ((primary, passive), pose) in enumerate(
            (pair, pose) for pair in PAIRS for pose in poses
        )
    ]
    outcomes: list[Outcome] = []
    with ProcessPoolExecutor(args.workers) as pool:
        for batch in tqdm(pool.map(_run, jobs, chunksize=4), total=len(jobs), unit="instance"):
            outcomes.extend(batch)

    by: dict[tuple[str, str], list[Outcome]] = defaultdict(list)
    for o in outcomes:
        by[o.demo, o.variant].append(o)
    print(
        f"\n{len(PAIRS)} pairs × {args.poses} passive poses (seed {args.seed}, yaw in ±45°) "
        "per demonstration"
    )
    header = (
        f"{'demonstration':<34} {'variant':<13} {'reached':>16} {'collision-free':>16} "
        f"{'table clear':>16} {'pours in':>16} {'every check':>16} {'IK-unreachable':>16}"
    )
    print(header)
    for demo in [_label(f) for f in folders]:
        for variant in VARIANTS:
            rows = by[demo, variant]
            n = len(rows)
            rs = [o.report for o in rows]
            print(
                f"{demo:<34} {variant:<13} "
                f"{_pct(sum(r.reached_goal for r in rs), n):>16} "
                f"{_pct(sum(r.collision_free for r in rs), n):>16} "
                f"{_pct(sum(r.table_collision_free for r in rs), n):>16} "
                f"{_pct(sum(r.pours_in for r in rs), n):>16} "
                f"{_pct(sum(r.passed for r in rs), n):>16} "
                f"{_pct(sum(not o.feasible for o in rows), n):>16}"
            )

    print(
        "\nApproach (issue 22): plans through the upright pre-pour pose; reached but tilted past "
        "the threshold outside the rim on the way to the first guiding pose; reached only "
        "with a waypoint within its tolerance (5 mm / 3°), not 0.5 mm:"
    )
    for variant in VARIANTS:
        rows = [o for o in outcomes if o.variant == variant]
        upright = sum(o.upright_approach for o in rows)
        spills = sum(o.approach_spill for o in rows)
        near = sum("waypoint tolerance" in o.report.message for o in rows)
        print(
            f"  {variant:<13} upright approach {_pct(upright, len(rows))}, approach spills "
            f"{_pct(spills, len(rows))}, waypoint tolerance used {_pct(near, len(rows))}"
        )

    print("\nTargets (per demonstration, same instances):")
    for demo in [_label(f) for f in folders]:
        cf = {o.case: o.report for o in by[demo, "cframe"]}
        base = {o.case: o.report for o in by[demo, "baseline"]}
        reach_cf = sum(r.reached_goal for r in cf.values())
        reach_base = sum(r.reached_goal for r in base.values())
        either = [k for k in cf if cf[k].reached_goal or base[k].reached_goal]
        passed = sum(cf[k].passed for k in either)
        print(
            f"  {demo}: C-frames reach {reach_cf} vs baseline {reach_base} "
            f"({'ok' if reach_cf >= reach_base else 'MISSED'}); where either reaches, C-frames "
            f"pass every check in {_pct(passed, len(either))} "
            f"({'ok' if passed >= 0.9 * len(either) else 'MISSED'} ≥ 90 %)"
        )

    cf_reports = [o.report for o in outcomes if o.variant == "cframe"]
    times = sorted(r.planning_time_s * 1000.0 for r in cf_reports)
    p95 = times[min(len(times) - 1, int(0.95 * len(times)))]
    tried = Counter(r.candidates_tried for r in cf_reports)

    def bucket(lift_m: float) -> str:
        edges = [(0.0, "none"), (0.03, "≤ 3 cm"), (0.06, "3–6 cm"), (0.10, "6–10 cm")]
        return next((name for edge, name in edges if lift_m <= edge + 1e-9), "> 10 cm")

    passing = [r for r in cf_reports if r.passed]
    lifts = Counter(bucket(r.lift_m) for r in passing)
    narrowed = sum(r.pour_scale < 1.0 for r in passing)
    print(
        f"\nC-frame plan time with the candidate search (all checks): median "
        f"{statistics.median(times):.1f} ms, p95 {p95:.1f} ms, max {times[-1]:.1f} ms "
        f"over {len(times)} plans"
    )
    print("  candidates tried: " + ", ".join(f"{k}: {v}" for k, v in sorted(tried.items())))
    print(
        f"  of {len(passing)} passing plans: lifted "
        + ", ".join(f"{k}: {v}" for k, v in lifts.items())
        + f"; pour narrowed: {narrowed}"
    )
    labels = Counter(r.lip_label for r in passing)
    print("  lips of the passing plans: " + ", ".join(f"{k}: {v}" for k, v in labels.most_common()))
    print("\nIdentity transfers (each demonstration onto its own objects and pose):")
    for folder in folders:
        print("\n".join(_identity(folder)))


if __name__ == "__main__":
    main()
