"""Who may talk to the server: allowed ``Host`` names, ``Origin`` of writes, a bearer token.

* **Host** (DNS rebinding): a request whose ``Host`` header names a host outside
  :attr:`HostPolicy.hosts` gets 400. The loopback names (``localhost``, ``127.0.0.1``,
  ``::1``) are always allowed, so is the interface the server binds to (unless a wildcard);
  ``MOTION_TRANSFER_ALLOWED_HOSTS`` (comma separated) adds names, ``*`` allows any.
* **Origin** (cross-site writes): a state-changing request (POST, PUT, PATCH, DELETE) that
  carries an ``Origin`` gets 403 unless that origin is an allowed host on the server's own port
  (the ``Host`` header's) or on the 3D scene's port. Browsers send
  ``Origin`` with every cross-origin write, multipart forms included; tools such as curl send
  none and are not affected.
* **Token**: with ``MOTION_TRANSFER_TOKEN`` set, every state-changing request needs
  ``Authorization: Bearer <token>`` (401 otherwise).
* **The 3D scene's websocket**: viser has no hook for the handshake, so
  :func:`handshake_check` is the same Host and Origin checks for the handler viser
  passes to its websockets server (403 for a foreign origin). With a token, the scene
  (its page and its websocket, through which a tab plans, saves and uploads) needs the
  :data:`SCENE_COOKIE` cookie: ``/?token=<token>`` sets it and redirects to the page without
  the token; without it the page is a form asking for the token (401), and the websocket is
  refused (401).
* A ``Host`` or ``Origin`` header given twice is refused with 400 (HTTP and websocket).
"""

from __future__ import annotations

import contextlib
import hmac
import html
import ipaddress
import json
import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

from app.settings import Settings

__all__ = [
    "LOOPBACK_HOSTS",
    "SCENE_COOKIE",
    "UNSAFE_METHODS",
    "HostPolicy",
    "SecurityMiddleware",
    "handshake_check",
    "is_loopback",
    "split_host",
]

log = logging.getLogger(__name__)

LOOPBACK_HOSTS = frozenset({"localhost", "127.0.0.1", "::1"})
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
_WILDCARDS = frozenset({"", "0.0.0.0", "::"})
SCENE_COOKIE = "motion_transfer_scene"
_TOKEN_FORM = """<!doctype html><html><head><meta charset="utf-8"><title>motion-transfer</title>
</head><body style="font-family:sans-serif;max-width:32em;margin:4em auto">
<h1>motion-transfer: 3D scene</h1><p>{message}</p><form method="get">{hidden}
<input type="password" name="token" autofocus placeholder="MOTION_TRANSFER_TOKEN" size="40">
<button type="submit">Open the scene</button></form></body></html>"""


def is_loopback(host: str) -> bool:
    """Whether an interface name or address is loopback (``localhost``, 127.0.0.0/8, ::1)."""
    name = host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def split_host(value: str) -> tuple[str, int | None]:
    """``"Example.org:8000"`` → ``("example.org", 8000)``; ``"[::1]:80"`` → ``("::1", 80)``.

    Raises:
        ValueError: Not a host with an optional port.
    """
    value = value.strip()
    if value.startswith("["):
        end = value.find("]")
        if end < 0:
            raise ValueError(f"bad host {value!r}")
        host, rest = value[1:end], value[end + 1 :]
        if rest and not rest.startswith(":"):
            raise ValueError(f"bad host {value!r}")
        port_text = rest[1:] if rest else ""
    else:
        host, _, port_text = value.partition(":")
    if not host or any(c.isspace() or c in "/@?#\\" for c in host):
        raise ValueError(f"bad host {value!r}")
    if port_text == "":
        return host.lower(), None
    if not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise ValueError(f"bad port in {value!r}")
    return host.lower(), int(port_text)


