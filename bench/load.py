"""Load and soak test of the planning server on loopback (``make load``; not part of the tests).

Starts ``motion-transfer serve`` in a subprocess on 127.0.0.1 (a free port, a temporary data
directory, no 3D scene, a queue as long as there are clients), warms it up, records the
resident memory (RSS) of every process of the server (the API process, its planning workers,
multiprocessing's resource tracker), then for ``--soak-seconds`` runs ``--clients`` concurrent
clients that post plan requests back to back (one in ten a comparison, one in ten a read of
the plan list), while a separate process polls ``/api/health``; then records the RSS again.
Prints throughput, p50/p99 latency of the plans and of the health checks, every process's RSS
before and after, and the error count (5xx separately).

Target on a 2-core machine: 0 errors and 0 5xx at 64 clients, health p99 ≤ 50 ms while
planning, no process's RSS growing by more than 10 % over a 5-minute soak. The exit status is
0 when the target is met, 1 otherwise.

Then a scene soak (``--scene-tabs``, 0 to skip; ``--scene-only`` skips the plans): a server
with the 3D scene takes ``--scene-cycles`` cycles of ``--scene-tabs`` bare websocket tabs at
once (each sends the camera message a browser sends first, which builds its session, and reads
the scene until its session's last message, the one asking for the page's ``?plan=``), which
then close; the API process's RSS is read with the tabs
open and at rest (at least 10 s after they closed), each time once the server has settled (its
CPU idle: every session built, or every closed one freed). Tabs that got no scene (the scene
full, a refused connection) are counted apart. Target: the last cycle's resting RSS within
10 % of the first's (the memory of closed tabs is given back).

Usage::

    .venv/bin/python bench/load.py [--clients 64] [--soak-seconds 300] [--workers 2]
        [--scene-tabs 50] [--scene-cycles 5] [--scene-only]
"""

from __future__ import annotations

import argparse
import contextlib
import math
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

from app.scene.page_query import QUERY_TOKEN_PREFIX

REPO = Path(__file__).resolve().parents[1]
HOST = "127.0.0.1"
HEALTH_TARGET_P99_MS = 50.0
HEALTH_INTERVAL_S = 0.02
RSS_GROWTH_TARGET = 0.10  # of each process's RSS after the warm-up
WARM_UP_S = 20.0  # of load before the first RSS reading: caches and allocator pools fill

