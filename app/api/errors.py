"""HTTP error mapping: every deliberate error becomes a 4xx/503 ``{"detail": message}``.

=====================================  ======  ==========================================
Exception                              Status  Notes
=====================================  ======  ==========================================
:class:`~app.errors.NotFound`          404
:class:`~app.errors.Conflict`          409
:class:`~app.errors.Overloaded`        503     with ``Retry-After`` (also plan timeouts)
``ResourceLimitExceeded``              422     a worker passed its memory ceiling
``InvalidInputError`` and subclasses   422     e.g. bad geometry, file:line of a bad CSV;
                                               a recording of the wrong or an unclear task
                                               kind (``WrongTaskError``: ``NotAPourError``,
                                               ``NotAScoopError``, ``UnclearTaskError``); a
                                               library of mixed kinds or that planned
                                               nothing (``LibraryError`` and subclasses)
``UnreachableError``/``JointLimit…``   422     the request asks for the impossible
``RequestValidationError``             422     ``detail`` one readable line, ``errors``
:class:`UnsupportedMediaType`          415     also a body with a ``Content-Encoding``
:class:`PayloadTooLarge`               413     also a multipart text field over the limit
anything else                          500     logged with its traceback: always a bug
=====================================  ======  ==========================================
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.schemas import UNION_TAGS
from app.errors import Conflict, NotFound, Overloaded, ResourceLimitExceeded
from planner.errors import InvalidInputError, JointLimitError, PlannerError, UnreachableError
from planner.jsonfile import json_outline_problem

__all__ = [
    "BodySizeLimitMiddleware",
    "ContentEncodingMiddleware",
    "JsonDepthMiddleware",
    "PayloadTooLarge",
    "UnsupportedMediaType",
    "install_error_handlers",
    "validation_message",
]

log = logging.getLogger(__name__)


class UnsupportedMediaType(StarletteHTTPException):
    def __init__(self, got: str | None, expected: str) -> None:
        super().__init__(
            status_code=415,
            detail=f"unsupported content type {got or '(none)'!r}; send {expected}",
        )


class PayloadTooLarge(StarletteHTTPException):
    def __init__(self, what: str, limit_bytes: int) -> None:
        super().__init__(
            status_code=413,
            detail=f"{what} is larger than the limit of {_human_bytes(limit_bytes)}",
        )


def _human_bytes(n: int) -> str:
    if n >= 1024 * 1024:
        return f"{n / (1024 * 1024):g} MiB"
    if n >= 1024:
        return f"{n / 1024:g} KiB"
    return f"{n} bytes"


def _error(status: int, detail: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"detail": detail}, status_code=status, headers=headers)


def _loc(loc: Sequence[Any]) -> str:
    parts = [str(p) for p in loc if p not in UNION_TAGS]
    if parts and parts[0] in {"body", "query", "path", "header", "cookie"} and len(parts) > 1:
        parts = parts[1:]
    return ".".join(parts) or "request"


def validation_message(errors: Sequence[Mapping[str, Any]]) -> str:
    """One line a person can act on: ``"passive_pose.x: Input should be a finite number; …"``."""
    seen: list[str] = []
    for e in errors:
        line = f"{_loc(e.get('loc', ()))}: {e.get('msg', 'invalid value')}"
        if line not in seen:
            seen.append(line)
    if len(seen) > 5:
        seen = [*seen[:5], f"and {len(seen) - 5} more problem(s)"]
    return "; ".join(seen) or "invalid request"


def _safe_errors(errors: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    # "input"/"ctx" may hold NaN, bytes or exceptions, which are not JSON: keep the rest.
    return [
        {
            "loc": [p if isinstance(p, int) else str(p) for p in e.get("loc", ())],
            "msg": str(e.get("msg", "")),
            "type": str(e.get("type", "")),
        }
        for e in errors
    ]


def install_error_handlers(app: FastAPI) -> None:
    """Register the mapping of the module docstring on ``app``."""

    @app.exception_handler(NotFound)
    async def _not_found(_: Request, exc: NotFound) -> JSONResponse:
        return _error(404, str(exc))

    @app.exception_handler(Conflict)
    async def _conflict(_: Request, exc: Conflict) -> JSONResponse:
        return _error(409, str(exc))

    @app.exception_handler(Overloaded)
    async def _overloaded(_: Request, exc: Overloaded) -> JSONResponse:
        return _error(503, str(exc), {"Retry-After": str(exc.retry_after_s)})

    @app.exception_handler(ResourceLimitExceeded)
    async def _too_big(_: Request, exc: ResourceLimitExceeded) -> JSONResponse:
        return _error(422, str(exc))

    @app.exception_handler(PlannerError)
    async def _planner(_: Request, exc: PlannerError) -> JSONResponse:
        if isinstance(exc, InvalidInputError | UnreachableError | JointLimitError):
            return _error(422, str(exc))
        # A bare PlannerError is the library failing on its own data (e.g. a broken
        # bundled file): not the client's fault.
        log.error("planner error: %s", exc, exc_info=exc)
        return _error(500, f"internal error: {exc}")

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = list(exc.errors())
        return JSONResponse(
            {"detail": validation_message(errors), "errors": _safe_errors(errors)},
            status_code=422,
        )

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        detail = exc.detail if isinstance(exc.detail, str) else json.dumps(exc.detail)
        headers = dict(exc.headers or {})
        if exc.status_code == 400 and _PART_TOO_LARGE.match(detail):
            # Starlette's multipart parser past the form's part limit (the file size limit,
            # create_app): too large, not malformed.
            limit = request.app.state.settings.max_upload_bytes
            return _error(413, PayloadTooLarge("a form field", limit).detail)
        if exc.status_code == 405:
            # Starlette lists only the first matching route's methods; list them all.
            headers["Allow"] = ", ".join(_allowed_methods(app, request))
        return _error(exc.status_code, detail, headers)

    @app.exception_handler(Exception)
    async def _bug(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error in %s %s", request.method, request.url.path)
        return _error(500, "internal server error (a bug: see the server log)")


# Starlette's words for a multipart field or part over ``max_part_size`` (formparsers.py).
_PART_TOO_LARGE = re.compile(r"(Part|Field) exceeded maximum size of \d+KB\.$")


def _allowed_methods(app: FastAPI, request: Request) -> list[str]:
    """Every method the OpenAPI document lists for the request's path.

    Path parameters of this API are all integer ids (``{plan_id:int}`` routes).
    """
    path = request.url.path
    methods: set[str] = set()
    for template, operations in app.openapi().get("paths", {}).items():
        pattern = re.sub(r"\\\{[^}]+\\\}", "[0-9]+", re.escape(template))
        if re.fullmatch(pattern, path):
            methods |= {m.upper() for m in operations if m.upper() in _HTTP_METHODS}
    return sorted(methods)


_HTTP_METHODS = frozenset({"GET", "PUT", "POST", "DELETE", "OPTIONS", "HEAD", "PATCH", "TRACE"})


class _BodyTooLarge(PayloadTooLarge):
    pass


class BodySizeLimitMiddleware:
    """Refuse request bodies over ``max_bytes`` with 413, before or while reading them.

    A declared ``Content-Length`` over the limit is answered at once without reading; a
    chunked body is counted as it arrives. The error is an HTTP exception, so FastAPI's body
    parser re-raises it unchanged and the JSON handler above answers.
    """

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = None
        for key, value in scope.get("headers", ()):
            if key == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = None
        if declared is not None and declared > self.max_bytes:
            response = _error(413, PayloadTooLarge("the request body", self.max_bytes).detail)
            await response(scope, receive, send)
            return
        received = 0
        started = False

        async def limited_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise _BodyTooLarge("the request body", self.max_bytes)
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _BodyTooLarge as exc:
            if started:
                raise
            await _error(413, str(exc.detail))(scope, receive, send)


class ContentEncodingMiddleware:
    """Refuse request bodies sent with a ``Content-Encoding`` (gzip, deflate, …) with 415:
    the server reads bodies as they are sent, and a compressed body would get past the size
    limit only to fail as malformed."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            for key, value in scope.get("headers", ()):
                if key == b"content-encoding" and value.strip().lower() not in {b"", b"identity"}:
                    coding = value.decode("latin-1")[:100]
                    detail = f"unsupported content encoding {coding!r}; send the body uncompressed"
                    await _error(415, detail)(scope, receive, send)
                    return
        await self.app(scope, receive, send)


