"""Robustness of baseline replays relative to a passive moved over the workspace.

For each shipped demonstration and each passive pose of an 8 × 10 grid over the workspace
(yaw 0), then of 100 poses drawn uniformly over it with a yaw uniform in [−45°, 45°] (the
study's range), plan the baseline transfer from the demonstration's start with the planner
as shipped and, where that re-routed, with re-routing off (``motion_options(reroute=False)``).
A miss is classed as out of reach when some transferred guiding pose has no IK solution
from 40 random starts. Prints the share of feasible replays that reach the goal and the
planning times. Every plan is given the approach check of the product
(:func:`planner.checks.approach_clearance`); for the re-routed ones it prints the tool path
against the detour bound (2 × the straight distance + 0.2 m), the lowest point of the held
container above the table and whether it touches the passive along the approach.
Run: ``.venv/bin/python bench/replay_grid.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from planner.checks import ApproachFigures, approach_clearance, approach_figures, approach_summary
from planner.data import DEMONSTRATIONS_DIR as DEMOS
from planner.demonstration import read_demonstration
from planner.motion import JointPath, MotionOptions, plan_through_poses, solve_ik_multistart
from planner.options import motion_options
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, load_left_arm
from planner.transfer import Method, TaskInstance, prepare_demonstration, transfer_guiding_poses

NO_REROUTE = motion_options(reroute=False)


def _ms(times: list[float]) -> str:
    if not times:
        return "—"
    return f"median {1000 * np.median(times):.1f} ms, max {1000 * max(times):.1f} ms"


def _where(x: float, y: float, yaw: float) -> str:
    return f"({x:.3f}, {y:.3f}, {np.degrees(yaw):+.0f}°)"


def _approach_ratio(path: JointPath) -> float:
    """Tool path length of the approach to the first guiding pose over the straight line."""
    P = path.T_world_gripper[: path.goal_rows[0] + 1, :3, 3]
    return float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)) / np.linalg.norm(P[-1] - P[0]))


def _grid(seed: int = 0) -> list[tuple[float, float, float]]:
    return [
        (float(x), float(y), 0.0)
        for x in np.linspace(*PASSIVE_WORKSPACE_X_M, 8)
        for y in np.linspace(*PASSIVE_WORKSPACE_Y_M, 10)
    ]


def _uniform(seed: int, count: int = 100) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(seed)
    return [
        (
            float(rng.uniform(*PASSIVE_WORKSPACE_X_M)),
            float(rng.uniform(*PASSIVE_WORKSPACE_Y_M)),
            float(rng.uniform(-np.pi / 4, np.pi / 4)),
        )
        for _ in range(count)
    ]


def main() -> None:
    print("8 × 10 grid, yaw 0:")
    run(_grid)
    print("\n100 uniform placements per demonstration, yaw in [−45°, 45°]:")
    run(_uniform)


def run(placements_of: Callable[[int], list[tuple[float, float, float]]]) -> None:
    arm = load_left_arm()
    rng = np.random.default_rng(0)
    totals = {"reached": 0, "direct": 0, "feasible": 0}
    times: dict[str, list[float]] = {"direct": [], "rerouted": [], "failed": []}
    ratios: list[float] = []
    figures: list[ApproachFigures] = []
    for seed, name in enumerate(("demo1_soup_can_bowl", "demo2_cracker_box_plate")):
        prepared = prepare_demonstration(read_demonstration(DEMOS / name))
        placements = placements_of(seed)
        reached = direct_reached = feasible = count = 0
        misses = []
        for x, y, yaw in placements:
            instance = TaskInstance.on_table(
                prepared.demo.task.primary, prepared.demo.task.passive, x, y, yaw
            )
            moved = transfer_guiding_poses(prepared, instance, Method.BASELINE)
            goals = moved.T_world_gripper
            check = approach_clearance(
                instance.primary,
                instance.passive,
                np.asarray(instance.T_world_passive),
                moved.T_gripper_primary,
            )
            started = time.perf_counter()
            path = plan_through_poses(arm, prepared.q_start, goals, approach_check=check)
            elapsed = time.perf_counter() - started
            direct = (
                plan_through_poses(arm, prepared.q_start, goals, NO_REROUTE)
                if path.rerouted
                else path
            )
            count += 1
            direct_reached += direct.converged
            if path.converged:
                reached += 1
                feasible += 1
                times["rerouted" if path.rerouted else "direct"].append(elapsed)
                if path.rerouted:
                    ratios.append(_approach_ratio(path))
                    T = path.T_world_gripper[: path.goal_rows[0] + 1]
                    bound = MotionOptions().detour_bound_m(
                        float(np.linalg.norm(T[-1, :3, 3] - T[0, :3, 3]))
                    )
                    figures.append(
                        approach_figures(
                            T,
                            bound,
                            instance.primary,
                            instance.passive,
                            np.asarray(instance.T_world_passive),
                            moved.T_gripper_primary,
                        )
                    )
                    misses.append(f"  re-routed at {_where(x, y, yaw)}: {direct.message}")
                continue
            times["failed"].append(elapsed)
            if all(solve_ik_multistart(arm, T, rng) is not None for T in goals):
                feasible += 1
                misses.append(f"  miss at {_where(x, y, yaw)}: {path.message}")
        print(
            f"{name}: reached {reached}/{count} poses; {feasible} feasible → "
            f"{reached / feasible:.1%} (without re-routing {direct_reached / feasible:.1%})"
        )
        print("\n".join(misses))
        totals["reached"] += reached
        totals["direct"] += direct_reached
        totals["feasible"] += feasible
    reached, feasible = totals["reached"], totals["feasible"]
    print(
        f"both: {reached}/{feasible} feasible replays reach the goal ({reached / feasible:.1%}); "
        f"without re-routing {totals['direct']}/{feasible} ({totals['direct'] / feasible:.1%})"
    )
    print(f"plan time, direct success: {_ms(times['direct'])}")
    print(f"plan time, re-routed success: {_ms(times['rerouted'])}")
    print(f"plan time, failure: {_ms(times['failed'])}")
    if ratios:
        print(
            f"re-routed approach: tool path {min(ratios):.1f}–{max(ratios):.1f} × the straight "
            "line from the start to the first guiding pose"
        )
    print(approach_summary(figures))


if __name__ == "__main__":
    main()
