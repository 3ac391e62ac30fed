"""A fixed set of plans whose results must survive speed-ups (issue 14).

The fixture ``tests/data/plans_before.npz`` was written by this module from the code as it
was before the performance work (main b0a4547); :mod:`tests.test_plan_regression` plans the
same set again and compares. Regenerate only when an algorithm change is intended, and say
why in the commit:

    .venv/bin/python tests/plan_fixture.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import read_demonstration
from planner.presets import load_presets
from planner.transfer import Method, Plan, TaskInstance, plan_transfer, prepare_demonstration

FIXTURE = Path(__file__).resolve().parent / "data" / "plans_before.npz"
DEMOS = (
    "demo1_soup_can_bowl",
    "demo2_cracker_box_plate",
    "demo3_soup_can_bowl_side_left",
    "demo4_soup_can_bowl_side_right",
)
INSTANCES_PER_DEMO = 6
_PRIMARIES = ("tomato_soup_can", "master_chef_can", "chips_can", "sugar_box", "potted_meat_can")
_PASSIVES = ("bowl", "plate", "skillet", "pitcher")


def fixture_instances(demo_index: int) -> list[TaskInstance]:
    """Seeded instances of one demonstration (containers and passive poses vary)."""
    presets = load_presets()
    rng = np.random.default_rng(1400 + demo_index)
    out = []
    for i in range(INSTANCES_PER_DEMO):
        out.append(
            TaskInstance.on_table(
                presets[_PRIMARIES[(i + demo_index) % len(_PRIMARIES)]].container,
                presets[_PASSIVES[i % len(_PASSIVES)]].container,
                float(rng.uniform(0.706, 1.08)),
                float(rng.uniform(-0.237, 0.783)),
                float(np.radians(rng.uniform(-45.0, 45.0))),
            )
        )
    return out


def plan_key(demo: str, index: int, method: Method) -> str:
    return f"{demo}/{index}/{method.value}"


def plans() -> dict[str, Plan]:
    """Every plan of the fixture set, by :func:`plan_key`."""
    out: dict[str, Plan] = {}
    for d, name in enumerate(DEMOS):
        prepared = prepare_demonstration(read_demonstration(DEMONSTRATIONS_DIR / name))
        for i, instance in enumerate(fixture_instances(d)):
            for method in Method:
                out[plan_key(name, i, method)] = plan_transfer(prepared, instance, method)
    return out


def verdict(plan: Plan) -> np.ndarray:
    """The report's outcome as numbers: status code, reached, collision-free, table-free,
    pours in, rerouted, candidates tried, iterations, path rows, first colliding step."""
    r = plan.report
    statuses = ("converged", "joint_limit", "iteration_limit", "no_progress")
    return np.array(
        [
            statuses.index(r.status),
            r.reached_goal,
            r.collision_free,
            r.table_collision_free,
            r.pours_in,
            r.rerouted,
            r.candidates_tried,
            r.iterations,
            r.path_steps,
            r.colliding_steps[0] if r.colliding_steps else -1,
        ],
        dtype=np.int64,
    )


def main() -> None:
    arrays: dict[str, np.ndarray] = {}
    for key, plan in plans().items():
        arrays[f"{key}/q"] = plan.q
        arrays[f"{key}/verdict"] = verdict(plan)
        arrays[f"{key}/max_tilt_outside_deg"] = np.array(plan.report.max_tilt_outside_deg)
    FIXTURE.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(FIXTURE, **arrays)
    print(f"wrote {len(arrays) // 3} plans to {FIXTURE}")


if __name__ == "__main__":
    main()
