"""Example transfers of the shipped demonstrations to real-object pairs, as a Markdown table.

Then one line on the re-routed plans among them: tool path of the approach against the detour
bound (2 × the straight distance + 0.2 m), the held container's lowest point above the table
and contact with the passive. Run: ``.venv/bin/python bench/transfer_examples.py``.
"""

from __future__ import annotations

import numpy as np

from planner.checks import ApproachFigures, approach_figures, approach_summary
from planner.data import DEMONSTRATIONS_DIR as DEMOS
from planner.demonstration import read_demonstration
from planner.motion import MotionOptions
from planner.presets import parse_container
from planner.transfer import (
    Method,
    Plan,
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    plan_transfer,
    prepare_demonstration,
)

# (demonstration, primary, passive, passive pose (x [m], y [m], yaw [rad]))
CASES = [
    ("demo1_soup_can_bowl", "tomato_soup_can", "bowl", (0.82, 0.32, 0.0)),
    ("demo1_soup_can_bowl", "chips_can", "bowl", (0.90, 0.00, 0.0)),
    ("demo1_soup_can_bowl", "master_chef_can", "bowl", (0.75, 0.50, 0.0)),
    ("demo1_soup_can_bowl", "potted_meat_can", "pitcher", (0.95, 0.20, 0.5)),
    ("demo1_soup_can_bowl", "sugar_box", "skillet", (0.85, 0.40, 0.3)),
    ("demo1_soup_can_bowl", "tomato_soup_can", "master_chef_can", (0.80, 0.10, 0.0)),
    # In front and to the right: the baseline's direct screws run the wrist into its limits;
    # re-routed at the first, and at the second only approaches beyond the detour bound exist.
    ("demo1_soup_can_bowl", "tomato_soup_can", "bowl", (0.759, -0.124, 0.0)),
    ("demo1_soup_can_bowl", "tomato_soup_can", "bowl", (0.734, -0.165, 0.57)),
    ("demo2_cracker_box_plate", "cracker_box", "plate", (0.86, 0.22, 0.3)),
    ("demo2_cracker_box_plate", "sugar_box", "bowl", (0.90, 0.10, 0.0)),
    ("demo2_cracker_box_plate", "chips_can", "skillet", (0.80, 0.35, 0.0)),
    ("demo2_cracker_box_plate", "tomato_soup_can", "bowl", (0.95, 0.30, -0.3)),
]


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _row(demo: str, method: Method, pair: str, pose: tuple[float, ...], r: PlanReport) -> str:
    cells = [
        demo.split("_")[0],
        method.value,
        pair,
        "({:.2f}, {:.2f}, {:.1f})".format(*pose),
        "yes" if r.reached_goal else r.status,
        _yes(r.collision_free),
        _yes(r.pours_in),
        f"{r.max_tilt_outside_deg:.1f}°",
        f"{r.planning_time_s * 1000:.0f} ms",
    ]
    return "| " + " | ".join(cells) + " |"


def rerouted_figures(plan: Plan) -> ApproachFigures:
    """:class:`ApproachFigures` of a re-routed plan's approach (rows heading to the first
    guiding pose, that pose included)."""
    T = plan.T_world_gripper[plan.segment == 0]
    direct_m = float(np.linalg.norm(T[-1, :3, 3] - T[0, :3, 3]))
    inst = plan.instance
    return approach_figures(
        T,
        MotionOptions().detour_bound_m(direct_m),
        inst.primary,
        inst.passive,
        np.asarray(inst.T_world_passive),
        plan.T_gripper_primary,
    )


def main() -> None:
    prepared: dict[str, PreparedDemonstration] = {}
    print(
        "| demo | method | primary → passive | pose (x, y, yaw) | reached | collision-free "
        "| pours in | max tilt out | time |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    figures: list[ApproachFigures] = []
    for demo, primary, passive, pose in CASES:
        if demo not in prepared:
            prepared[demo] = prepare_demonstration(read_demonstration(DEMOS / demo))
        instance = TaskInstance.on_table(parse_container(primary), parse_container(passive), *pose)
        for method in Method:
            plan = plan_transfer(prepared[demo], instance, method)
            print(_row(demo, method, f"{primary} → {passive}", pose, plan.report))
            if plan.report.rerouted:
                figures.append(rerouted_figures(plan))
    print()
    print(approach_summary(figures))


if __name__ == "__main__":
    main()