class JsonDepthMiddleware:
    """Refuse JSON request bodies nested deeper than :data:`~planner.jsonfile.MAX_JSON_DEPTH`
    or with a number longer than :data:`~planner.jsonfile.MAX_JSON_DIGITS` with 422, before
    they are parsed (the parser recurses per level: 10⁵ levels would be a ``RecursionError``;
    it cannot read a 5000-digit integer). Bodies are bounded by
    :class:`BodySizeLimitMiddleware` outside."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not _is_json(scope):
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        while True:
            message = await receive()
            if message["type"] != "http.request":  # disconnected
                await self.app(scope, _replay([message], receive), send)
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if (refusal := json_outline_problem(body)) is not None:
            await _error(422, f"body: {refusal}")(scope, receive, send)
            return
        replayed: Message = {"type": "http.request", "body": body, "more_body": False}
        await self.app(scope, _replay([replayed], receive), send)


def _is_json(scope: Scope) -> bool:
    for key, value in scope.get("headers", ()):
        if key == b"content-type":
            media = value.split(b";", 1)[0].strip().lower()
            return media == b"application/json" or (
                media.startswith(b"application/") and media.endswith(b"+json")
            )
    return False


def _replay(messages: list[Message], receive: Receive) -> Receive:
    """A ``receive`` that returns ``messages`` first, then defers to ``receive``."""
    pending = list(messages)

    async def replay() -> Message:
        if pending:
            return pending.pop(0)
        return await receive()

    return replay
