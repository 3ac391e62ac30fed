"""Response models of every resource: errors, a deletion, the server's health."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from app.api.schemas.base import _Response

__all__ = ["DeletedOut", "ErrorOut", "FieldErrorOut", "HealthOut"]


class FieldErrorOut(_Response):
    loc: list[str | int]
    msg: str
    type: str


class ErrorOut(_Response):
    detail: str = Field(description="what is wrong, for a person")
    errors: list[FieldErrorOut] | None = Field(
        default=None, description="per-field problems (request validation errors only)"
    )


class DeletedOut(_Response):
    deleted: bool = True
    id: int
    plans_deleted: int = 0


class HealthOut(_Response):
    status: Literal["ok"] = "ok"
    version: str
    uptime_s: float
    workers: int
    ready: int = Field(
        description="workers done starting (a fresh install's compile the planner's kernels "
        "first); requests admitted meanwhile wait, their deadline not counting it"
    )
    running: int
    queued: int
    capacity: int
