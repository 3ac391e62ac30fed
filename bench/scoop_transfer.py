"""Scooping figures: which task every recording shows, the identity transfer of every scoop
with its estimated or declared tool, and transfers of the scoops to other passives and poses,
C-frames vs the baseline.

Recordings: the shipped demonstrations, and any folders given on the command line (e.g. the
lab's real recordings, which are never part of the repository); a folder's parent named
``pour`` or ``scoop`` says what it should be recognised as. Nothing is written.

Run: ``.venv/bin/python bench/scoop_transfer.py [FOLDER ...]``.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

from planner.containers import Container
from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import read_demonstration
from planner.errors import PlannerError
from planner.robot import load_left_arm
from planner.se3 import pose_from_xyz_yaw, yaw_of
from planner.tasks import TaskKind
from planner.tools import Tool
from planner.transfer import (
    Method,
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    plan_transfer,
    prepare_demonstration,
)

# Passives of the transfers (a, b, n, h) [m]: the lab's bowl, narrower, wider, deeper,
# shallower, box-like, elliptic.
PASSIVES = {
    "bowl (recorded)": Container(0.08, 0.08, 2, 0.055),
    "narrow Ø12": Container(0.06, 0.06, 2, 0.055),
    "wide Ø20": Container(0.10, 0.10, 2, 0.06),
    "deep h8": Container(0.08, 0.08, 2, 0.08),
    "shallow h3.5": Container(0.09, 0.09, 2, 0.035),
    "box n=4": Container(0.07, 0.07, 4, 0.06),
    "ellipse 18×12": Container(0.09, 0.06, 2, 0.055),
}
# Passive poses relative to the recorded one: (dx [m], dy [m], dyaw [rad]).
MOVES = [(0.0, 0.0, 0.0), (0.06, 0.10, 0.0), (-0.05, -0.08, 0.0), (0.0, 0.0, 0.6)]
# The new instance's tool: the demonstration's, or one whose tip is this much farther from
# the fingers along the tool's axis (a longer spoon) [m].
LONGER_M = (0.0, 0.03, 0.06)


def longer(tool: Tool, extra_m: float) -> Tool:
    """``tool`` with its handle ``extra_m`` longer: the bowl (and the tip) that much farther
    from the fingers, along the handle."""
    if extra_m == 0.0:
        return tool
    T = tool.T_gripper_tool
    offset = T[:3, 3] + extra_m * T[:3, 0]
    return dataclasses.replace(
        tool,
        grip_offset_m=tuple(float(v) for v in offset),  # type: ignore[arg-type]
        handle_length_m=tool.handle_length_m + extra_m,
    )


def _expected(folder: Path) -> str:
    return folder.parent.name if folder.parent.name in ("pour", "scoop") else "?"


def _checks(r: PlanReport) -> str:
    if not r.reached_goal:
        return f"not reached ({r.status})"
    marks = [
        ("enters", r.tip_enters),
        ("clear", r.collision_free),
        ("level", r.carried_level),
        ("table", r.table_collision_free),
    ]
    words = " ".join(f"{name}:{'y' if ok else 'N'}" for name, ok in marks)
    return (
        f"{'PASS' if r.passed else 'fail'}  {words}  depth {100 * r.tip_depth_m:.1f} cm, "
        f"carry ≤{r.max_carry_tilt_deg:.0f}°"
    )


def main(folders: list[str]) -> int:
    arm = load_left_arm()
    print(f"load average at start: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    paths = sorted(p for p in DEMONSTRATIONS_DIR.iterdir() if p.is_dir())
    paths += [Path(f) for f in folders]
    prepared: dict[str, PreparedDemonstration] = {}
    print("\n## Recognition\n")
    print("| recording | expected | recognised | how | evidence |")
    print("|---|---|---|---|---|")
    right = total = 0
    for path in paths:
        label = (
            f"{path.parent.name}/{path.name}"
            if path.parent.name in ("pour", "scoop")
            else path.name
        )
        try:
            demo = read_demonstration(path)
            p = prepare_demonstration(demo, arm=arm)
        except PlannerError as exc:
            print(f"| {label} | {_expected(path)} | error | | {exc} |")
            continue
        rec = p.recognition
        assert rec is not None
        expected = _expected(path) if _expected(path) != "?" else (demo.task.kind or "pour")
        kind = "unclear" if rec.ambiguous else rec.kind.value
        total += 1
        right += kind == str(expected)
        how = "declared" if rec.declared else "detected"
        print(f"| {label} | {expected} | {kind} | {how} | {rec.evidence} |")
        prepared[label] = p
    print(f"\nrecognised as expected: {right} of {total}")

    scoops = {k: p for k, p in prepared.items() if p.kind is TaskKind.SCOOP}
    print("\n## Identity transfer of every scoop\n")
    for label, p in scoops.items():
        assert p.tool is not None
        print(f"- {label}: tool {p.tool.describe()}")
        demo = p.demo
        instance = TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
        for method in Method:
            r = plan_transfer(p, instance, method, arm=arm).report
            print(f"  - {method.value:8s} {_checks(r)}")

    print("\n## Transfers to other passives and poses\n")
    print("| scoop | passive | move (dx, dy, dyaw) | tool | C-frames | baseline |")
    print("|---|---|---|---|---|---|")
    passed = {m: 0 for m in Method}
    reached = {m: 0 for m in Method}
    count = 0
    started = time.perf_counter()
    for label, p in scoops.items():
        T0 = np.asarray(p.demo.T_world_passive)
        x0, y0, yaw0 = float(T0[0, 3]), float(T0[1, 3]), yaw_of(T0)
        assert p.tool is not None
        for name, passive in PASSIVES.items():
            for dx, dy, dyaw in MOVES:
                for extra in LONGER_M:
                    T = pose_from_xyz_yaw(x0 + dx, y0 + dy, float(T0[2, 3]), yaw0 + dyaw)
                    tool = longer(p.tool, extra)
                    instance = TaskInstance(p.demo.task.primary, passive, T, tool=tool)
                    cells = []
                    for method in Method:
                        r = plan_transfer(p, instance, method, arm=arm).report
                        passed[method] += r.passed
                        reached[method] += r.reached_goal
                        cells.append(_checks(r))
                    count += 1
                    move = f"({dx:+.2f}, {dy:+.2f}, {dyaw:+.1f})"
                    what = f"+{100 * extra:.0f} cm" if extra else "same"
                    print(f"| {label} | {name} | {move} | {what} | {cells[0]} | {cells[1]} |")
    elapsed = time.perf_counter() - started
    print(
        f"\n{count} instances ({elapsed:.0f} s): passed every scoop check — C-frames "
        f"{passed[Method.CFRAME]}, baseline {passed[Method.BASELINE]}; reached the goal — "
        f"C-frames {reached[Method.CFRAME]}, baseline {reached[Method.BASELINE]}"
    )
    print(f"load average at end: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
