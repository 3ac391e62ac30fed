"""The server against hostile or careless clients, on a real uvicorn server in a subprocess:
bounded memory and time per upload, stalled connections closed, Host and Origin checks,
the token, workers that die with the server."""

from __future__ import annotations

import os
import signal
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient
from helpers import jumping_arm_texts

from api.support import (
    ServerProcess,
    cpu_seconds,
    demo_files,
    descendants,
    is_alive,
    peak_rss_bytes,
    plan_body,
    start_server,
)
from app.api.main import create_app
from app.cli.serve import serve

# The stated bounds (README, "Limits"): an upload is processed or refused within these. The
# time is the server's CPU time (API process and workers): wall time on a loaded 2-core machine
# (load 20 while the fuzz and a soak ran) measured the other jobs, 28 s for the same upload.
UPLOAD_RSS_BOUND_BYTES = 1024 * 2**20
UPLOAD_CPU_BOUND_S = 10.0
# The server's own deadline, so that the machine's load does not trip it (the bound above is
# the work's).
PLAN_TIMEOUT_S = 300.0
HEADER_TIMEOUT_S = 2.0
BODY_TIMEOUT_S = 2.0
# Slack for a loaded 2-core machine on top of a stated timeout [s].
CLOSE_SLACK_S = 3.0


PLAN_EXAMPLE = {
    "demonstration_id": 1,
    "primary": {"preset": "tomato_soup_can"},
    "passive": {"preset": "bowl"},
    "passive_pose": {"x": 0.84, "y": 0.3, "yaw": 0.0},
}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    s = start_server(
        tmp_path_factory.mktemp("server"),
        header_timeout_s=str(HEADER_TIMEOUT_S),
        body_timeout_s=str(BODY_TIMEOUT_S),
        plan_timeout_s=str(PLAN_TIMEOUT_S),
    )
    # The time bounds below are the upload's, not the worker's start-up (loading the kernels
    # and the built-in demonstrations: 10–20 s on a loaded 2-core machine), so one plan is
    # made first; it waits as long as the start-up takes.
    warm = httpx.post(f"{s.base}/api/plans", json=PLAN_EXAMPLE, timeout=300)
    assert warm.status_code == 201, warm.text
    yield s
    s.stop()


def _worker_pids(server: ServerProcess) -> list[int]:
    return [p for p in descendants(server.process.pid) if is_alive(p)]


def _timed_upload(server: ServerProcess, texts: tuple[str, str, str], name: str) -> httpx.Response:
    """Upload a recording; assert the server (API, workers) spent at most the CPU time bound on
    it and that no server process ever passed the memory bound."""
    joints, poses, task = texts
    assert len(joints) < 5 * 2**20  # under the file size limit
    files = {
        "joint_angles": ("joint_angles.csv", joints, "text/csv"),
        "object_poses": ("object_poses.csv", poses, "text/csv"),
        "task": ("task.json", task, "application/json"),
    }
    pids = [server.process.pid, *_worker_pids(server)]
    before = sum(cpu_seconds(p) for p in pids)
    r = httpx.post(
        f"{server.base}/api/demonstrations",
        files=files,
        data={"name": name},
        timeout=2 * PLAN_TIMEOUT_S,
    )
    assert _worker_pids(server) == pids[1:], "a worker was replaced: its CPU time is lost"
    assert sum(cpu_seconds(p) for p in pids) - before < UPLOAD_CPU_BOUND_S
    for pid in [server.process.pid, *_worker_pids(server)]:
        assert peak_rss_bytes(pid) < UPLOAD_RSS_BOUND_BYTES, pid
    return r


@pytest.mark.slow
def test_a_jumping_arm_upload_is_refused_in_bounded_time_and_memory(
    server: ServerProcess,
) -> None:
    r = _timed_upload(server, jumping_arm_texts(24_000), "jumping")  # 4.7 MiB
    assert r.status_code == 422, r.text
    assert "moves too far between rows" in r.json()["detail"]
    names = [d["name"] for d in httpx.get(f"{server.base}/api/demonstrations").json()]
    assert "jumping" not in names