PRIMARIES = ["tomato_soup_can", "master_chef_can", "chips_can", "potted_meat_can"]
PASSIVES = ["bowl", "plate", "master_chef_can"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


def start_server(
    port: int, data_dir: Path, workers: int, queue_limit: int, scene_tabs: int = 0
) -> subprocess.Popen[bytes]:
    """``scene_tabs`` > 0: with the 3D scene on port + 1, taking that many tabs."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("MOTION_TRANSFER_")}
    env.update(
        MOTION_TRANSFER_SCENE_ENABLED="true" if scene_tabs else "false",
        MOTION_TRANSFER_VISER_PORT=str(port + 1),
        MOTION_TRANSFER_MAX_SCENE_TABS=str(max(1, scene_tabs)),
        MOTION_TRANSFER_WORKERS=str(workers),
        MOTION_TRANSFER_QUEUE_LIMIT=str(queue_limit),
        # Every client and the health poller come from 127.0.0.1: one peer address.
        MOTION_TRANSFER_MAX_CONNECTIONS_PER_CLIENT=str(queue_limit + 8),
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


def process_rss(pid: int) -> dict[int, tuple[str, int]]:
    """``{pid: (name, RSS bytes)}`` of ``pid`` and every process below it, from /proc."""
    children: dict[int, list[int]] = {}
    names: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        head, tail = stat.rsplit(")", 1)
        names[int(entry.name)] = head.split("(", 1)[1]
        children.setdefault(int(tail.split()[1]), []).append(int(entry.name))
    out: dict[int, tuple[str, int]] = {}
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            status = Path(f"/proc/{p}/status").read_text()
        except OSError:
            continue
        rss = next(
            (int(x.split()[1]) * 1024 for x in status.splitlines() if x.startswith("VmRSS")), 0
        )
        cmdline = Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        role = (
            "resource tracker"
            if "resource_tracker" in cmdline
            else "worker"
            if "multiprocessing" in cmdline
            else "API server"
            if p == pid
            else names.get(p, "?")
        )
        out[p] = (role, rss)
        todo.extend(children.get(p, []))
    return out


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
            kind = rng.random()
            started = time.perf_counter()
            try:
                if kind < 0.1:
                    r = client.get("/api/plans", params={"limit": 20})
                elif kind < 0.2:
                    del body["method"]
                    r = client.post("/api/plans/compare", json=body)
                else:
                    r = client.post("/api/plans", json=body)
            except httpx.HTTPError as exc:
                stats.error(type(exc).__name__)
                continue
            elapsed = time.perf_counter() - started
            if r.status_code not in (200, 201):
                stats.error(f"HTTP {r.status_code}")
                continue
            if kind < 0.1:
                continue
            doc = r.json()
            reports = [doc["report"]] if "report" in doc else [p["report"] for p in doc.values()]
            with stats.lock:
                stats.latencies_s.append(elapsed)
                for report in reports:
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


def run_clients(base: str, clients: int, seconds: float, stats: PlanStats) -> float:
    """``clients`` threads posting for ``seconds``; the wall time [s]."""
    started = time.monotonic()
    stop_at = started + seconds
    threads = [
        threading.Thread(target=plan_client, args=(base, seed, stop_at, stats))
        for seed in range(clients)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return time.monotonic() - started


SCENE_REST_S = 10.0  # after the tabs closed, at least, before the resting RSS is read
SCENE_TAB_BOUND_S = 300.0  # a failure bound for one cycle's tabs to get their scenes
# The server has settled when its API process used less than this share of one core over
# a window (sessions built, or closed and freed); the RSS is read then, never before.
SETTLED_CPU_SHARE = 0.05
SETTLE_WINDOW_S = 2.0
SETTLE_BOUND_S = 180.0


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far [s] (0 once it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def wait_settled(pid: int, at_least_s: float = 0.0) -> float | None:
    """Wait ``at_least_s``, then until process ``pid`` is idle for one
    :data:`SETTLE_WINDOW_S` window; the seconds waited, ``None`` if it never settled within
    :data:`SETTLE_BOUND_S`."""
    started = time.monotonic()
    time.sleep(at_least_s)
    while time.monotonic() - started < SETTLE_BOUND_S:
        before = cpu_seconds(pid)
        time.sleep(SETTLE_WINDOW_S)
        if cpu_seconds(pid) - before < SETTLED_CPU_SHARE * SETTLE_WINDOW_S:
            return time.monotonic() - started
    return None


@dataclass
class TabOutcome:
    received: int = 0  # bytes of the scene
    done: str = ""  # "built": its session was; "full": told the scene is full
    error: str = ""  # why the tab could not connect ("" when it did)


ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"
# The last thing a session sends when it is built: the script that asks for the page's
# ``?plan=`` (app/scene/page_query.py); or the note a tab past the cap gets.
SESSION_BUILT = QUERY_TOKEN_PREFIX.encode()
SCENE_FULL = b"scene is full"


def _scene_done(message: bytes | str) -> str:
    """``"built"`` when a websocket message of the scene is its session's last, ``"full"``
    when it is the note that the scene is full, else ``""`` (viser sends zstd frames of
    msgpack)."""
    data = message.encode() if isinstance(message, str) else message
    start = data.find(ZSTD_MAGIC)
    if start >= 0:
        import zstandard

        with contextlib.suppress(zstandard.ZstdError):
            data = zstandard.ZstdDecompressor().decompressobj().decompress(data[start:])
    return "built" if SESSION_BUILT in data else "full" if SCENE_FULL in data else ""


def _bare_tab(
    url: str, opened: threading.Barrier, close: threading.Event, out: list[TabOutcome]
) -> None:
    """One tab: the camera message, the scene read until it goes quiet, then held open until
    ``close``. Never raises: a refused or broken connection is noted in its outcome."""
    import viser
    from websockets.sync.client import connect

    from app.scene.viser_private import camera_message

    outcome = TabOutcome()
    out.append(outcome)
    waited = False  # the barrier is cyclic: each tab passes it once
    try:
        protocols = [f"viser-v{viser.__version__}"]
        # No keep-alive pings (a browser sends none): a server busy building 50 sessions
        # answers late, and the client would close the tab itself.
        with connect(
            url,
            subprotocols=protocols,  # type: ignore[arg-type]
            open_timeout=60,
            max_size=None,
            ping_interval=None,
        ) as ws:
            ws.send(camera_message())
            deadline = time.monotonic() + SCENE_TAB_BOUND_S
            while time.monotonic() < deadline and not outcome.done:
                try:
                    message = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
                except TimeoutError:
                    break
                outcome.received += len(message)
                outcome.done = _scene_done(message)
            waited = True
            _wait_barrier(opened)
            close.wait()
    except Exception as exc:  # refused past the cap, reset under load: counted, not raised
        if not waited:  # (a close the busy server answers late is no failure of the tab)
            outcome.error = f"{type(exc).__name__}: {exc}"[:120]
    finally:
        if not waited:
            _wait_barrier(opened)


def _wait_barrier(barrier: threading.Barrier) -> None:
    with contextlib.suppress(threading.BrokenBarrierError):
        barrier.wait(timeout=SCENE_TAB_BOUND_S + 60)


def _settled_note(waited: float | None) -> str:
    return f"{waited:5.0f} s" if waited is not None else "  NOT settled"


def scene_soak(port: int, pid: int, tabs: int, cycles: int) -> bool:
    """Cycles of ``tabs`` bare tabs on the scene; prints the API process's RSS per cycle and
    returns whether the last resting RSS is within 10 % of the first.

    Each RSS is read once the server has settled (:func:`wait_settled`): with the tabs open,
    after every session was built; at rest, after every closed session was freed. A reading
    taken before that would count sessions still building (or still being freed)."""
    url = f"ws://{HOST}:{port}/"
    resting: list[float] = []
    settled_every_time = every_tab_built = True
    print(f"scene:   {cycles} cycles of {tabs} bare tabs against {url}", flush=True)
    print(
        "         cycle  built  full  failed  scene/tab  settled   RSS open  settled  RSS at rest",
        flush=True,
    )
    for cycle in range(1, cycles + 1):
        opened, close = threading.Barrier(tabs + 1), threading.Event()
        outcomes: list[TabOutcome] = []
        threads = [
            threading.Thread(target=_bare_tab, args=(url, opened, close, outcomes), daemon=True)
            for _ in range(tabs)
        ]
        for t in threads:
            t.start()
        _wait_barrier(opened)
        open_waited = wait_settled(pid)
        open_rss = process_rss(pid).get(pid, ("", 0))[1]
        close.set()
        for t in threads:
            t.join()
        rest_waited = wait_settled(pid, at_least_s=SCENE_REST_S)
        rest_rss = process_rss(pid).get(pid, ("", 0))[1]
        settled_every_time &= open_waited is not None and rest_waited is not None
        resting.append(rest_rss)
        scenes = [o.received for o in outcomes if o.done == "built"]
        full = sum(o.done == "full" for o in outcomes)
        failed = len(outcomes) - len(scenes) - full
        every_tab_built &= failed == 0 and full == 0
        per_tab = np.mean(scenes) / 2**20 if scenes else 0.0
        print(
            f"         {cycle:5d} {len(scenes):6d} {full:5d} {failed:7d} {per_tab:6.2f} MiB "
            f"{_settled_note(open_waited)} {open_rss / 2**20:7.1f} MiB "
            f"{_settled_note(rest_waited)} {rest_rss / 2**20:8.1f} MiB",
            flush=True,
        )
        for error in sorted({o.error for o in outcomes if o.error}):
            print(f"           a tab failed: {error}", flush=True)
    if not resting or resting[0] <= 0:
        print("target: no resting RSS was read (the server is gone?): MISSED")
        return False
    growth = (resting[-1] - resting[0]) / resting[0]
    met = growth <= RSS_GROWTH_TARGET and settled_every_time and every_tab_built
    note = "" if settled_every_time else " (a reading was taken before the server settled)"
    if not every_tab_built:
        note += f" (not every one of the {tabs} tabs had its session built)"
    print(
        f"target (resting RSS of the last cycle within {100 * RSS_GROWTH_TARGET:g} % of the "
        f"first, {resting[0] / 2**20:.1f} MiB): {100 * growth:+.1f} %{note}, "
        f"{'met' if met else 'MISSED'}"
    )
    return met


def run_scene_soak(tabs: int, cycles: int, workers: int) -> bool:
    port = free_port()
    with tempfile.TemporaryDirectory(prefix="motion-transfer-scene-soak-") as tmp:
        server = start_server(port, Path(tmp), workers, queue_limit=16, scene_tabs=tabs)
        try:
            wait_ready(f"http://{HOST}:{port}", server)
            return scene_soak(port + 1, server.pid, tabs, cycles)
        finally:
            stop_server(server)


def stop_server(server: subprocess.Popen[bytes]) -> None:
    server.send_signal(signal.SIGINT)
    try:
        server.wait(timeout=30)
    except subprocess.TimeoutExpired:
        server.kill()
        server.wait()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=64)
    parser.add_argument(
        "--soak-seconds", type=float, default=300.0, help="seconds of load between RSS readings"
    )
    parser.add_argument("--workers", type=int, default=2, help="server planning workers")
    parser.add_argument("--scene-tabs", type=int, default=50, help="0: no scene soak")
    parser.add_argument("--scene-cycles", type=int, default=5)
    parser.add_argument("--scene-only", action="store_true", help="only the scene soak")
    args = parser.parse_args(argv)
    if not 1 <= args.clients <= 256 or not 1.0 <= args.soak_seconds <= 3600.0:
        parser.error("--clients must be in [1, 256] and --soak-seconds in [1, 3600] s")
    if not 0 <= args.scene_tabs <= 1000 or not 2 <= args.scene_cycles <= 100:
        parser.error("--scene-tabs must be in [0, 1000] and --scene-cycles in [2, 100]")
    if args.scene_only:
        return 0 if run_scene_soak(args.scene_tabs, args.scene_cycles, args.workers) else 1

    port = free_port()
    base = f"http://{HOST}:{port}"
    with tempfile.TemporaryDirectory(prefix="motion-transfer-load-") as tmp:
        server = start_server(port, Path(tmp), args.workers, queue_limit=args.clients)
        try:
            wait_ready(base, server)
            print(
                f"load: {args.clients} clients, warm-up {WARM_UP_S:g} s, soak "
                f"{args.soak_seconds:g} s against {base} ({args.workers} planning workers)",
                flush=True,
            )
            run_clients(base, args.clients, WARM_UP_S, PlanStats())
            rss_before = process_rss(server.pid)
            ctx = mp.get_context("spawn")
            receiver, sender = ctx.Pipe(duplex=False)
            poller = ctx.Process(target=health_poller, args=(base, args.soak_seconds, sender))
            stats = PlanStats()
            poller.start()
            wall_s = run_clients(base, args.clients, args.soak_seconds, stats)
            health_s, health_errors = receiver.recv()
            poller.join()
            time.sleep(1.0)  # let the last responses' buffers go
            rss_after = process_rss(server.pid)
        finally:
            stop_server(server)

    done = len(stats.latencies_s)
    plan_errors = sum(stats.errors.values())
    server_errors = sum(n for k, n in stats.errors.items() if k.startswith("HTTP 5"))
    errors = plan_errors + health_errors
    health_p99 = pct_ms(health_s, 99)
    print(
        f"plans:   {done} requests in {wall_s:.1f} s = {done / wall_s:.2f} /s "
        f"({len(stats.planning_s)} plans, {stats.reached} reached the goal)"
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
        f"errors:  {errors} (requests {plan_errors}{' — ' + detail if detail else ''}; "
        f"health {health_errors}); 5xx: {server_errors}"
    )
    worst_growth = 0.0
    print("RSS:     process            before      after   growth")
    for pid, (role, before) in sorted(rss_before.items()):
        after = rss_after.get(pid, (role, 0))[1]
        if pid not in rss_after:
            print(f"         {role:<16} {before / 2**20:7.1f} MiB      (gone: replaced)")
            worst_growth = math.inf
            continue
        growth = (after - before) / before if before else 0.0
        worst_growth = max(worst_growth, growth)
        print(
            f"         {role:<16} {before / 2**20:7.1f} MiB {after / 2**20:7.1f} MiB "
            f"{100 * growth:+6.1f} %"
        )
    met = errors == 0 and health_p99 <= HEALTH_TARGET_P99_MS and worst_growth <= RSS_GROWTH_TARGET
    print(
        f"target (0 errors, health p99 <= {HEALTH_TARGET_P99_MS:g} ms, RSS growth <= "
        f"{100 * RSS_GROWTH_TARGET:g} % per process over {args.soak_seconds:g} s): "
        f"{'met' if met else 'MISSED'}"
    )
    if args.scene_tabs:
        met = run_scene_soak(args.scene_tabs, args.scene_cycles, args.workers) and met
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
