"""Scoop recordings with each tool preset: the identity transfer and transfers to cells of a
workspace grid, C-frames, which checks pass.

Recordings are folders given on the command line (the lab's real recordings are never part
of the repository); ``--grid config.json`` is a lab-style grid (``dimensions`` x and y with
``n_segments``): the passive goes to each cell's centre, yaw 0, at the recorded height. A
recording that cannot be read or planned says why in one line. Nothing is written.

Run: ``.venv/bin/python bench/scoop_real_tools.py FOLDER ... [--grid config.json]
[--cells 0,5,10,15]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from planner.demonstration import read_demonstration
from planner.errors import PlannerError
from planner.presets import load_tool_presets
from planner.robot import load_left_arm
from planner.se3 import pose_from_xyz_yaw
from planner.transfer import Method, PlanReport, TaskInstance, plan_transfer, prepare_demonstration


def _grid_cells(path: Path) -> list[tuple[float, float]]:
    """Cell centres (x, y) [m] of a lab-style ``config.json``, row-major over x then y."""
    dims = {d["name"]: d for d in json.loads(path.read_text())["dimensions"]}

    def centres(d: dict) -> np.ndarray:  # type: ignore[type-arg]
        edges = np.linspace(d["min"], d["max"], int(d["n_segments"]) + 1)
        return 0.5 * (edges[:-1] + edges[1:])

    return [(float(x), float(y)) for x in centres(dims["x"]) for y in centres(dims["y"])]


def _verdict(r: PlanReport) -> str:
    if not r.reached_goal:
        return f"not reached ({r.status})"
    failed = [
        name
        for name, ok in (
            ("wall/bottom", r.collision_free),
            ("table", r.table_collision_free),
            ("tip enters", r.tip_enters),
            ("carried level", r.carried_level),
        )
        if not ok
    ]
    return "PASS" if r.passed else "fail: " + ", ".join(failed)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+")
    parser.add_argument("--grid", type=Path)
    parser.add_argument("--cells", default="", help="grid cell indices, comma separated")
    args = parser.parse_args(argv)
    arm = load_left_arm()
    print(f"load average at start: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    cells = _grid_cells(args.grid) if args.grid else []
    chosen = [int(i) for i in args.cells.split(",") if i] or list(range(len(cells)))
    tools = {"(recording's)": None, **{k: p.tool for k, p in load_tool_presets().items()}}
    counts = {name: [0, 0] for name in tools}
    for folder in args.folders:
        try:
            prepared = prepare_demonstration(read_demonstration(folder), arm=arm)
        except PlannerError as exc:
            print(f"\n{folder}: {exc}")
            continue
        demo = prepared.demo
        T0 = np.asarray(demo.T_world_passive)
        poses = {"identity": T0}
        for i in chosen:
            x, y = cells[i]
            poses[f"cell {i} ({x:.3f}, {y:.3f})"] = pose_from_xyz_yaw(x, y, float(T0[2, 3]), 0.0)
        print(f"\n## {folder} ({prepared.kind.value})\n")
        print("| tool | " + " | ".join(poses) + " |")
        print("|---" * (len(poses) + 1) + "|")
        for name, tool in tools.items():
            row = []
            for T in poses.values():
                instance = TaskInstance(demo.task.primary, demo.task.passive, T, tool=tool)
                try:
                    report = plan_transfer(prepared, instance, Method.CFRAME, arm=arm).report
                    row.append(_verdict(report))
                    counts[name][0] += report.passed
                except PlannerError as exc:
                    row.append(f"refused: {exc}")
                counts[name][1] += 1
            print(f"| {name} | " + " | ".join(row) + " |")
    print(
        "\npassed every check (C-frames): "
        + ", ".join(f"{k} {p}/{n}" for k, (p, n) in counts.items())
    )
    print(f"load average at end: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
