"""Robustness of baseline replays relative to a passive moved over the workspace.

For each shipped demonstration and each passive pose of an 8 × 10 grid over the workspace,
plan the baseline transfer from the demonstration's start; a miss is classed as out of reach
when some transferred guiding pose has no IK solution from 40 random starts. Prints the share
of feasible replays that reach the goal. Run: ``.venv/bin/python bench/replay_grid.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.demonstration import read_demonstration
from planner.motion import plan_through_poses, solve_ik_multistart
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, load_left_arm
from planner.transfer import Method, TaskInstance, prepare_demonstration, transfer_guiding_poses

DEMOS = Path(__file__).resolve().parents[1] / "assets" / "demonstrations"


def main() -> None:
    arm = load_left_arm()
    rng = np.random.default_rng(0)
    total_reached = total_feasible = 0
    for name in ("demo1_soup_can_bowl", "demo2_cracker_box_plate"):
        prepared = prepare_demonstration(read_demonstration(DEMOS / name))
        reached = feasible = count = 0
        misses = []
        for x in np.linspace(*PASSIVE_WORKSPACE_X_M, 8):
            for y in np.linspace(*PASSIVE_WORKSPACE_Y_M, 10):
                instance = TaskInstance.on_table(
                    prepared.demo.task.primary, prepared.demo.task.passive, x, y, 0.0
                )
                goals = transfer_guiding_poses(prepared, instance, Method.BASELINE).T_world_gripper
                path = plan_through_poses(arm, prepared.q_start, goals)
                count += 1
                if path.converged:
                    reached += 1
                    feasible += 1
                elif all(solve_ik_multistart(arm, T, rng) is not None for T in goals):
                    feasible += 1
                    misses.append(f"  miss at ({x:.3f}, {y:.3f}): {path.message}")
        share = reached / feasible
        print(f"{name}: reached {reached}/{count} poses; {feasible} feasible → {share:.1%}")
        print("\n".join(misses))
        total_reached += reached
        total_feasible += feasible
    share = total_reached / total_feasible
    print(f"both: {total_reached}/{total_feasible} feasible replays reach the goal ({share:.1%})")


if __name__ == "__main__":
    main()
