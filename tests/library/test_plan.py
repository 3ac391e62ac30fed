"""Ranking and planning from a library of the shipped demonstrations."""

from __future__ import annotations

import dataclasses
import json

import pytest

from planner.document import PlanDocument
from planner.library import (
    AttemptOutcome,
    DemonstrationLibrary,
    LibraryBudget,
    LibraryError,
    MixedTaskKindsError,
    plan_from_library,
    rank_demonstrations,
    recorded_pose,
)
from planner.library.document import library_plan_to_dict
from planner.presets import parse_container
from planner.tasks import TaskKind
from planner.timing import time_parametrize
from planner.transfer import TaskInstance, plan_transfer

# Found by a seeded search over the shipped library: the nearest recording (demo4) fails
# here with a chips can, and demo3 (ranked next) passes.
HARD = (1.006, 0.357, 0.0)


def _instance(x: float, y: float, yaw: float = 0.0) -> TaskInstance:
    return TaskInstance.on_table(parse_container("chips_can"), parse_container("bowl"), x, y, yaw)


class _Prior:
    def __init__(self, best: str) -> None:
        self.best = best

    def success(self, demonstration: str, x: float, y: float) -> float | None:
        return 1.0 if demonstration == self.best else 0.25


def test_the_recording_made_where_the_bowl_stands_ranks_first(
    shipped_library: DemonstrationLibrary,
) -> None:
    for prepared in shipped_library:
        ranked = rank_demonstrations(shipped_library, _instance(*recorded_pose(prepared)))
        assert ranked[0].name == prepared.demo.name
        assert ranked[0].distance == pytest.approx(0.0, abs=1e-9)
        assert [r.rank for r in ranked] == list(range(len(shipped_library)))
        assert [r.distance for r in ranked] == sorted(r.distance for r in ranked)


def test_measured_success_outranks_distance_and_non_pours_go_last(
    shipped_library: DemonstrationLibrary,
) -> None:
    names = shipped_library.names
    instance = _instance(*recorded_pose(shipped_library.get(names[0])))
    ranked = rank_demonstrations(shipped_library, instance, _Prior(names[-1]))
    assert ranked[0].name == names[-1] and ranked[0].region_success == 1.0
    doubtful = dataclasses.replace(shipped_library.get(names[0]), warnings=("no pour",))
    library = DemonstrationLibrary((doubtful, *shipped_library.demonstrations[1:]))
    ranked = rank_demonstrations(library, instance)
    assert ranked[-1].name == names[0] and not ranked[-1].is_pour


def test_library_plan_takes_a_passing_recording_when_the_first_fails(
    shipped_library: DemonstrationLibrary,
) -> None:
    instance = _instance(*HARD)
    ranked = rank_demonstrations(shipped_library, instance)
    first = plan_transfer(shipped_library.get(ranked[0].name), instance)
    assert not first.report.passed  # the premise of this test
    lp = plan_from_library(shipped_library, instance)
    assert lp.passed and lp.demonstration != ranked[0].name
    assert lp.attempts[0].outcome is AttemptOutcome.FAILED and lp.attempts[0].reason
    taken = [a for a in lp.attempts if a.taken]
    assert [a.demonstration for a in taken] == [lp.demonstration]
    assert taken[0].outcome is AttemptOutcome.PASSED
    after = lp.attempts[taken[0].ranking.rank + 1 :]
    assert all(a.outcome is AttemptOutcome.NOT_TRIED and "not needed" in a.reason for a in after)
    doc = library_plan_to_dict(lp, include_path=False)
    assert doc["demonstration"] == lp.demonstration
    assert [a["demonstration"] for a in doc["library"]["attempts"]] == [r.name for r in ranked]
    read = PlanDocument.from_json_dict(json.loads(json.dumps(doc)))
    assert read.to_json_dict() == doc and read.library is not None
    assert read.demonstration == lp.demonstration
    assert [a.report for a in read.library.attempts] == [a.report for a in lp.attempts]
    # The caller's timing is the document's (the CLI's, timed once for the JSON and the CSV).
    timing = time_parametrize(lp.plan.q, 1.0)
    given = library_plan_to_dict(lp, False, 1.0, timing)
    assert given == library_plan_to_dict(lp, False, 1.0) != doc
    assert given["timing"]["duration_s"] == timing.duration_s


@pytest.mark.parametrize("where", [(0.75, 0.6), (0.9, 0.0), HARD[:2], (1.05, 0.7)])
def test_library_plan_never_fails_where_its_first_ranked_recording_passes(
    shipped_library: DemonstrationLibrary, where: tuple[float, float]
) -> None:
    instance = _instance(*where)
    first = rank_demonstrations(shipped_library, instance)[0].name
    alone = plan_transfer(shipped_library.get(first), instance).report.passed
    lp = plan_from_library(shipped_library, instance)
    assert lp.passed or not alone
    if alone:
        assert lp.demonstration == first and len(lp.tried) == 1


def test_the_budget_bounds_the_recordings_tried(shipped_library: DemonstrationLibrary) -> None:
    lp = plan_from_library(shipped_library, _instance(*HARD), budget=LibraryBudget(1))
    assert not lp.passed and len(lp.tried) == 1
    assert lp.reason is not None and lp.demonstration in lp.reason
    skipped = lp.attempts[1:]
    assert all(a.outcome is AttemptOutcome.NOT_TRIED and "budget" in a.reason for a in skipped)
    one_plan = plan_from_library(shipped_library, _instance(*HARD), budget=LibraryBudget(4, 1))
    assert one_plan.plans_computed == 1


def test_a_library_is_one_task_kind_with_unique_names(
    shipped_library: DemonstrationLibrary,
) -> None:
    pour, *others = shipped_library.demonstrations
    scoop = dataclasses.replace(others[0], kind=TaskKind.SCOOP)
    with pytest.raises(MixedTaskKindsError, match="scoop"):
        DemonstrationLibrary((pour, scoop))
    with pytest.raises(LibraryError, match="unique"):
        DemonstrationLibrary((pour, pour))
    with pytest.raises(LibraryError):
        DemonstrationLibrary(())
    with pytest.raises(LibraryError):
        LibraryBudget(0)