@pytest.mark.slow
def test_a_recording_just_inside_the_replay_budget_is_processed_in_bounds(
    server: ServerProcess,
) -> None:
    # A jump every 20 rows: ~1.8 replay steps a row, under the 2 allowed; the longest replay
    # a file under the size limit can ask for.
    r = _timed_upload(server, jumping_arm_texts(24_000, hold_rows=20), "slow jumps")
    assert r.status_code == 201, r.text


def test_a_stalled_request_is_closed_within_the_header_timeout(server: ServerProcess) -> None:
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        sock.settimeout(HEADER_TIMEOUT_S + CLOSE_SLACK_S + 5)
        started = time.monotonic()
        sock.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # never finished
        closed = _trickle_until_closed(sock, b"X-Slow: 1\r\n", every_s=0.5)
        assert closed, "the server kept the stalled connection open"
        assert time.monotonic() - started < HEADER_TIMEOUT_S + CLOSE_SLACK_S


def test_a_stalled_body_is_closed_within_the_body_timeout(server: ServerProcess) -> None:
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        sock.settimeout(BODY_TIMEOUT_S + CLOSE_SLACK_S + 5)
        sock.sendall(
            b"POST /api/plans HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            b"Content-Length: 100000\r\n\r\n{"
        )
        started = time.monotonic()
        closed = _trickle_until_closed(sock, b" ", every_s=0.5)
        assert closed, "the server kept the stalled upload open"
        assert time.monotonic() - started < BODY_TIMEOUT_S + CLOSE_SLACK_S
    # Meanwhile and after, the server answers.
    assert httpx.get(f"{server.base}/api/health").status_code == 200


def _trickle_until_closed(sock: socket.socket, chunk: bytes, every_s: float) -> bool:
    """Send ``chunk`` every ``every_s`` until the server closes the connection (True) or the
    socket's timeout passes (False)."""
    limit = time.monotonic() + (sock.gettimeout() or 30.0)
    while time.monotonic() < limit:
        try:
            sock.sendall(chunk)
        except (BrokenPipeError, ConnectionResetError):
            return True
        sock.settimeout(every_s)
        try:
            if sock.recv(65536) == b"":
                return True
        except TimeoutError:
            pass
        except ConnectionResetError:
            return True
    return False


def test_a_foreign_host_is_refused(server: ServerProcess) -> None:
    r = httpx.get(f"{server.base}/api/plans", headers={"Host": "attacker.example"})
    assert r.status_code == 400
    assert "attacker.example" in r.json()["detail"]
    assert "MOTION_TRANSFER_ALLOWED_HOSTS" in r.json()["detail"]
    r = httpx.get(f"{server.base}/scene", headers={"Host": "attacker.example:8000"})
    assert r.status_code == 400  # no redirect to whatever host the request named
    for host in ("localhost", f"127.0.0.1:{server.port}", f"localhost:{server.port}"):
        assert httpx.get(f"{server.base}/api/health", headers={"Host": host}).status_code == 200


def test_cross_origin_writes_are_refused(server: ServerProcess) -> None:
    foreign = {"Origin": "http://attacker.example"}
    r = httpx.post(f"{server.base}/api/plans", json=plan_body(), headers=foreign, timeout=60)
    assert r.status_code == 403
    assert "cross-origin" in r.json()["detail"]
    r = httpx.post(
        f"{server.base}/api/demonstrations",
        files=demo_files(),
        data={"name": "from a web page"},
        headers=foreign,
        timeout=60,
    )
    assert r.status_code == 403
    r = httpx.delete(f"{server.base}/api/plans/1", headers={"Origin": "null"})
    assert r.status_code == 403
    # Another port of an allowed host is another origin too.
    r = httpx.post(
        f"{server.base}/api/plans",
        json=plan_body(),
        headers={"Origin": "http://127.0.0.1:1"},
        timeout=60,
    )
    assert r.status_code == 403
    # The server's own origin, and no Origin at all (curl, scripts), are fine.
    own = {"Origin": server.base}
    r = httpx.post(f"{server.base}/api/plans", json=plan_body(), headers=own, timeout=120)
    assert r.status_code == 201, r.text
    assert r.json()["source"] == "api"
    assert httpx.get(f"{server.base}/api/plans", headers=foreign).status_code == 200  # reads


DEATH_DEADLINE_S = 60.0


@pytest.mark.slow
def test_workers_die_with_the_server(tmp_path: Path) -> None:
    server = start_server(tmp_path, workers="2")
    try:
        children = _worker_pids(server)
        assert len(children) >= 2  # the two workers (and multiprocessing's resource tracker)
        os.kill(server.process.pid, signal.SIGKILL)
        server.process.wait()
        # Generous: a worker still importing the planner when the server dies reads its
        # lifeline's EOF only once its imports are done (0.3–3 s idle, more on a busy machine:
        # one CI run at load 10 took over 5 s). Orphans that never exit still fail.
        deadline = time.monotonic() + DEATH_DEADLINE_S
        while any(is_alive(p) for p in children) and time.monotonic() < deadline:
            time.sleep(0.05)
        survivors = [p for p in children if is_alive(p)]
        assert not survivors, (
            f"processes alive {DEATH_DEADLINE_S:.0f} s after kill -9 of the server: {survivors}"
        )
    finally:
        for pid in descendants(server.process.pid):
            os.kill(pid, signal.SIGKILL)
        server.stop()


def test_a_token_guards_every_write(tmp_path: Path) -> None:
    from api.support import make_settings

    settings = make_settings(tmp_path / "data", token="s3cret-token")
    with TestClient(create_app(settings)) as client:
        r = client.post("/api/plans", json=plan_body())
        assert r.status_code == 401
        assert r.headers["www-authenticate"] == "Bearer"
        wrong = {"Authorization": "Bearer guess"}
        assert client.post("/api/plans", json=plan_body(), headers=wrong).status_code == 401
        assert client.delete("/api/plans/1").status_code == 401
        assert client.get("/api/plans").status_code == 200  # reads need none
        right = {"Authorization": "Bearer s3cret-token"}
        assert client.post("/api/plans", json=plan_body(), headers=right).status_code == 201


def test_a_non_loopback_host_needs_a_token_or_an_explicit_yes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    status = serve(host="0.0.0.0", port=0, data_dir=tmp_path)
    assert status == 2
    err = capsys.readouterr().err
    assert "refusing to listen on 0.0.0.0" in err and "MOTION_TRANSFER_TOKEN" in err
    # With a token it goes on to the next check (the port is taken: exit 2 before serving).
    with socket.socket() as taken:
        taken.bind(("0.0.0.0", 0))
        taken.listen()
        port = taken.getsockname()[1]
        monkeypatch.setenv("MOTION_TRANSFER_TOKEN", "t")
        assert serve(host="0.0.0.0", port=port, data_dir=tmp_path) == 2
        assert "already in use" in capsys.readouterr().err
        monkeypatch.delenv("MOTION_TRANSFER_TOKEN")
        assert (
            serve(host="0.0.0.0", port=port, data_dir=tmp_path, allow_remote_without_token=True)
            == 2
        )
        assert "already in use" in capsys.readouterr().err


def _raw_status(port: int, request: bytes) -> int:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(request)
        head = sock.recv(4096)
    return int(head.split(b" ", 2)[1])


def test_a_doubled_host_or_origin_on_the_scene_handshake_is_400(tmp_path: Path) -> None:
    import viser

    from api.support import free_port, make_settings
    from app.scene.viser_private import serve_hooks
    from app.security import handshake_check

    port = free_port()
    with serve_hooks(check=handshake_check(make_settings(tmp_path))):
        scene = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        upgrade = (
            b"Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
            b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n"
        )
        host = f"Host: 127.0.0.1:{port}\r\n".encode()
        own = f"Origin: http://127.0.0.1:{port}\r\n".encode()
        doubled_host = b"GET / HTTP/1.1\r\n" + host + b"Host: attacker.example\r\n"
        doubled_origin = b"GET / HTTP/1.1\r\n" + host + own + own
        assert _raw_status(port, doubled_host + upgrade) == 400
        assert _raw_status(port, doubled_origin + upgrade) == 400
        assert _raw_status(port, doubled_host + b"\r\n") == 400  # the page too
        assert _raw_status(port, b"GET / HTTP/1.1\r\n" + host + own + upgrade) == 101
    finally:
        scene.stop()
