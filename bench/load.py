"""Load test of the planning server on loopback (``make load``; not part of the tests).

Starts ``motion-transfer serve`` in a subprocess on 127.0.0.1 (a free port, a temporary data
directory, no 3D scene), then for ``--duration`` seconds runs ``--clients`` concurrent clients
that post plan requests back to back, while a separate process polls ``/api/health``. Prints
throughput, p50/p99 latency of the plan requests and of the health checks, and the error count.

Target on a 2-core machine: 0 errors at 16 clients, health p99 ≤ 50 ms while planning. The exit
status is 0 when the target is met, 1 otherwise.

Usage::

    .venv/bin/python bench/load.py [--clients 16] [--duration 25] [--workers 2]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import numpy as np

REPO = Path(__file__).resolve().parents[1]
HOST = "127.0.0.1"
HEALTH_TARGET_P99_MS = 50.0
HEALTH_INTERVAL_S = 0.02

PRIMARIES = ["tomato_soup_can", "master_chef_can", "chips_can", "potted_meat_can"]
PASSIVES = ["bowl", "plate", "master_chef_can"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


def start_server(port: int, data_dir: Path, workers: int) -> subprocess.Popen[bytes]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MOTION_TRANSFER_")}
    env.update(
        MOTION_TRANSFER_SCENE_ENABLED="false",
        MOTION_TRANSFER_WORKERS=str(workers),
        PYTHONPATH=str(REPO),
    )
    code = (
        "import sys; from app.cli.serve import serve; "
        f"sys.exit(serve(host={HOST!r}, port={port}, data_dir={str(data_dir)!r}, "
        "log_level='warning'))"
    )
    return subprocess.Popen([sys.executable, "-c", code], cwd=REPO, env=env)


def wait_ready(base: str, server: subprocess.Popen[bytes], timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise SystemExit(f"server exited with status {server.returncode}")
        try:
            if httpx.get(f"{base}/api/health", timeout=1.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise SystemExit("server did not become ready")


def plan_request(rng: random.Random) -> dict[str, Any]:
    """A plan around the demonstrations' passive poses, where most instances are reachable."""
    return {
        "demonstration_id": rng.choice([1, 2]),
        "primary": {"preset": rng.choice(PRIMARIES)},
        "passive": {"preset": rng.choice(PASSIVES)},
        "passive_pose": {
            "x": rng.uniform(0.75, 0.95),
            "y": rng.uniform(0.0, 0.5),
            "yaw": rng.uniform(-0.5, 0.5),
        },
        "method": rng.choice(["cframe", "baseline"]),
    }


@dataclass
class PlanStats:
    latencies_s: list[float] = field(default_factory=list)
    planning_s: list[float] = field(default_factory=list)
    reached: int = 0
    errors: dict[str, int] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def error(self, kind: str) -> None:
        with self.lock:
            self.errors[kind] = self.errors.get(kind, 0) + 1


def plan_client(base: str, seed: int, stop_at: float, stats: PlanStats) -> None:
    rng = random.Random(seed)
    with httpx.Client(base_url=base, timeout=120.0) as client:
        while time.monotonic() < stop_at:
            body = plan_request(rng)
            started = time.perf_counter()
            try:
                r = client.post("/api/plans", json=body)
            except httpx.HTTPError as exc:
                stats.error(type(exc).__name__)
                continue
            elapsed = time.perf_counter() - started
            if r.status_code != 201:
                stats.error(f"HTTP {r.status_code}")
                continue
            report = r.json()["report"]
            with stats.lock:
                stats.latencies_s.append(elapsed)
                stats.planning_s.append(float(report["planning_time_s"]))
                stats.reached += bool(report["reached_goal"])


def health_poller(base: str, duration_s: float, out: Any) -> None:
    """Runs in its own process, so the clients' work does not delay its measurements."""
    latencies: list[float] = []
    errors = 0
    stop_at = time.monotonic() + duration_s
    with httpx.Client(base_url=base, timeout=10.0) as client:
        while time.monotonic() < stop_at:
            started = time.perf_counter()
            try:
                ok = client.get("/api/health").status_code == 200
            except httpx.HTTPError:
                ok = False
            elapsed = time.perf_counter() - started
            if ok:
                latencies.append(elapsed)
            else:
                errors += 1
            time.sleep(max(0.0, HEALTH_INTERVAL_S - elapsed))
    out.send((latencies, errors))


def pct_ms(values: list[float], q: float) -> float:
    return float(np.percentile(values, q) * 1000.0) if values else float("nan")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=16)
    parser.add_argument("--duration", type=float, default=25.0, help="seconds of load")
    parser.add_argument("--workers", type=int, default=2, help="server planning workers")
    args = parser.parse_args(argv)
    if not 1 <= args.clients <= 256 or not 1.0 <= args.duration <= 600.0:
        parser.error("--clients must be in [1, 256] and --duration in [1, 600] s")

    port = free_port()
    base = f"http://{HOST}:{port}"
    with tempfile.TemporaryDirectory(prefix="motion-transfer-load-") as tmp:
        server = start_server(port, Path(tmp), args.workers)
        try:
            wait_ready(base, server)
            # Warm up: prepare both demonstrations before measuring.
            for demo_id in (1, 2):
                httpx.post(
                    f"{base}/api/plans",
                    json={**plan_request(random.Random(0)), "demonstration_id": demo_id},
                    timeout=120.0,
                )
            print(
                f"load: {args.clients} clients for {args.duration:g} s against {base} "
                f"({args.workers} planning workers)",
                flush=True,
            )
            ctx = mp.get_context("spawn")
            receiver, sender = ctx.Pipe(duplex=False)
            poller = ctx.Process(target=health_poller, args=(base, args.duration, sender))
            stats = PlanStats()
            started = time.monotonic()
            stop_at = started + args.duration
            poller.start()
            threads = [
                threading.Thread(target=plan_client, args=(base, seed, stop_at, stats))
                for seed in range(args.clients)
            ]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            wall_s = time.monotonic() - started
            health_s, health_errors = receiver.recv()
            poller.join()
        finally:
            server.send_signal(signal.SIGINT)
            try:
                server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()

    done = len(stats.latencies_s)
    plan_errors = sum(stats.errors.values())
    errors = plan_errors + health_errors
    health_p99 = pct_ms(health_s, 99)
    print(
        f"plans:   {done} in {wall_s:.1f} s = {done / wall_s:.2f} plans/s "
        f"({stats.reached} reached the goal)"
    )
    print(
        f"         latency p50 {pct_ms(stats.latencies_s, 50):.0f} ms, "
        f"p99 {pct_ms(stats.latencies_s, 99):.0f} ms; "
        f"planning time p50 {pct_ms(stats.planning_s, 50):.0f} ms"
    )
    print(
        f"health:  {len(health_s)} checks, p50 {pct_ms(health_s, 50):.1f} ms, "
        f"p99 {health_p99:.1f} ms, max {pct_ms(health_s, 100):.1f} ms"
    )
    detail = ", ".join(f"{k}: {v}" for k, v in sorted(stats.errors.items()))
    print(
        f"errors:  {errors} (plans {plan_errors}{' — ' + detail if detail else ''}; "
        f"health {health_errors})"
    )
    met = errors == 0 and health_p99 <= HEALTH_TARGET_P99_MS
    print(
        f"target (0 errors, health p99 <= {HEALTH_TARGET_P99_MS:g} ms): "
        f"{'met' if met else 'MISSED'}"
    )
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
