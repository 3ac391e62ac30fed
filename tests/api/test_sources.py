"""Plans made without storing them (the scene's), saved later, and where stored plans came from."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator

import numpy as np
import pytest

from api.support import make_settings
from app.api.convert import request_body
from app.errors import Conflict
from app.options import PlanningOptions
from app.service import PlanJob, PlanningService
from planner.cframes import LipRule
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
    job = PlanJob(1, _instance(), (Method.BASELINE,))
    record = service.plans.run(job, store=False, source="scene")[0]  # what the scene does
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
    both = (Method.CFRAME, Method.BASELINE)
    pair = {r.method: r for r in service.plans.run(PlanJob(1, _instance(), both), store=False)}
    assert {r.id for r in pair.values()} == {None}
    saved = service.save_plan(pair["cframe"], source="api")
    assert service.get_plan(saved.stored_id).source == "api"


def test_a_plan_made_without_a_request_keeps_its_job_typed(service: PlanningService) -> None:
    q_start = np.array([1.0, -0.2, -0.7, 1.5, 1.9, -1.0, -0.5])
    instance = dataclasses.replace(_instance(), q_start=q_start)
    options = PlanningOptions(tilt_threshold_deg=35.0, reroute=False, lip_rule=LipRule.PAPER)
    (saved,) = service.plans.run(PlanJob(1, instance, (Method.BASELINE,), options), source="scene")
    job = service.get_plan(saved.stored_id, include_path=False).job
    assert job is not None and job.demonstration_id == 1 and job.methods == (Method.BASELINE,)
    assert job.options == options
    assert job.instance.primary == instance.primary and job.instance.passive == instance.passive
    np.testing.assert_allclose(job.instance.T_world_passive, instance.T_world_passive)
    np.testing.assert_allclose(np.asarray(job.instance.q_start), q_start)
    # The API answers with its own request layout, as if the plan had been asked through it.
    body = request_body(service.get_plan(saved.stored_id, include_path=False))
    assert body["passive_pose"] == pytest.approx({"x": 0.84, "y": 0.30, "yaw": 0.0})
    assert body["method"] == "baseline" and body["options"]["lip_rule"] == "paper"
    assert body["primary"]["a"] == pytest.approx(instance.primary.a)
    assert body["q_start"] == pytest.approx(q_start.tolist())
    # A plan asked with a request keeps the caller's own layout (no job to read back).
    (api,) = service.plans.run(PlanJob(1, _instance()), request={"primary": {"preset": "x"}})
    assert api.job is None and request_body(api) == {"primary": {"preset": "x"}, "method": "cframe"}
