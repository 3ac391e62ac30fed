"""What the task kinds share (:mod:`planner.tasks.base`): the words for collisions, the
narrowing of a demonstrated wander, and that a kind has every rule."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner.presets import parse_container
from planner.tasks import TaskKind
from planner.tasks.base import TaskRules, wander_scale
from planner.tasks.pour import POUR, POUR_FIT_FRACTION
from planner.tasks.scoop import SCOOP
from planner.transfer import PlanReport, PreparedDemonstration


def _hitting(task: TaskKind) -> PlanReport:
    """A plan of ``task`` that did its task but hits the passive at steps 4 and 5 of 10 and
    goes into the table."""
    return PlanReport(
        status="converged",
        reached_goal=True,
        message="",
        collision_free=False,
        colliding_steps=(4, 5),
        table_collision_free=False,
        pours_in=True,
        pour_start_index=None,
        max_tilt_outside_deg=0.0,
        tilt_threshold_deg=40.0,
        planning_time_s=0.0,
        iterations=1,
        path_steps=10,
        task=task.value,
        tip_enters=True,
        carried_level=True,
    )


@pytest.mark.parametrize(
    ("rules", "held", "hit"),
    [
        (POUR, "the held container", "the passive"),
        (SCOOP, "the tool", "the passive's wall or bottom"),
    ],
)
def test_collisions_are_worded_with_each_kinds_held_object(
    rules: TaskRules, held: str, hit: str
) -> None:
    report = _hitting(rules.kind)
    assert rules.refusal(report) == [
        f"{held} hits {hit} at 2 steps from step 4",
        f"{held} goes into the table",
    ]
    assert rules.failure_reasons(report)[0] == f"{held} hits {hit} (2 of 10 steps)"
    clear = replace(report, collision_free=True, colliding_steps=())
    assert rules.refusal(clear) == [f"{held} goes into the table"]


def test_the_narrowed_wander_fits_the_fraction_of_the_opening(
    prepared2: PreparedDemonstration,
) -> None:
    """Demonstration #2's lip wanders ~9 cm over its plate; into a round 5 cm can the scale
    brings the farthest of it to the fraction of the can's radius (a circle's inscribed
    radius is its own)."""
    can = parse_container("master_chef_can")
    scale = wander_scale(prepared2, can.rim_polyline, POUR_FIT_FRACTION)
    rows = np.asarray(prepared2.pour_rows, dtype=bool)
    offsets = prepared2.recorded.cframe_xy_passive[rows] - prepared2.cframes.T_passive_cframe[:2, 3]
    wander = float(np.max(np.linalg.norm(offsets, axis=1)))
    assert scale < 1.0
    assert scale * wander == pytest.approx(POUR_FIT_FRACTION * can.a, rel=1e-9)
    assert wander_scale(prepared2, parse_container("0.3,0.3,2,0.03").rim_polyline, 0.6) == 1.0


def test_a_kind_without_every_rule_cannot_be_made() -> None:
    class Unfinished(TaskRules):
        kind = TaskKind.POUR

    with pytest.raises(TypeError, match="abstract"):
        Unfinished()  # type: ignore[abstract]
