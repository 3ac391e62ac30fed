"""Task detection table: what kind of task every available recording is, and on what evidence.

For every shipped demonstration (``assets/demonstrations``) and every folder given with
``--demo PATH`` (e.g. the real recordings ``/work/real/pour/d3`` … ``/work/real/scoop/d28``),
print its name, the kind the product recognises (``pour`` / ``scoop``, by
:func:`planner.tasks.recognise.recognise_task` as :func:`planner.transfer.prepare_demonstration`
calls it), whether it was declared (in ``task.json``), detected or unclear, what the
recording alone shows (beside a declaration), the evidence sentence (and any warning), and
the figures measured here with the project's own forward kinematics:

* ``low cm``: the lowest height of the gripper frame (``left_gripper``) above the passive's
  base over the recording [cm],
* ``axis cm``: the gripper's horizontal distance from the passive's axis at that moment [cm],
* ``tilt°``: the largest tilt of the tool's −x axis from world +Z (the container's axis with
  the reference grasp; a scoop rolls it past horizontal) [deg].

Run: ``.venv/bin/python bench/task_detection.py [--demo DIR ...] [--no-shipped]``
(``make bench-detect``). Nothing is written.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import Demonstration, read_demonstration
from planner.errors import PlannerError
from planner.robot import load_left_arm
from planner.se3 import invert
from planner.transfer import prepare_demonstration


@dataclass(frozen=True)
class Figures:
    """What the recording does near the passive (see the module docstring)."""

    lowest_cm: float
    axis_cm: float
    tilt_deg: float


def measure(demo: Demonstration) -> Figures:
    """The lowest gripper height above the passive's base, its distance from the passive's
    axis there, and the largest tilt of tool −x from vertical."""
    T_world_gripper = load_left_arm().fk_batch(demo.recording.q_left)
    T_passive_gripper = invert(np.asarray(demo.T_world_passive)) @ T_world_gripper
    height_m = T_passive_gripper[:, 2, 3]
    k = int(np.argmin(height_m))
    axis_m = float(np.hypot(*T_passive_gripper[k, :2, 3]))
    tilt_deg = np.degrees(np.arccos(np.clip(-T_world_gripper[:, 2, 0], -1.0, 1.0)))
    return Figures(float(height_m[k]) * 100, axis_m * 100, float(tilt_deg.max()))


@dataclass(frozen=True)
class Row:
    name: str
    kind: str
    how: str
    alone: str
    evidence: str
    figures: Figures | None


def row_of(folder: Path) -> Row:
    """The product's recognition (the one :func:`prepare_demonstration` makes, with the
    declared tool as the held object) and the measured figures of one folder."""
    try:
        demo = read_demonstration(folder)
        recognition = prepare_demonstration(demo).recognition
    except PlannerError as exc:
        return Row(display_name(folder), "—", "unreadable", "—", str(exc), None)
    if recognition is None:
        raise RuntimeError("prepare_demonstration gave no task recognition")
    how = {True: "declared", False: "detected"}[recognition.declared]
    how = "unclear" if recognition.ambiguous else how
    # What the recording alone shows, beside a declaration.
    alone = recognition.detected.value if recognition.detected is not None else "unclear"
    evidence = recognition.evidence + (
        f" — WARNING: {recognition.warning}" if recognition.warning else ""
    )
    return Row(display_name(folder), recognition.kind.value, how, alone, evidence, measure(demo))


def display_name(folder: Path) -> str:
    """The folder's name, with its parent's for the real recordings (``scoop/d3``)."""
    if folder.parent.resolve() == DEMONSTRATIONS_DIR.resolve():
        return folder.name
    return f"{folder.parent.name}/{folder.name}"


def print_table(rows: list[Row]) -> None:
    width = max(len(r.name) for r in rows)
    print(f"{'recording':<{width}}  kind   how         alone    low cm  axis cm  tilt°  evidence")
    for r in rows:
        f = r.figures
        figures = (
            f"{f.lowest_cm:6.1f}  {f.axis_cm:7.1f}  {f.tilt_deg:5.0f}"
            if f
            else f"{'':6}  {'':7}  {'':5}"
        )
        print(f"{r.name:<{width}}  {r.kind:<5}  {r.how:<10}  {r.alone:<7}  {figures}  {r.evidence}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demo", action="append", default=[], help="extra demonstration folder")
    parser.add_argument("--no-shipped", action="store_true", help="only the --demo folders")
    args = parser.parse_args()
    folders = (
        [] if args.no_shipped else sorted(p for p in DEMONSTRATIONS_DIR.iterdir() if p.is_dir())
    )
    folders += [Path(p) for p in args.demo]
    if not folders:
        print("no recordings: give --demo PATH or drop --no-shipped", file=sys.stderr)
        return 2
    print_table([row_of(folder) for folder in folders])
    return 0


if __name__ == "__main__":
    sys.exit(main())