@dataclass(frozen=True)
class HostPolicy:
    """Allowed host names, from the settings.

    Attributes:
        hosts: Allowed names, lower case (IPv6 without brackets).
        any_host: ``*`` was configured: every host is allowed.
    """

    hosts: frozenset[str]
    any_host: bool = False

    @classmethod
    def from_settings(cls, settings: Settings) -> HostPolicy:
        names = {n.strip().lower().strip("[]") for n in settings.allowed_hosts.split(",")}
        names.discard("")
        any_host = "*" in names
        names.discard("*")
        bind = settings.host.strip().lower().strip("[]")
        if bind not in _WILDCARDS:
            names.add(bind)
        return cls(frozenset(names | LOOPBACK_HOSTS), any_host)

    def host_allowed(self, host: str) -> bool:
        return self.any_host or host.lower().strip("[]") in self.hosts

    def check_host(self, header: str | None) -> str | None:
        """Why a ``Host`` header is refused, or ``None`` if it is allowed."""
        if header is None:
            return "the request has no Host header"
        try:
            host, _ = split_host(header)
        except ValueError:
            return f"malformed Host header {header[:100]!r}"
        if not self.host_allowed(host):
            return (
                f"host {host[:100]!r} is not served here; add it to "
                "MOTION_TRANSFER_ALLOWED_HOSTS to allow it"
            )
        return None

    def check_origin(
        self, origin: str, host_header: str | None, ports: Iterable[int]
    ) -> str | None:
        """Why an ``Origin`` is refused for a write, or ``None``: allowed are allowed hosts on
        the server's own port (the ``Host`` header's) and on ``ports``."""
        refusal = f"cross-origin request from {origin[:100]!r} refused"
        try:
            parts = urlsplit(origin)
            host, port = parts.hostname, parts.port
        except ValueError:
            return refusal
        if parts.scheme not in {"http", "https"} or not host or not self.host_allowed(host):
            return refusal
        port = port or (443 if parts.scheme == "https" else 80)
        if host_header is not None:
            with contextlib.suppress(ValueError):
                _, own_port = split_host(host_header)
                if port == (own_port or 80):  # this server, under any allowed name
                    return None
        if port in set(ports):
            return None
        return refusal


class DoubledHeaderError(ValueError):
    """A request names its ``Host`` or ``Origin`` more than once (which one would count?)."""

    def __init__(self, name: str) -> None:
        super().__init__(f"the request has more than one {name} header")


def _header(scope: dict[str, Any], name: bytes) -> str | None:
    """The one value of header ``name`` (lower case), or ``None``.

    Raises:
        DoubledHeaderError: It is there more than once.
    """
    values = [v for k, v in scope.get("headers", ()) if k == name]
    if len(values) > 1:
        raise DoubledHeaderError(name.decode().title())
    return str(values[0].decode("latin-1")) if values else None


async def _reply(send: Callable[..., Any], status: int, detail: str, **headers: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    raw = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    raw += [(k.lower().replace("_", "-").encode(), v.encode()) for k, v in headers.items()]
    await send({"type": "http.response.start", "status": status, "headers": raw})
    await send({"type": "http.response.body", "body": body})


class SecurityMiddleware:
    """ASGI middleware: the Host, Origin and token rules of the module docstring.

    Args:
        app: The wrapped application.
        settings: Allowed hosts and the token.
        scene_port: The 3D scene's port when it runs (a callable: it is known after start).
    """

    def __init__(
        self, app: Any, settings: Settings, scene_port: Callable[[], int | None] = lambda: None
    ) -> None:
        self.app = app
        self.policy = HostPolicy.from_settings(settings)
        self._token = settings.token.encode()
        self._scene_port = scene_port

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] not in {"http", "websocket"}:
            await self.app(scope, receive, send)
            return
        try:
            host_header = _header(scope, b"host")
            origin = _header(scope, b"origin")
        except DoubledHeaderError as exc:
            await _reply(send, 400, str(exc))
            return
        refusal = self.policy.check_host(host_header)
        if refusal is not None:
            await _reply(send, 400, refusal)
            return
        if scope["type"] == "http" and scope.get("method") in UNSAFE_METHODS:
            if origin is not None:
                port = self._scene_port()
                refusal = self.policy.check_origin(
                    origin, host_header, [] if port is None else [port]
                )
                if refusal is not None:
                    await _reply(send, 403, refusal)
                    return
            if self._token and not self._authorized(_header(scope, b"authorization")):
                await _reply(
                    send,
                    401,
                    "this server requires a bearer token for changes: "
                    "send Authorization: Bearer <MOTION_TRANSFER_TOKEN>",
                    www_authenticate="Bearer",
                )
                return
        await self.app(scope, receive, send)

    def _authorized(self, header: str | None) -> bool:
        if header is None:
            return False
        scheme, _, value = header.partition(" ")
        if scheme.lower() != "bearer":
            return False
        return hmac.compare_digest(value.strip().encode(), self._token)


# ------------------------------------------------------------------------------- viser


