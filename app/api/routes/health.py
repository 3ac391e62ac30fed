"""``GET /api/health``: liveness, version, uptime and the planning pool's load."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import ServiceDep
from app.api.schemas import HealthOut
from app.service import app_version

router = APIRouter(tags=["health"])

_VERSION = app_version()


@router.get("/health", response_model=HealthOut, summary="Liveness, version and load")
async def health(service: ServiceDep) -> HealthOut:
    # async and free of I/O: answers from the event loop even while every worker plans.
    status = service.status()
    return HealthOut(version=_VERSION, ready=service.pool.ready, **status)
