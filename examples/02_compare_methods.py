"""Compare the baseline and C-frame transfers on a recording in the recorder's format.

Point it at a folder written by Rethink's ``joint_recorder.py`` (``joint_angles.csv``) with the
passive's pose (``object_poses.csv``) and, optionally, ``task.json``; by default it reads the
files of shipped demonstration #2. Each method plans the same new instance; the table shows
where the baseline (replay relative to the passive's base) and the C-frames differ.

    .venv/bin/python examples/02_compare_methods.py path/to/recording --passive pitcher
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from planner import (
    Method,
    TaskInstance,
    parse_container,
    plan_transfer,
    prepare_demonstration,
    read_demonstration,
)
from planner.data import DEMONSTRATIONS_DIR

DEFAULT_FOLDER = DEMONSTRATIONS_DIR / "demo2_cracker_box_plate"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", default=str(DEFAULT_FOLDER), help="recording folder")
    parser.add_argument("--primary", default="sugar_box", help="preset or a,b,n,h [m]")
    parser.add_argument("--passive", default="bowl", help="preset or a,b,n,h [m]")
    parser.add_argument("--x", type=float, default=0.86, help="passive x on the table [m]")
    parser.add_argument("--y", type=float, default=0.25, help="passive y on the table [m]")
    args = parser.parse_args(argv)

    demo = read_demonstration(Path(args.folder))  # errors name file, line and problem
    prepared = prepare_demonstration(demo)
    instance = TaskInstance.on_table(
        parse_container(args.primary), parse_container(args.passive), args.x, args.y, 0.0
    )
    print(f"{demo.name}: {demo.recording.n_rows} rows at {demo.recording.rate_hz:.0f} Hz")
    print(f"{'method':<9} {'reached':<8} {'no collision':<13} {'pours in':<9} max tilt out")
    for method in Method:
        r = plan_transfer(prepared, instance, method).report
        print(
            f"{method.value:<9} {r.reached_goal!s:<8} {r.collision_free!s:<13} "
            f"{r.pours_in!s:<9} {r.max_tilt_outside_deg:.1f}°"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
