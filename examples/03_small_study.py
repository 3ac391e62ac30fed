"""A small kinematic-simulation study: both methods on randomly sampled instances.

The paper's protocol in miniature (``motion-transfer experiment run`` runs the full one):
sample a primary and a passive super-ellipse container and a passive pose in the workspace,
plan the instance with both methods, and count per method how often the plan reaches its
goal, stays collision-free and pours in, and how far it tilts while outside the rim. The
random generator is seeded, so a run is reproducible.

    .venv/bin/python examples/03_small_study.py --instances 20 --seed 1
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from planner import (
    Container,
    Method,
    Plan,
    TaskInstance,
    plan_transfer,
    prepare_demonstration,
    read_demonstration,
)
from planner.data import DEMONSTRATIONS_DIR
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M


def sample_container(rng: np.random.Generator, height_m: tuple[float, float]) -> Container:
    """A super-ellipse with half-widths 3–8 cm, n in [1, 8] and a height in ``height_m``."""
    a, b = rng.uniform(0.03, 0.08, size=2)
    return Container(a=a, b=b, n=rng.uniform(1.0, 8.0), h=rng.uniform(*height_m))


def summary(plans: list[Plan]) -> str:
    reached = [p for p in plans if p.report.reached_goal]
    if not reached:
        return f"reached 0/{len(plans)}"
    free = sum(p.report.collision_free for p in reached)
    pours = sum(p.report.pours_in for p in reached)
    tilt = max(p.report.max_tilt_outside_deg for p in reached)
    return (
        f"reached {len(reached)}/{len(plans)}, collision-free {free}, pours in {pours}, "
        f"largest tilt outside {tilt:.1f}°"
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=10, help="sampled instances")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--demo", default="demo1_soup_can_bowl", help="shipped demonstration")
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    prepared = prepare_demonstration(read_demonstration(DEMONSTRATIONS_DIR / args.demo))
    plans: dict[Method, list[Plan]] = {m: [] for m in Method}
    for _ in range(args.instances):
        instance = TaskInstance.on_table(
            sample_container(rng, (0.06, 0.15)),
            sample_container(rng, (0.03, 0.12)),
            rng.uniform(*PASSIVE_WORKSPACE_X_M),
            rng.uniform(*PASSIVE_WORKSPACE_Y_M),
            rng.uniform(-np.pi, np.pi),
        )
        for method in Method:  # the same instance for both methods
            plans[method].append(plan_transfer(prepared, instance, method))
    for method, made in plans.items():
        print(f"{method.value:<9} {summary(made)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
