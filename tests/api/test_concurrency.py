"""The planning pool: health answers while plans run, overload is a 503, timeouts store nothing."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

from fastapi.testclient import TestClient

from api.support import plan_body
from app.service import PlanningService


@contextmanager
def held_planner(service: PlanningService) -> Iterator[tuple[threading.Event, threading.Event]]:
    """Make every plan wait for ``release`` after signalling ``started`` (no timing games)."""
    started, release = threading.Event(), threading.Event()
    original = service.plans._compute

    def waiting(*args: Any, **kwargs: Any) -> Any:
        started.set()
        assert release.wait(timeout=60), "test never released the planner"
        return original(*args, **kwargs)

    service.plans._compute = waiting  # type: ignore[method-assign]
    try:
        yield started, release
    finally:
        release.set()
        service.plans._compute = original  # type: ignore[method-assign]


def test_health_answers_while_plans_are_running(app_factory: Callable[..., TestClient]) -> None:
    client = app_factory(workers=2)
    service: PlanningService = client.app.state.service  # type: ignore[attr-defined]
    with held_planner(service) as (started, release), ThreadPoolExecutor(4) as pool:
        futures = [pool.submit(client.post, "/api/plans", json=plan_body()) for _ in range(3)]
        assert started.wait(timeout=60)
        health = client.get("/api/health")
        assert health.status_code == 200
        assert health.json()["running"] >= 1
        release.set()
        assert [f.result().status_code for f in futures] == [201, 201, 201]
    assert client.get("/api/health").json()["running"] == 0


def test_concurrent_plans_and_reads_all_succeed(app_factory: Callable[..., TestClient]) -> None:
    client = app_factory(workers=2, queue_limit=16)
    methods = ["cframe", "baseline"] * 4
    with ThreadPoolExecutor(10) as pool:
        plans = [pool.submit(client.post, "/api/plans", json=plan_body(method=m)) for m in methods]
        reads = [pool.submit(client.get, "/api/health") for _ in range(10)]
        lists = [pool.submit(client.get, "/api/plans") for _ in range(5)]
        assert all(f.result().status_code == 200 for f in reads + lists)
        created = [f.result() for f in plans]
    assert [r.status_code for r in created] == [201] * len(methods)
    ids = {r.json()["id"] for r in created}
    assert len(ids) == len(methods)
    assert {p["id"] for p in client.get("/api/plans").json()} == ids


def test_overload_is_503_with_retry_after(app_factory: Callable[..., TestClient]) -> None:
    client = app_factory(workers=1, queue_limit=1, retry_after_s=7)
    service: PlanningService = client.app.state.service  # type: ignore[attr-defined]
    with held_planner(service) as (started, release), ThreadPoolExecutor(2) as pool:
        running = pool.submit(client.post, "/api/plans", json=plan_body())
        assert started.wait(timeout=60)
        queued = pool.submit(client.post, "/api/plans", json=plan_body())
        _wait_until(lambda: service.status()["queued"] == 1)
        for path in ("/api/plans", "/api/plans/compare"):
            body = plan_body() if path == "/api/plans" else _compare_body()
            r = client.post(path, json=body)
            assert r.status_code == 503
            assert r.headers["retry-after"] == "7"
            assert "busy" in r.json()["detail"]
        assert client.get("/api/health").json()["queued"] == 1
        release.set()
        assert running.result().status_code == 201
        assert queued.result().status_code == 201
    # Capacity is back once the pool drained.
    assert client.post("/api/plans", json=plan_body(method="baseline")).status_code == 201


def test_timeout_is_503_and_stores_nothing(app_factory: Callable[..., TestClient]) -> None:
    client = app_factory(workers=1, plan_timeout_s=0.05)
    service: PlanningService = client.app.state.service  # type: ignore[attr-defined]
    with held_planner(service) as (_, release):
        r = client.post("/api/plans", json=plan_body())
        assert r.status_code == 503
        assert "longer than 0.05 s" in r.json()["detail"]
        assert r.headers["retry-after"]
        release.set()
    _wait_until(lambda: service.status()["running"] == 0 and service.status()["queued"] == 0)
    assert client.get("/api/plans").json() == []


def _compare_body() -> dict:
    body = plan_body()
    del body["method"]
    return body


def _wait_until(condition: Callable[[], bool], timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "condition not reached"
        time.sleep(0.01)
