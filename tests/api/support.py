"""Helpers shared by the API tests (constants, request bodies, upload parts)."""

from __future__ import annotations

import copy
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

from app.settings import Settings
from planner.data import DEMONSTRATIONS_DIR

DEMO_DIR = DEMONSTRATIONS_DIR
DEMO1 = DEMO_DIR / "demo1_soup_can_bowl"

# A reachable instance near the demonstration's own (passive at (0.82, 0.32) m).
PLAN_BODY: dict[str, Any] = {
    "demonstration_id": 1,
    "primary": {"preset": "tomato_soup_can"},
    "passive": {"preset": "bowl"},
    "passive_pose": {"x": 0.84, "y": 0.30, "yaw": 0.0},
    "method": "cframe",
    "options": {"tilt_threshold_deg": 40.0},
}


def make_settings(data_dir: Path, **overrides: Any) -> Settings:
    """Test settings: no scene; planner threads unless ``executor="process"`` is passed
    (worker processes take a second or two to start, which most tests do not need); the
    ``testserver`` host of Starlette's TestClient (and schemathesis) allowed."""
    values: dict[str, Any] = {
        "data_dir": data_dir,
        "scene_enabled": False,
        "executor": "thread",
        "allowed_hosts": "testserver",
        **overrides,
    }
    return Settings(**values)


def plan_body(**overrides: Any) -> dict[str, Any]:
    """:data:`PLAN_BODY` with top-level keys replaced."""
    body = copy.deepcopy(PLAN_BODY)
    body.update(overrides)
    return body


def demo_files(
    folder: Path = DEMO1, *, with_task: bool = True, **replace: bytes | str
) -> dict[str, tuple[str, bytes | str, str]]:
    """Multipart ``files=`` for an upload of ``folder``; ``replace`` swaps a part's content."""
    parts = {
        "joint_angles": ("joint_angles.csv", "text/csv"),
        "object_poses": ("object_poses.csv", "text/csv"),
    }
    if with_task:
        parts["task"] = ("task.json", "application/json")
    files: dict[str, tuple[str, bytes | str, str]] = {}
    for field, (filename, media) in parts.items():
        content = replace.get(field, (folder / filename).read_bytes())
        files[field] = (filename, content, media)
    return files


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


@dataclass
class ServerProcess:
    """``motion-transfer serve`` in a subprocess on loopback (see :func:`start_server`)."""

    process: subprocess.Popen[bytes]
    base: str
    port: int

    def stop(self) -> None:
        if self.process.poll() is None:
            stop_process(self.process)


def stop_process(process: subprocess.Popen[bytes]) -> None:
    """Ctrl-C for a server process, as a person stops it; killed if it has not exited 30 s
    later."""
    process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=30)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def start_server(data_dir: Path, **env: str) -> ServerProcess:
    """Start the real server (uvicorn, worker processes, no scene unless ``env`` asks) on a
    free loopback port with ``MOTION_TRANSFER_<KEY>`` variables from ``env``; wait for health."""
    port = free_port()
    environ = {k: v for k, v in os.environ.items() if not k.startswith("MOTION_TRANSFER_")}
    environ.update(MOTION_TRANSFER_SCENE_ENABLED="false", MOTION_TRANSFER_WORKERS="1")
    environ.update({f"MOTION_TRANSFER_{k.upper()}": v for k, v in env.items()})
    code = (
        "import sys; from app.cli.serve import serve; "
        f"sys.exit(serve(host='127.0.0.1', port={port}, data_dir={str(data_dir)!r}, "
        "log_level='warning'))"
    )
    process = subprocess.Popen([sys.executable, "-c", code], env=environ)
    server = ServerProcess(process, f"http://127.0.0.1:{port}", port)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"the server exited with status {process.returncode}")
        try:
            if httpx.get(f"{server.base}/api/health", timeout=2).status_code == 200:
                return server
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    server.stop()
    raise RuntimeError("the server did not answer within 120 s")


def descendants(pid: int) -> list[int]:
    """Every live process below ``pid`` (children, their children, …), from /proc."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def is_alive(pid: int) -> bool:
    """Running (a zombie, dead but not yet reaped, is not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def peak_rss_bytes(pid: int) -> int:
    """Peak resident memory of a process so far (``VmHWM``) [bytes]."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    raise ValueError(f"no VmHWM for process {pid}")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (``/proc/<pid>/stat``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def hold_memory(mib: int, seconds: float) -> int:
    """Touch ``mib`` MiB and hold it for ``seconds`` (a task for the worker pool's tests)."""
    block = bytearray(b"x" * (mib * 2**20))
    time.sleep(seconds)
    return len(block)
