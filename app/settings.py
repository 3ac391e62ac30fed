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
    scene_enabled: Start the viser scene in the same process.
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
    scene_enabled: bool = True

    @property
    def db_path(self) -> Path:
        return self.data_dir / DB_FILENAME
