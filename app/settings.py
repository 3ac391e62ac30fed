"""Server settings from ``MOTION_TRANSFER_*`` environment variables (pydantic-settings).

Every field can be set as ``MOTION_TRANSFER_<FIELD>`` (e.g. ``MOTION_TRANSFER_PORT=9000``);
``motion-transfer serve`` options override the environment. Defaults are safe for a desktop:
loopback only, a per-user data directory created on first run.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

__all__ = ["DB_FILENAME", "Settings", "default_data_dir"]

DB_FILENAME = "motion_transfer.sqlite3"


def default_data_dir() -> Path:
    """``$XDG_DATA_HOME/motion-transfer``, else ``~/.local/share/motion-transfer``."""
    base = os.environ.get("XDG_DATA_HOME", "").strip()
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".local" / "share"
    return root / "motion-transfer"


class Settings(BaseSettings):
    """Attributes:
    host: Interface the REST API binds to.
    port: TCP port of the REST API (0 lets the OS choose; tests and the load script only).
    viser_port: TCP port of the viser 3D scene.
    data_dir: Folder holding the SQLite database; created on first run.
    workers: Planning workers (each owns its own arm model).
    executor: ``"process"`` (default): workers are processes at a lower CPU priority, so
        planning never holds the server's GIL; ``"thread"``: threads of the server process
        (lighter, used by tests that pause the planner).
    queue_limit: Plan requests allowed to wait for a free worker; beyond that → 503.
    plan_timeout_s: Longest a client waits for one plan before a 503 [s].
    retry_after_s: ``Retry-After`` sent with a 503 [s].
    max_upload_bytes: Largest accepted demonstration file [bytes] (each file).
    worker_memory_limit_mb: Resident memory a worker process may reach while it runs a
        request [MiB]; past it the worker is killed and replaced, the request gets a 422.
    scene_enabled: Start the viser scene in the same process.
    allowed_hosts: ``Host`` names (and the origins' host names) the server answers, comma
        separated; loopback names always. ``*`` accepts any (not advised: DNS rebinding).
    token: Bearer token required for every request that changes state (``Authorization:
        Bearer <token>``); empty: none.
    allow_remote_without_token: Start on a non-loopback interface without a token.
    header_timeout_s: A connection must send a request's headers within this [s].
    body_timeout_s: … and each part of its body within this of the previous one [s].
    keep_alive_s: An idle keep-alive connection is closed after this [s].
    max_connections: Connections served at once; more are refused with 503.
    max_connections_per_client: Connections one peer address may hold open at once; one
        more from it is closed at once (so one client cannot take every connection).
    max_evaluations: Library evaluations running at once; more are refused with 503.
    max_scene_tabs: Scene tabs served at once; one more is told in its page that the scene
        is full, and scene websockets past twice this are refused with 503.
    prepared_cache: Prepared demonstrations (replay, C-frames) each process keeps in
        memory; the least recently used is dropped (and prepared again when asked for).
    demonstration_cache: Parsed demonstrations (and as many task identities) the server
        keeps in memory; the least recently used is dropped (and parsed again from the
        stored texts when asked for: a list of more recordings than this, read in order,
        parses every one of them each time).
    evaluation_max_instances: Instances one library evaluation may plan (regions ×
        instances per region); more are refused with 422.
    """

    model_config = SettingsConfigDict(env_prefix="MOTION_TRANSFER_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    viser_port: int = Field(default=8080, ge=0, le=65535)
    data_dir: Path = Field(default_factory=default_data_dir)
    workers: int = Field(default=2, ge=1, le=64)
    executor: Literal["process", "thread"] = "process"
    queue_limit: int = Field(default=16, ge=0, le=10_000)
    plan_timeout_s: float = Field(default=30.0, gt=0.0, le=3600.0)
    retry_after_s: int = Field(default=2, ge=1, le=3600)
    max_upload_bytes: int = Field(default=5 * 1024 * 1024, ge=1024)
    worker_memory_limit_mb: int = Field(default=1024, ge=256, le=1_048_576)
    scene_enabled: bool = True
    allowed_hosts: str = ""
    token: str = Field(default="", max_length=4096)
    allow_remote_without_token: bool = False
    header_timeout_s: float = Field(default=10.0, gt=0.0, le=3600.0)
    body_timeout_s: float = Field(default=10.0, gt=0.0, le=3600.0)
    keep_alive_s: int = Field(default=5, ge=1, le=3600)
    max_connections: int = Field(default=256, ge=1, le=100_000)
    max_connections_per_client: int = Field(default=64, ge=1, le=100_000)
    max_evaluations: int = Field(default=2, ge=1, le=64)
    max_scene_tabs: int = Field(default=16, ge=1, le=10_000)
    prepared_cache: int = Field(default=32, ge=1, le=100_000)
    demonstration_cache: int = Field(default=256, ge=1, le=1_000_000)
    evaluation_max_instances: int = Field(default=1024, ge=1, le=1_000_000)

    @property
    def db_path(self) -> Path:
        return self.data_dir / DB_FILENAME
