"""``POST /api/feasibility``: a grid of plans over the workspace, in the pool, nothing stored."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.service import PlanningService
from planner.presets import get_preset
from planner.transfer import TaskInstance

BODY: dict[str, Any] = {
    "demonstration_id": 1,
    "primary": {"preset": "tomato_soup_can"},
    "passive": {"preset": "master_chef_can"},
    "yaw": 0.0,
    "method": "baseline",
    "grid": {"nx": 3, "ny": 2},
}


@pytest.mark.parametrize("executor", ["thread", "process"])
def test_cells_are_the_plans_of_the_service(
    app_factory: Callable[..., TestClient], executor: str
) -> None:
    client = app_factory(executor=executor, workers=1)
    service: PlanningService = client.app.state.service  # type: ignore[attr-defined]
    r = client.post("/api/feasibility", json=BODY)
    assert r.status_code == 200, r.text
    out = r.json()
    assert (out["grid"]["nx"], out["grid"]["ny"]) == (3, 2)
    cells = out["cells"]
    assert len(cells) == 6
    assert sum(out["counts"].values()) == 6
    assert cells[0]["y"] == cells[2]["y"] and cells[0]["x"] < cells[1]["x"] < cells[2]["x"]
    can, tall = get_preset("tomato_soup_can").container, get_preset("master_chef_can").container
    for cell in cells:
        # The same instance planned through the service (stored there, unlike the map).
        record = service.plan(
            1, TaskInstance.on_table(can, tall, cell["x"], cell["y"], 0.0), "baseline"
        )
        expected = (
            "passes"
            if record.export_refusal is None
            else "fails_checks"
            if record.report.reached_goal
            else "unreachable"
        )
        assert cell["outcome"] == expected
        assert cell["report"]["collision_free"] == record.report.collision_free
        assert (cell["reasons"] == []) == (expected == "passes")
    # The map stored nothing: only the six plans made above.
    assert service.count_plans() == 6


def test_default_grid_and_openapi(shared_client: TestClient) -> None:
    spec = shared_client.get("/openapi.json").json()
    op = spec["paths"]["/api/feasibility"]["post"]
    assert "503" in op["responses"] and "422" in op["responses"]
    schema = spec["components"]["schemas"]["GridIn"]["properties"]
    assert schema["nx"]["default"] == 10 and schema["nx"]["maximum"] == 20


@pytest.mark.parametrize(
    ("change", "status", "words"),
    [
        ({"grid": {"nx": 0, "ny": 3}}, 422, "nx"),
        ({"grid": {"nx": 21, "ny": 3}}, 422, "nx"),
        ({"method": "teleport"}, 422, "method"),
        ({"demonstration_id": 999}, 404, "999"),
        ({"yaw": "north"}, 422, "yaw"),
        ({"passive": {"a": -1, "b": 0.05, "n": 2, "h": 0.1}}, 422, "a"),
    ],
)
def test_bad_requests_are_4xx_with_the_reason(
    shared_client: TestClient, change: dict[str, Any], status: int, words: str
) -> None:
    r = shared_client.post("/api/feasibility", json={**BODY, **change})
    assert r.status_code == status, r.text
    assert words in r.text


def test_a_full_pool_is_503(app_factory: Callable[..., TestClient]) -> None:
    client = app_factory(workers=1, queue_limit=0, retry_after_s=3)
    service: PlanningService = client.app.state.service  # type: ignore[attr-defined]
    # A first map prepares the demonstration (≈ 1 s on a loaded machine), so that the refused
    # request below reaches the pool's admission at once, long before the blocker ends.
    assert client.post("/api/feasibility", json=BODY).status_code == 200
    blocker = service.pool.submit(time.sleep, 3.0)  # the one slot is taken
    r = client.post("/api/feasibility", json=BODY)
    blocker.result()
    assert r.status_code == 503 and r.headers["retry-after"] == "3"
    assert client.post("/api/feasibility", json=BODY).status_code == 200


def test_a_map_longer_than_its_time_limit_is_503_and_stops(
    app_factory: Callable[..., TestClient],
) -> None:
    client = app_factory(workers=1, plan_timeout_s=0.01, retry_after_s=2)
    service: PlanningService = client.app.state.service  # type: ignore[attr-defined]
    r = client.post("/api/feasibility", json={**BODY, "grid": {"nx": 20, "ny": 20}})
    assert r.status_code == 503 and "smaller grid" in r.json()["detail"]
    # The job let its pool slot go once it stopped.
    deadline = time.monotonic() + 30
    while service.status()["running"] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert service.status()["running"] == 0
