"""GET /api/health, GET /api/objects, /docs, the static landing page and the scene link."""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from api.support import make_settings
from app.api import main as app_main
from app.api.main import create_app
from planner.presets import load_presets


def test_health_reports_version_uptime_and_idle_pool(shared_client: TestClient) -> None:
    r = shared_client.get("/api/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok"
    assert body["version"] == app_main.app_version()
    assert body["uptime_s"] >= 0.0
    assert body["workers"] == 2
    assert body["ready"] == 2  # threads: ready at once
    assert body["capacity"] == 2 + 16
    assert body["running"] == 0 and body["queued"] == 0


def test_objects_lists_every_preset_with_geometry(shared_client: TestClient) -> None:
    r = shared_client.get("/api/objects")
    assert r.status_code == 200
    got = {o["name"]: o for o in r.json()}
    presets = load_presets()
    assert set(got) == set(presets)
    for name, preset in presets.items():
        c = got[name]["container"]
        assert (c["a"], c["b"], c["n"], c["h"]) == (
            preset.container.a,
            preset.container.b,
            preset.container.n,
            preset.container.h,
        )
        assert got[name]["role"] == preset.role


def test_openapi_docs_are_served(shared_client: TestClient) -> None:
    assert shared_client.get("/docs").status_code == 200
    paths = shared_client.get("/openapi.json").json()["paths"]
    for path in (
        "/api/health",
        "/api/objects",
        "/api/demonstrations",
        "/api/demonstrations/{demo_id}",
        "/api/plans",
        "/api/plans/compare",
        "/api/plans/{plan_id}",
        "/api/plans/{plan_id}/csv",
    ):
        assert path in paths


def test_unknown_route_is_json_404(shared_client: TestClient) -> None:
    r = shared_client.get("/api/nothing-here")
    assert r.status_code == 404
    assert "detail" in r.json()


def test_static_index_is_mounted_after_the_api(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    static = tmp_path / "static"
    static.mkdir()
    (static / "index.html").write_text("<h1>motion-transfer</h1>")
    monkeypatch.setattr(app_main, "STATIC_DIR", static)
    with TestClient(create_app(make_settings(tmp_path / "data"))) as c:
        page = c.get("/")
        assert page.status_code == 200
        assert "motion-transfer" in page.text
        assert c.get("/api/health").json()["status"] == "ok"
        # The fallback does not swallow API errors: unknown API paths stay JSON 404s, a known
        # path with the wrong method stays 405 with every allowed method.
        assert c.get("/api/nothing").json()["detail"] == "Not Found"
        assert c.delete("/anything").status_code == 404
        r = c.put("/api/plans")
        assert r.status_code == 405 and r.headers["allow"] == "GET, POST"


def test_no_static_mount_without_index(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(app_main, "STATIC_DIR", tmp_path / "missing")
    with TestClient(create_app(make_settings(tmp_path / "data"))) as c:
        assert c.get("/").status_code == 404


def test_scene_link_is_404_when_the_scene_is_disabled(shared_client: TestClient) -> None:
    r = shared_client.get("/scene", follow_redirects=False)
    assert r.status_code == 404
    assert "disabled" in r.json()["detail"]


def test_lifespan_starts_and_stops_the_scene_with_the_shared_service(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[str, Any]] = []

    class Handle:
        port = 8099
        url = "http://127.0.0.1:8099/"

        def stop(self) -> None:
            calls.append(("stop", None))

    def start_scene(service: Any, settings: Any) -> Handle:
        calls.append(("start", (service, settings)))
        return Handle()

    fake = types.ModuleType("app.scene")
    fake.start_scene = start_scene  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "app.scene", fake)
    settings = make_settings(tmp_path / "data", scene_enabled=True, viser_port=8099)
    app = create_app(settings)
    with TestClient(app) as c:
        assert calls and calls[0][0] == "start"
        service, got_settings = calls[0][1]
        assert service is app.state.service and got_settings is settings
        # The scene link redirects to the viser port, keeping the plan id.
        plan_id = _one_plan(c)
        r = c.get(f"/scene?plan={plan_id}", follow_redirects=False)
        assert r.status_code == 307
        assert r.headers["location"] == f"http://testserver:8099/?plan={plan_id}"
        assert c.get("/scene?plan=999", follow_redirects=False).status_code == 404
    assert calls[-1] == ("stop", None)


def _one_plan(c: TestClient) -> int:
    from api.support import plan_body

    r = c.post("/api/plans", json=plan_body(method="baseline"))
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def test_health_does_not_wait_for_the_request_thread_pool(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Every thread of the request pool busy (here: its one thread, held by a slow sync read):
    # health answers from the event loop all the same (its dependencies are async).
    import threading

    import anyio

    service = client.app.state.service  # type: ignore[attr-defined]
    entered, release = threading.Event(), threading.Event()
    original = service.list_plans

    def slow_list(*args: Any, **kwargs: Any) -> Any:
        entered.set()
        release.wait(30)
        return original(*args, **kwargs)

    async def one_thread() -> None:
        anyio.to_thread.current_default_thread_limiter().total_tokens = 1

    client.portal.call(one_thread)  # type: ignore[union-attr]
    monkeypatch.setattr(service, "list_plans", slow_list)
    reader = threading.Thread(target=lambda: client.get("/api/plans"))
    reader.start()
    try:
        assert entered.wait(30)
        answered: list[int] = []
        probe = threading.Thread(
            target=lambda: answered.append(client.get("/api/health").status_code)
        )
        probe.start()
        probe.join(10)
        assert answered == [200], "health waited for the thread pool"
    finally:
        release.set()
        reader.join(30)
