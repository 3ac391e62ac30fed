"""The default pool of worker processes: same plans as threads, errors carried back, crashes."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator

import pytest
from fastapi.testclient import TestClient

from api.support import plan_body
from app.errors import NotFound
from app.options import PlanningOptions
from app.service import PlanningService
from app.worker import documents_in_process
from planner.demonstration import parse_joint_angles
from planner.errors import DemonstrationFormatError, UnknownPresetError
from planner.presets import get_preset
from planner.transfer import Method, TaskInstance


@pytest.fixture(scope="module")
def process_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    from api.support import make_settings
    from app.api.main import create_app

    settings = make_settings(tmp_path_factory.mktemp("proc"), executor="process", workers=2)
    with TestClient(create_app(settings)) as c:
        yield c


def _without_timing(report: dict) -> dict:
    return {k: v for k, v in report.items() if k != "planning_time_s"}


def test_processes_plan_exactly_like_threads(
    process_client: TestClient, shared_client: TestClient
) -> None:
    for method in ("cframe", "baseline"):
        body = plan_body(method=method)
        a = process_client.post("/api/plans", json=body)
        b = shared_client.post("/api/plans", json=body)
        assert a.status_code == b.status_code == 201, (a.text, b.text)
        assert _without_timing(a.json()["report"]) == _without_timing(b.json()["report"])
        assert a.json()["path"] == b.json()["path"]


def test_compare_in_processes(process_client: TestClient) -> None:
    body = plan_body()
    del body["method"]
    r = process_client.post("/api/plans/compare", json=body)
    assert r.status_code == 201, r.text
    assert {r.json()["cframe"]["method"], r.json()["baseline"]["method"]} == {"cframe", "baseline"}


def test_planner_errors_come_back_as_4xx(process_client: TestClient) -> None:
    r = process_client.post("/api/plans", json=plan_body(q_start=[0, 0, 0, -1.0, 0, 0, 0]))
    assert r.status_code == 422
    assert "joint limits" in r.json()["detail"]
    r = process_client.post("/api/plans", json=plan_body(demonstration_id=12345))
    assert r.status_code == 404


def test_a_crashed_worker_is_replaced(process_client: TestClient) -> None:
    service: PlanningService = process_client.app.state.service  # type: ignore[attr-defined]
    # Kill a worker process from inside, as a segfault in native code would.
    service.pool.submit(os._exit, 1)
    statuses = [
        process_client.post("/api/plans", json=plan_body(method="baseline")).status_code
        for _ in range(3)
    ]
    assert 500 not in statuses
    assert statuses[-1] == 201, statuses
    assert set(statuses) <= {201, 503}


def test_errors_raised_in_a_worker_arrive_with_their_attributes(
    process_client: TestClient,
) -> None:
    service: PlanningService = process_client.app.state.service  # type: ignore[attr-defined]
    with pytest.raises(UnknownPresetError) as preset:
        service.pool.submit(get_preset, "teapot").result(timeout=60)
    assert preset.value.name == "teapot" and "bowl" in preset.value.choices
    with pytest.raises(DemonstrationFormatError) as csv:
        service.pool.submit(parse_joint_angles, "time\n", "up/joint_angles.csv").result(timeout=60)
    assert csv.value.path == "up/joint_angles.csv" and csv.value.line == 1
    with pytest.raises(NotFound, match="demonstration 999999 not found"):
        instance = TaskInstance.on_table(
            get_preset("chips_can").container, get_preset("bowl").container, 0.9, 0.0, 0.0
        )
        future = service.pool.submit(
            documents_in_process, 999999, instance, (Method.CFRAME,), PlanningOptions()
        )
        future.result(timeout=60)


def test_plan_requests_of_both_pools_are_admitted_alike(
    app_factory: Callable[..., TestClient],
) -> None:
    client = app_factory(executor="process", workers=1, queue_limit=0)
    assert client.get("/api/health").json()["capacity"] == 1
    assert client.post("/api/plans", json=plan_body(method="baseline")).status_code == 201


def test_worker_processes_grade_uploads_and_stored_demonstrations(
    process_client: TestClient,
) -> None:
    from api.support import demo_files

    r = process_client.post("/api/demonstrations", files=demo_files(), data={"name": "graded"})
    assert r.status_code == 201, r.text
    assert r.json()["quality"]["grade"] == "good"
    quality = None
    deadline = time.monotonic() + 60.0
    while quality is None and time.monotonic() < deadline:  # a shipped one, in the background
        quality = process_client.get("/api/demonstrations/2").json()["quality"]
        time.sleep(0.1)
    assert quality is not None and quality["probes"] > 0
