"""Why the plans of a scoop study fail: each counted plan that fails a check is planned again
(the draws are a pure function of the seed) and its failure is located.

* *no wall or bottom hit* fails: at the colliding steps, which part of the tool (bowl or
  handle) is where — below the cavity's floor, or outside the cavity's outline below the rim
  (in the wall) — and how far below the floor the tool's lowest point goes;
* *carried level* fails with the tip in the contents: how high above the rim the tip is when
  the carry starts, and the bowl's tilt then.

Nothing is written. Run: ``.venv/bin/python bench/scoop_study_diagnosis.py
build/scoop/results.csv [--per-tool 40] [--variant paper]``.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from planner.containers import Container
from planner.demonstration import read_demonstration
from planner.robot import load_left_arm
from planner.se3 import axis_tilt_rad, invert
from planner.study.config import Variant, parse_config
from planner.study.results import ResultRow, read_meta, read_results
from planner.study.sampling import sample_instance
from planner.study.worker import transfer_options
from planner.tasks.scoop import SCOOP, check_scoop
from planner.tools import Tool, in_default_grip
from planner.transfer import Plan, TaskInstance, plan_transfer, prepare_demonstration

_HANDLE_POINTS = 24


def _points(tool: Tool) -> tuple[np.ndarray, np.ndarray]:
    """Tool points in the tool frame (P, 3) and whether each is on the handle (P,)."""
    bowl, _ = tool.bowl.cup_mesh_arrays(48)
    a, h = tool.bowl.a, tool.bowl.h
    s = np.linspace(0.0, 1.0, _HANDLE_POINTS)
    handle = np.column_stack([-a - s * tool.handle_length_m, 0 * s, h + 0 * s])
    if tool.handle_length_m <= 0.0:
        handle = handle[:0]
    points = np.vstack([bowl, handle])
    return points, np.r_[np.zeros(len(bowl), bool), np.ones(len(handle), bool)]


def _where(plan: Plan, tool: Tool, passive: Container) -> tuple[set[str], float]:
    """Contacts at the colliding steps ("bowl below the floor", "handle in the wall", …)
    and the lowest tool point below the cavity floor [m] (≤ 0: above it)."""
    P, on_handle = _points(tool)
    T_B_W = invert(plan.instance.T_world_passive)
    found: set[str] = set()
    deepest = -np.inf
    for k in plan.report.colliding_steps:
        T = T_B_W @ plan.T_world_gripper[k] @ tool.T_gripper_tool
        Q = (np.c_[P, np.ones(len(P))] @ T.T)[:, :3]
        outer = np.asarray(passive.inside_opening(Q[:, :2]), bool)
        a, b = passive.a - passive.wall_m, passive.b - passive.wall_m
        cavity = (np.abs(Q[:, 0] / a) ** passive.n + np.abs(Q[:, 1] / b) ** passive.n) < 1.0
        floor = outer & (Q[:, 2] < passive.wall_m)
        wall = outer & ~cavity & (Q[:, 2] < passive.h)
        deepest = max(deepest, float(np.max(passive.wall_m - Q[outer, 2], initial=-np.inf)))
        for part, mask in (("bowl", ~on_handle), ("handle", on_handle)):
            if (floor & mask).any():
                found.add(f"{part} below the floor")
            if (wall & mask & ~floor).any():
                found.add(f"{part} in the wall")
    if not found:
        found.add("rim or edge (no sampled point inside)")
    return found, deepest


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--per-tool", type=int, default=40, help="failing plans per tool")
    parser.add_argument("--variant", default=None, help="variant label (default: the first)")
    args = parser.parse_args(argv)
    rows = read_results(args.results)
    meta = read_meta(args.results) or {}
    config = parse_config(meta["config"], "metadata")
    variant = Variant.from_label(args.variant or rows[0].variant)
    demo_meta = meta["demonstrations"][0]
    demo = read_demonstration(demo_meta["folder"])
    arm = load_left_arm()
    options = transfer_options(config, variant)
    prepared = prepare_demonstration(demo, options, arm, task=config.task)
    assert prepared.tool is not None
    chosen: dict[tuple[str, str], list[ResultRow]] = defaultdict(list)
    for r in rows:
        key = (r.primary_category, r.method)
        if r.counted and r.variant == variant.label and len(chosen[key]) < args.per_tool:
            chosen[key].append(r)
    print(f"{args.results}: variant {variant.label}, up to {args.per_tool} counted plans per tool")
    for (column, method), picked in chosen.items():
        contacts: Counter[str] = Counter()
        below: list[float] = []
        carry_rise: list[float] = []
        hits = level_fails = 0
        for r in picked:
            s = sample_instance(config, r.group, r.instance, r.attempt)
            assert s.tool is not None
            instance = TaskInstance.on_table(
                s.primary, s.passive, s.x_m, s.y_m, s.yaw_rad, tool=in_default_grip(s.tool)
            )
            plan = plan_transfer(prepared, instance, method, options, arm)
            tool = SCOOP.instance_held(prepared, plan.instance).body  # the grip planned
            assert isinstance(tool, Tool)
            if not plan.report.collision_free:
                hits += 1
                found, deepest = _where(plan, tool, s.passive)
                contacts.update(found)
                below.append(deepest)
            if plan.report.tip_enters and not plan.report.carried_level:
                level_fails += 1
                checks = check_scoop(
                    plan.T_world_gripper,
                    tool,
                    s.passive,
                    plan.instance.T_world_passive,
                    options.checks,
                )
                k = checks.carry_start_index
                if k is not None:
                    tilt = float(
                        np.degrees(
                            axis_tilt_rad(plan.T_world_gripper[k : k + 1] @ tool.T_gripper_tool)
                        )[0]
                    )
                    carry_rise.append(tilt)
        print(f"\n{column} / {method}: {len(picked)} plans; {hits} hit the passive")
        for name, k in contacts.most_common():
            print(f"  {name}: {k}")
        if below:
            b = 100.0 * np.array(below)
            print(
                f"  lowest tool point below the cavity floor: median {np.median(b):.1f} cm "
                f"[{b.min():.1f}, {b.max():.1f}]"
            )
        if level_fails:
            t = np.array(carry_rise)
            print(
                f"  tip in the contents but not carried level: {level_fails}; bowl tilt where the "
                f"carry starts: median {np.median(t):.0f}° [{t.min():.0f}, {t.max():.0f}]"
                if len(t)
                else f"  tip in the contents but never back above the rim: {level_fails}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
