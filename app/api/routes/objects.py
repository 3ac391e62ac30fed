"""``GET /api/objects``: the container presets (YCB objects)."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.convert import container_out
from app.api.deps import ServiceDep
from app.api.schemas import ObjectOut

router = APIRouter(tags=["objects"])


@router.get("/objects", response_model=list[ObjectOut], summary="Container presets")
def list_objects(service: ServiceDep) -> list[ObjectOut]:
    return [
        ObjectOut(
            name=p.name,
            display_name=p.display_name,
            role=p.role,
            source=p.source,
            container=container_out(p.container),
        )
        for p in service.list_objects()
    ]
