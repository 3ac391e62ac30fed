"""The FastAPI application: ``create_app(settings)`` and its lifespan.

The lifespan opens the SQLite storage, builds the one :class:`~app.service.PlanningService`
that the routes and the 3D scene share, starts the scene when ``settings.scene_enabled``, and
closes everything in reverse order on shutdown. OpenAPI docs are at ``/docs``.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Receive, Scope, Send

from app.api.errors import (
    BodySizeLimitMiddleware,
    ContentEncodingMiddleware,
    JsonDepthMiddleware,
    install_error_handlers,
)
from app.api.routes import api_router, page_router
from app.api.schemas import MAX_LIBRARY_PLAN
from app.security import SecurityMiddleware
from app.service import PlanningService, app_version
from app.service.evaluations import MAX_INSTANCES_PER_REGION, MAX_LIBRARY, MAX_REGION_SIDE
from app.settings import Settings
from app.storage import Storage
from planner.data import STATIC_DIR
from planner.jsonfile import MAX_JSON_DEPTH, MAX_JSON_DIGITS
from planner.transfer import REPLAY_STEPS_PER_ROW

__all__ = ["STATIC_DIR", "create_app"]

log = logging.getLogger(__name__)

# Room for the three demonstration files and the multipart framing around them.
_MULTIPART_OVERHEAD_BYTES = 64 * 1024


class _StaticFallback:
    """Serve static files for GET/HEAD outside ``/api``; anything else that matched no route
    is a plain 404 (StaticFiles would answer 405 to other methods)."""

    def __init__(self, static: ASGIApp) -> None:
        self.static = static

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        path = scope.get("path", "")
        if (
            scope["type"] != "http"
            or scope.get("method") not in {"GET", "HEAD"}
            or path == "/api"
            or path.startswith("/api/")
        ):
            raise StarletteHTTPException(status_code=404)
        await self.static(scope, receive, send)


def limits_description(settings: Settings) -> str:
    """The server's limits, for the OpenAPI description (``/docs``)."""
    return (
        "Limits of this server: each uploaded file at most "
        f"{settings.max_upload_bytes / 2**20:g} MiB; a recording's replay at most "
        f"{REPLAY_STEPS_PER_ROW:g} tracker steps per recorded row (422 beyond); a multipart "
        "text field as large as a file (413); JSON nested at "
        f"most {MAX_JSON_DEPTH} levels, numbers of at most {MAX_JSON_DIGITS} digits (422); "
        "bodies uncompressed (415 for a Content-Encoding). Plans and uploads run in "
        f"{settings.workers} worker "
        f"process(es) with {settings.queue_limit} waiting at most (503 with Retry-After "
        f"beyond), each request within {settings.plan_timeout_s:g} s of work (503; a worker's "
        "start-up is not counted) and "
        f"{settings.worker_memory_limit_mb} MiB of worker memory (422); a worker past either "
        "is killed and replaced, nothing is stored. A library plan names at most "
        f"{MAX_LIBRARY_PLAN} demonstrations; a library evaluation at most {MAX_LIBRARY}, "
        f"{MAX_REGION_SIDE} × {MAX_REGION_SIDE} regions and {MAX_INSTANCES_PER_REGION} "
        f"instances per region, {settings.max_evaluations} running at once (503 beyond).\n\n"
        "Requests must name an allowed host (400 otherwise: loopback names, the bound "
        "interface and MOTION_TRANSFER_ALLOWED_HOSTS). Writes (POST, PUT, PATCH, DELETE) from "
        "a browser page of another origin get 403; with MOTION_TRANSFER_TOKEN set, writes need "
        "`Authorization: Bearer <token>` (401). A connection must send its headers within "
        f"{settings.header_timeout_s:g} s and its body within {settings.body_timeout_s:g} s; "
        f"at most {settings.max_connections} connections are served at once, "
        f"{settings.max_connections_per_client} from one client address."
    )


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new application; nothing is opened until its lifespan starts."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        storage = Storage(settings.db_path)
        service = PlanningService(settings, storage)
        app.state.settings = settings
        app.state.storage = storage
        app.state.service = service
        service.warm_up()
        scene: Any = None
        try:
            if settings.scene_enabled:
                from app.scene import start_scene  # the scene pulls in viser: only when used

                scene = start_scene(service, settings)  # logs its URL
            app.state.scene = scene
            yield
        finally:
            if scene is not None:
                try:
                    scene.stop()
                except Exception:
                    log.exception("stopping the 3D scene failed")
            service.close()
            storage.close()

    # /docs and /redoc from the Swagger UI and ReDoc files packaged with fastapi-offline:
    # they work on a machine without internet access.
    app = FastAPIOffline(
        title="motion-transfer",
        version=app_version(),
        summary="Transfer a kinesthetic pouring demonstration on a Baxter to new containers.",
        description=limits_description(settings),
        lifespan=lifespan,
        # A text field of a multipart form (a task.json sent as text) has a file's limit.
        form_limits={"max_part_size": settings.max_upload_bytes},
    )
    app.state.settings = settings
    install_error_handlers(app)
    # Outermost last: Host/Origin/token first, then the size limit, then the content
    # encoding, then the nesting depth and number lengths.
    app.add_middleware(JsonDepthMiddleware)
    app.add_middleware(ContentEncodingMiddleware)
    app.add_middleware(
        BodySizeLimitMiddleware,
        max_bytes=3 * settings.max_upload_bytes + _MULTIPART_OVERHEAD_BYTES,
    )

    def scene_port() -> int | None:
        scene = getattr(app.state, "scene", None)
        return None if scene is None else int(scene.port)

    app.add_middleware(SecurityMiddleware, settings=settings, scene_port=scene_port)
    app.include_router(api_router)
    app.include_router(page_router)
    # The landing page and its assets at "/", after every route: as the router's fallback
    # rather than a Mount("/"), which would fully match every path and turn the API's 405
    # (known path, wrong method) into a 404.
    if (STATIC_DIR / "index.html").is_file():
        app.router.default = _StaticFallback(StaticFiles(directory=STATIC_DIR, html=True))
    return app
