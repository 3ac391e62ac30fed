"""``GET /scene?plan=<id>``: the ``scene_url`` of a plan, redirected to the viser scene."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi.responses import RedirectResponse

from app.api.deps import ERRORS, MAX_ID, ServiceDep, SettingsDep
from app.errors import NotFound
from app.net import browser_host

router = APIRouter(tags=["scene"])


@router.get(
    "/scene",
    status_code=307,
    response_class=RedirectResponse,
    summary="Open a plan in the 3D scene (redirects to the viser server)",
    responses={307: {"description": "redirect to the viser scene"}, **ERRORS(404, 422)},
)
def open_scene(
    request: Request,
    service: ServiceDep,
    settings: SettingsDep,
    plan: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
) -> RedirectResponse:
    scene = getattr(request.app.state, "scene", None)
    if not settings.scene_enabled or scene is None:
        raise NotFound("the 3D scene is disabled on this server")
    if plan is not None:
        service.get_plan(plan, include_path=False)  # 404 for an unknown plan
    host = browser_host(request.url.hostname or settings.host)
    query = "" if plan is None else f"?plan={plan}"
    return RedirectResponse(f"http://{host}:{scene.port}/{query}", status_code=307)
