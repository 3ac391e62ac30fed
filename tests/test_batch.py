"""The batch planner returns what plan_transfer returns, in input order."""

from __future__ import annotations

import dataclasses

import pytest

from planner.batch import BatchPlanner, plan_reports
from planner.errors import InvalidInputError
from planner.presets import parse_container
from planner.transfer import Method, PreparedDemonstration, TaskInstance, plan_transfer


def _instances() -> list[TaskInstance]:
    can, bowl = parse_container("tomato_soup_can"), parse_container("bowl")
    return [
        TaskInstance.on_table(can, bowl, x, y, yaw)
        for x, y, yaw in ((0.85, 0.3, 0.0), (0.75, 0.1, 0.4), (1.0, 0.6, -0.5), (0.9, -0.2, 0.2))
    ]


def _outcome(report: object) -> object:
    return dataclasses.replace(report, planning_time_s=0.0)  # type: ignore[type-var]


@pytest.mark.parametrize("workers", [1, 2])
def test_batch_reports_equal_single_plans(prepared1: PreparedDemonstration, workers: int) -> None:
    instances = _instances()
    for method in Method:
        expected = [_outcome(plan_transfer(prepared1, i, method).report) for i in instances]
        got = plan_reports(prepared1, instances, method, workers=workers)
        assert [_outcome(r) for r in got] == expected


def test_a_pool_plans_several_batches(prepared1: PreparedDemonstration) -> None:
    instances = _instances()
    with BatchPlanner(prepared1, workers=2) as planner:
        first = planner.plan(instances[:2])
        second = planner.plan(instances[2:], "baseline")
    assert len(first) == 2 and len(second) == 2
    assert [_outcome(r) for r in second] == [
        _outcome(plan_transfer(prepared1, i, Method.BASELINE).report) for i in instances[2:]
    ]


def test_bad_worker_count_is_rejected(prepared1: PreparedDemonstration) -> None:
    with pytest.raises(InvalidInputError, match="workers"):
        BatchPlanner(prepared1, workers=-1)
