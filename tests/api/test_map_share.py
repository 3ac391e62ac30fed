"""Feasibility maps on a real server: a map whose client goes away stops, and maps never
take a plan's place (the pool's background work, ``app/pool.py``)."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from api.support import ServerProcess, plan_body, start_server

# A whole 20 × 20 map: tens of seconds of work for the two workers.
MAP_BODY: dict[str, Any] = {
    "demonstration_id": 1,
    "primary": {"preset": "tomato_soup_can"},
    "passive": {"preset": "bowl"},
    "method": "baseline",
    "grid": {"nx": 20, "ny": 20},
}
# Stated (README, "Limits"): a map's job ends within 1 s of its client going away; the chunks
# already running in a worker (≤ 10 cells each) finish. Slack for a loaded 2-core machine.
STOP_S = 1.0
SLACK_S = 3.0
CHUNK_BOUND_S = 20.0


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    # A small queue: maps that counted against it would turn plans away at once.
    s = start_server(tmp_path_factory.mktemp("maps"), workers="2", queue_limit="1")
    yield s
    s.stop()


def _pool(server: ServerProcess) -> dict[str, Any]:
    status: dict[str, Any] = httpx.get(f"{server.base}/api/health", timeout=10).json()
    return status


def _open_map(server: ServerProcess) -> socket.socket:
    """Send a map request on a raw connection and return it unread."""
    body = json.dumps(MAP_BODY).encode()
    sock = socket.create_connection(("127.0.0.1", server.port))
    sock.sendall(
        b"POST /api/feasibility HTTP/1.1\r\nHost: 127.0.0.1\r\n"
        b"Content-Type: application/json\r\nContent-Length: %d\r\n\r\n%s" % (len(body), body)
    )
    return sock


def _wait_until(condition: Any, timeout_s: float) -> float:
    """Seconds until ``condition()`` held; fails after ``timeout_s``."""
    started = time.monotonic()
    while not condition():
        assert time.monotonic() - started < timeout_s, "not within the bound"
        time.sleep(0.05)
    return time.monotonic() - started


@pytest.mark.slow
def test_maps_whose_clients_went_away_stop(server: ServerProcess) -> None:
    # The first plans work (the workers may still be starting: that is not on the clock).
    assert httpx.post(f"{server.base}/api/plans", json=plan_body(), timeout=300).status_code == 201
    sockets = [_open_map(server) for _ in range(6)]
    _wait_until(lambda: _pool(server)["running"] > 0, 60)
    time.sleep(1.0)
    for sock in sockets:
        sock.close()
    # Nothing is queued for them any more within the stated second; what runs finishes.
    _wait_until(lambda: _pool(server)["queued"] == 0, STOP_S + SLACK_S)
    _wait_until(lambda: _pool(server)["running"] == 0, CHUNK_BOUND_S)
    time.sleep(1.0)  # and no job submits anything later
    assert _pool(server)["running"] == _pool(server)["queued"] == 0
    r = httpx.post(f"{server.base}/api/plans", json=plan_body(), timeout=60)
    assert r.status_code == 201, r.text


@pytest.mark.slow
def test_plans_are_admitted_and_served_while_maps_are_computed(server: ServerProcess) -> None:
    outcomes: list[int] = []

    def one_map() -> None:
        r = httpx.post(f"{server.base}/api/feasibility", json=MAP_BODY, timeout=600)
        outcomes.append(r.status_code)

    maps = [threading.Thread(target=one_map) for _ in range(3)]
    for thread in maps:
        thread.start()
    try:
        _wait_until(lambda: _pool(server)["running"] > 0, 60)
        # Three maps want 2 chunks each in flight: with a queue of 1 they would fill it.
        for _ in range(3):
            r = httpx.post(f"{server.base}/api/plans", json=plan_body(), timeout=120)
            assert r.status_code == 201, r.text
        assert not outcomes or set(outcomes) <= {200, 503}  # maps still running, or done
    finally:
        for thread in maps:
            thread.join(timeout=600)
    # A map may time out on a machine this busy (its chunks wait for plans), never 5xx else.
    assert set(outcomes) <= {200, 503} and len(outcomes) == 3
