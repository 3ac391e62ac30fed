"""Slow clients and log floods: the connection cap on a real server, the repeat filter."""

from __future__ import annotations

import logging
import select
import socket
import threading
import time
from pathlib import Path

import httpx
import pytest

from api.support import start_server
from app.connections import RepeatFilter


def test_connections_past_the_cap_are_closed_at_once(tmp_path: Path) -> None:
    server = start_server(tmp_path, max_connections="3", header_timeout_s="30")
    idle: list[socket.socket] = []
    try:
        time.sleep(0.5)  # the readiness probe's connection is gone
        idle = [socket.create_connection(("127.0.0.1", server.port)) for _ in range(3)]
        time.sleep(0.5)
        extra = socket.create_connection(("127.0.0.1", server.port))
        extra.settimeout(5)
        started = time.monotonic()
        try:
            closed = extra.recv(1) == b""
        except ConnectionResetError:
            closed = True
        assert closed and time.monotonic() - started < 2.0
        extra.close()
        for s in idle:  # once they go, the server answers again
            s.close()
        time.sleep(0.5)
        assert httpx.get(f"{server.base}/api/health", timeout=10).status_code == 200
    finally:
        for s in idle:
            s.close()
        server.stop()


# The attack of issue 23: one client (its own address) reopening every silent socket it can.
ATTACK_SOCKETS = 300
PROBES = 60
PROBE_INTERVAL_S = 0.2
ANSWERED_TARGET = 0.95


def _attack(port: int, stop: threading.Event, opened: list[int]) -> None:
    """Hold up to ATTACK_SOCKETS silent connections from 127.0.0.2, reopening closed ones."""
    held: list[socket.socket] = []
    try:
        while not stop.is_set():
            while len(held) < ATTACK_SOCKETS and not stop.is_set():
                try:
                    held.append(
                        socket.create_connection(
                            ("127.0.0.1", port), timeout=1, source_address=("127.0.0.2", 0)
                        )
                    )
                    opened[0] += 1
                except OSError:
                    break
            readable, _, _ = select.select(held, [], [], 0.05)  # closed by the server
            for sock in readable:
                sock.close()
                held.remove(sock)
    finally:
        for sock in held:
            sock.close()


@pytest.mark.slow
def test_one_client_holding_silent_sockets_leaves_the_others_answered(tmp_path: Path) -> None:
    # Defaults (256 connections, 64 per client); a short header timeout so that the attack
    # goes through several rounds of closed and reopened sockets.
    server = start_server(tmp_path, header_timeout_s="2")
    stop, opened = threading.Event(), [0]
    attacker = threading.Thread(target=_attack, args=(server.port, stop, opened))
    try:
        attacker.start()
        time.sleep(1.0)
        answered = 0
        for _ in range(PROBES):
            try:
                r = httpx.get(f"{server.base}/api/health", timeout=2)
                answered += r.status_code == 200
            except httpx.HTTPError:
                pass
            time.sleep(PROBE_INTERVAL_S)
        assert opened[0] > 64  # the attacker did try for more than its share
        assert answered >= ANSWERED_TARGET * PROBES, f"{answered} of {PROBES} answered"
    finally:
        stop.set()
        attacker.join()
        server.stop()


def _record(msg: str, level: int = logging.WARNING) -> logging.LogRecord:
    return logging.LogRecord("uvicorn.error", level, __file__, 1, msg, None, None)


def test_a_repeated_warning_is_let_through_a_few_times_per_interval() -> None:
    now = [100.0]
    flt = RepeatFilter(burst=3, interval_s=10.0, clock=lambda: now[0])
    passed = [flt.filter(_record("Invalid HTTP request received.")) for _ in range(1000)]
    assert sum(passed) == 3 and passed[:3] == [True] * 3
    assert flt.filter(_record("another message"))  # counted on its own
    assert flt.filter(_record("boom", logging.ERROR))  # errors always pass
    now[0] += 10.0
    after = _record("Invalid HTTP request received.")
    assert flt.filter(after)
    assert "997 similar message(s) suppressed" in after.getMessage()
