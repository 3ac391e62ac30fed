"""Plan one new task instance from a shipped demonstration.

Reads demonstration #1 (tomato soup can → bowl), moves its pour onto a coffee can poured
into a bowl standing elsewhere on the table, plans it with C-frames and prints the verdict:
reached, collision-free, poured in, and the largest tilt while outside the rim.

    .venv/bin/python examples/01_plan_one_instance.py --x 0.9 --y 0.1 --yaw 0.3
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from planner import (
    TaskInstance,
    get_preset,
    plan_transfer,
    prepare_demonstration,
    read_demonstration,
)
from planner.data import DEMONSTRATIONS_DIR


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demo", default="demo1_soup_can_bowl", help="shipped demonstration")
    parser.add_argument("--primary", default="master_chef_can", help="preset of the held container")
    parser.add_argument("--passive", default="bowl", help="preset of the receiving container")
    parser.add_argument("--x", type=float, default=0.9, help="passive x on the table [m]")
    parser.add_argument("--y", type=float, default=0.1, help="passive y on the table [m]")
    parser.add_argument("--yaw", type=float, default=0.0, help="passive yaw [rad]")
    args = parser.parse_args(argv)

    demo = read_demonstration(DEMONSTRATIONS_DIR / args.demo)
    prepared = prepare_demonstration(demo)  # guiding poses and C-frames, once per demonstration
    instance = TaskInstance.on_table(
        get_preset(args.primary).container,
        get_preset(args.passive).container,
        args.x,
        args.y,
        args.yaw,
    )
    plan = plan_transfer(prepared, instance, "cframe")
    r = plan.report
    print(f"{demo.name}: {len(prepared.guiding)} guiding poses → {r.path_steps} path steps")
    print(f"status            {r.status}")
    if not r.reached_goal:
        print(f"                  {r.message}")
    print(f"collision-free    {r.collision_free}")
    print(f"pours in          {r.pours_in}  (tilt threshold {r.tilt_threshold_deg:g}°)")
    print(f"max tilt outside  {r.max_tilt_outside_deg:.1f}°")
    print(f"planning time     {r.planning_time_s * 1000:.1f} ms")
    return 0 if r.reached_goal else 1


if __name__ == "__main__":
    raise SystemExit(main())
