"""Plans made without storing them (the scene's), saved later, and where stored plans came from."""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest

from api.support import make_settings
from app.errors import Conflict
from app.service import PlanningService
from planner.errors import InvalidInputError
from planner.presets import get_preset
from planner.transfer import Method, TaskInstance


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[PlanningService]:
    svc = PlanningService(make_settings(tmp_path_factory.mktemp("sources"), workers=1))
    yield svc
    svc.close()


def _instance() -> TaskInstance:
    return TaskInstance.on_table(
        get_preset("tomato_soup_can").container, get_preset("bowl").container, 0.84, 0.30, 0.0
    )


def test_an_unsaved_plan_is_stored_only_when_saved(service: PlanningService) -> None:
    before = service.count_plans()
    record = service.plan_pooled(1, _instance(), "baseline")  # the scene's defaults
    assert record.id is None and record.created_at is None and record.source == "scene"
    assert record.document is not None and "path" in record.document
    assert service.count_plans() == before
    saved = service.save_plan(record)
    assert saved.id is not None and saved.source == "scene"
    assert service.count_plans() == before + 1
    stored = service.get_plan(saved.id)
    assert stored.source == "scene" and stored.report == record.report
    assert stored.document == record.document
    with pytest.raises(Conflict, match="already stored"):
        service.save_plan(saved)


def test_stored_plans_say_where_they_came_from(service: PlanningService) -> None:
    api = service.plan(1, _instance(), "baseline")
    scene = service.compare(1, _instance(), source="scene")
    assert service.get_plan(api.stored_id).source == "api"
    assert {service.get_plan(r.stored_id).source for r in scene.values()} == {"scene"}
    listed = {r.id: r.source for r in service.list_plans()}
    assert listed[api.id] == "api" and all(listed[r.id] == "scene" for r in scene.values())
    with pytest.raises(InvalidInputError, match="source"):
        service.plan(1, _instance(), source="elsewhere")


def test_plans_submitted_to_the_pool_come_back_as_documents(service: PlanningService) -> None:
    futures = [
        service.submit_plans(1, _instance(), (Method.BASELINE,)) for _ in range(2)
    ]  # workers + queue_limit admit both
    documents = [f.result(timeout=120) for f in futures]
    assert all(len(d) == 1 and d[0].method == "baseline" for d in documents)
    reports = [json.loads(d[0].report_json) for d in documents]
    for report in reports:
        report.pop("planning_time_s")
    assert reports[0] == reports[1]  # the same instance plans the same way
    assert service.status()["running"] == service.status()["queued"] == 0


def test_unsaved_records_of_a_comparison_can_be_saved_one_by_one(
    service: PlanningService,
) -> None:
    pair = service.compare_pooled(1, _instance())
    assert {r.id for r in pair.values()} == {None}
    saved = service.save_plan(pair["cframe"], source="api")
    assert service.get_plan(saved.stored_id).source == "api"
