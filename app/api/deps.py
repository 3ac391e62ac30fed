"""Request dependencies: the shared service and settings created in the app lifespan.

Every dependency here is ``async`` although none awaits: FastAPI runs a plain ``def``
dependency in its thread pool, so health probes and cheap reads would wait for a free thread
behind the encoding of plan responses while the server is busy (issue 23: health p99 1.2 s).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request

from app.api.errors import UnsupportedMediaType
from app.api.schemas import ErrorOut
from app.service import PlanningService
from app.settings import Settings

__all__ = [
    "ERRORS",
    "MAX_ID",
    "IdPath",
    "ServiceDep",
    "SettingsDep",
    "require_json",
    "require_multipart",
]

MAX_ID = 2**62  # SQLite INTEGER is 64-bit; larger ids cannot exist (and would overflow)

IdPath = Annotated[int, Path(ge=1, le=MAX_ID, description="database id")]


async def get_service(request: Request) -> PlanningService:
    service: PlanningService = request.app.state.service
    return service


async def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


ServiceDep = Annotated[PlanningService, Depends(get_service)]
SettingsDep = Annotated[Settings, Depends(get_settings)]


def _media_type(request: Request) -> str:
    return request.headers.get("content-type", "").split(";", 1)[0].strip().lower()


async def require_json(request: Request) -> None:
    """415 unless the body is JSON (``application/json`` or ``application/*+json``)."""
    media = _media_type(request)
    if not (
        media == "application/json"
        or (media.startswith("application/") and media.endswith("+json"))
    ):
        raise UnsupportedMediaType(request.headers.get("content-type"), "application/json")


async def require_multipart(request: Request) -> None:
    """415 unless the body is ``multipart/form-data``."""
    if _media_type(request) != "multipart/form-data":
        raise UnsupportedMediaType(request.headers.get("content-type"), "multipart/form-data")


def ERRORS(*codes: int) -> dict[int | str, dict[str, object]]:
    """OpenAPI ``responses`` entries for the error codes a route can return."""
    text = {
        400: "the body cannot be parsed (not UTF-8, broken multipart), or the Host header "
        "names a host this server does not serve",
        401: "a bearer token is required for changes (MOTION_TRANSFER_TOKEN is set)",
        403: "a write from a browser page of another origin",
        404: "unknown id",
        409: "conflicts with the stored state",
        413: "upload too large",
        415: "wrong content type",
        422: "invalid input (the message says what to change)",
        503: "overloaded or timed out; retry after Retry-After seconds",
    }
    out: dict[int | str, dict[str, object]] = {}
    for c in codes:
        out[c] = {"model": ErrorOut, "description": text.get(c, "error")}
        if c == 503:
            out[c]["headers"] = {
                "Retry-After": {"description": "seconds", "schema": {"type": "integer"}}
            }
    return out