def handshake_check(settings: Settings) -> Callable[[Any, Any], Any]:
    """The Host and Origin checks of the 3D scene's websockets server, as a
    ``process_request(connection, request)`` of ``websockets.asyncio.server.serve``: ``None``
    lets the request through, else the response that refuses it (a handshake or page request
    naming a foreign host 400, a websocket from a foreign origin 403, past twice
    ``max_scene_tabs`` connections 503, without the token's cookie 401 or the token form).

    :func:`app.scene.viser_private.serve_hooks` puts it in front of the page server viser
    passes to its websockets server (viser has no hook for the handshake).
    """
    policy = HostPolicy.from_settings(settings)
    gate = _SceneTokenGate(settings.token) if settings.token else None
    most_connections = 2 * settings.max_scene_tabs

    def one(request: Any, name: str) -> str | None:
        values = request.headers.get_all(name)
        if len(values) > 1:
            raise DoubledHeaderError(name)
        return str(values[0]) if values else None

    def check(connection: Any, request: Any) -> Any:
        status = 400
        try:
            host_header, origin = one(request, "Host"), one(request, "Origin")
            refusal = policy.check_host(host_header)
        except DoubledHeaderError as exc:  # websockets' headers.get would raise: a 500
            host_header, origin, refusal = None, None, str(exc)
        if refusal is None and origin is not None:
            # The page and its websocket come from this same server: same origin only.
            refusal = policy.check_origin(origin, host_header, ())
            status = 403
        if refusal is None and len(connection.server.connections) >= most_connections:
            log.warning("3D scene: refused a connection: %d are open", most_connections)
            return _full_response(request, most_connections)
        if refusal is None:
            return None if gate is None else gate.check(request)
        log.warning("3D scene: refused a connection: %s", refusal)
        return _response(status, refusal)

    return check


class _SceneTokenGate:
    """The token rule of the scene (module docstring): a cookie holding an HMAC of the token
    (not the token itself), set by ``/?token=``; HttpOnly and SameSite=Strict, so no other
    site's page sends it (the websocket's Origin check stands besides)."""

    def __init__(self, token: str) -> None:
        self._token = token.encode()
        self._cookie = hmac.new(self._token, b"motion-transfer scene", "sha256").hexdigest()

    def check(self, request: Any) -> Any:
        """``None`` to let the request through, else the response that refuses it."""
        from http.cookies import CookieError, SimpleCookie
        from urllib.parse import parse_qsl, urlencode

        cookies: SimpleCookie = SimpleCookie()
        with contextlib.suppress(CookieError):
            for header in request.headers.get_all("Cookie"):
                cookies.load(header)
        given = cookies.get(SCENE_COOKIE)
        if given is not None and hmac.compare_digest(given.value.encode(), self._cookie.encode()):
            return None
        if request.headers.get("Upgrade", "").lower() == "websocket":
            log.warning("3D scene: refused a websocket without the token's cookie")
            return _response(
                401, "this scene requires the token: open the page with ?token=<token> first"
            )
        path, _, query = request.path.partition("?")
        params = parse_qsl(query, keep_blank_values=True)
        rest = [(k, v) for k, v in params if k != "token"]
        tokens = [v for k, v in params if k == "token"]
        if tokens and hmac.compare_digest(tokens[-1].encode(), self._token):
            location = path + (f"?{urlencode(rest)}" if rest else "")
            return _response(
                303,
                "",
                Location=location,
                Set_Cookie=f"{SCENE_COOKIE}={self._cookie}; Path=/; HttpOnly; SameSite=Strict",
            )
        message = "Wrong token." if tokens else "This server requires its token for the scene."
        hidden = "".join(
            f'<input type="hidden" name="{html.escape(k)}" value="{html.escape(v)}">'
            for k, v in rest
        )
        page = _TOKEN_FORM.format(message=message, hidden=hidden).encode()
        return _response(401, page, content_type="text/html; charset=utf-8")


def _full_response(request: Any, connections: int) -> Any:
    """503 past the scene's connections: a page saying so, or JSON for a websocket."""
    message = (
        f"the 3D scene is full ({connections} connections): close a tab of it and retry; "
        "MOTION_TRANSFER_MAX_SCENE_TABS sets the number"
    )
    if request.headers.get("Upgrade", "").lower() == "websocket":
        return _response(503, message, Retry_After="10")
    page = f"<!doctype html><title>motion-transfer</title><p>{html.escape(message)}</p>"
    return _response(503, page.encode(), "text/html; charset=utf-8", Retry_After="10")


def _response(
    status: int, body: str | bytes, content_type: str = "application/json", **headers: str
) -> Any:
    """A websockets HTTP response: ``body`` bytes as they are, text as ``{"detail": …}``."""
    from websockets.datastructures import Headers
    from websockets.http11 import Response

    data = body if isinstance(body, bytes) else json.dumps({"detail": body}).encode()
    raw = Headers([("Content-Type", content_type), ("Content-Length", str(len(data)))])
    for name, value in headers.items():
        raw[name.replace("_", "-")] = value
    reasons = {
        303: "See Other",
        400: "Bad Request",
        401: "Unauthorized",
        403: "Forbidden",
        503: "Service Unavailable",
    }
    return Response(status, reasons.get(status, ""), raw, data)
