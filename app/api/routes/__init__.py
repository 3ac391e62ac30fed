"""Every API router, collected in one place (mounted under ``/api`` by :mod:`app.api.main`)."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.routes import demonstrations, feasibility, health, library, links, objects, plans

__all__ = ["api_router", "page_router"]

api_router = APIRouter(prefix="/api")
api_router.include_router(health.router)
api_router.include_router(objects.router)
api_router.include_router(demonstrations.router)
api_router.include_router(plans.router)
api_router.include_router(feasibility.router)
api_router.include_router(library.router)

# Routes outside /api (links for browsers).
page_router = APIRouter()
page_router.include_router(links.router)
