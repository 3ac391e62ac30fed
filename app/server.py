"""``motion-transfer serve``: run the API (and the 3D scene) with uvicorn.

Command-line values override ``MOTION_TRANSFER_*`` environment variables, which override the
defaults of :class:`~app.settings.Settings`. A port that is already taken is a one-line error
and exit status 2; the server never moves to another port on its own.
"""

from __future__ import annotations

import gc
import socket
import sys
from pathlib import Path

from pydantic import ValidationError

from app.errors import validation_message
from app.settings import Settings

__all__ = ["port_is_free", "serve"]

EXIT_USAGE = 2
GIL_SWITCH_INTERVAL_S = 0.001  # CPython's default is 0.005 s


def port_is_free(host: str, port: int) -> bool:
    """Whether a server could listen on ``host:port`` now (same socket options as uvicorn)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror:
        return False
    for family, kind, proto, _, address in infos:
        with socket.socket(family, kind, proto) as sock:
            # uvicorn sets SO_REUSEADDR, so a port in TIME_WAIT is free for it too.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                sock.bind(address)
            except OSError:
                return False
    return True


def _error(message: str) -> int:
    print(f"motion-transfer: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def serve(
    host: str | None = None,
    port: int | None = None,
    viser_port: int | None = None,
    data_dir: str | Path | None = None,
    *,
    log_level: str = "info",
) -> int:
    """Serve until interrupted; the exit status (0, or 2 for a bad setting or a busy port).

    Args:
        host: Interface to bind (default 127.0.0.1).
        port: API port (default 8000).
        viser_port: 3D scene port (default 8080).
        data_dir: Folder of the database (default: per-user data directory).
        log_level: uvicorn log level.
    """
    overrides = {
        key: value
        for key, value in {
            "host": host,
            "port": port,
            "viser_port": viser_port,
            "data_dir": data_dir,
        }.items()
        if value is not None
    }
    try:
        settings = Settings(**overrides)  # type: ignore[arg-type]
    except ValidationError as exc:
        return _error(f"invalid setting: {validation_message(exc.errors())}")
    if settings.port and not port_is_free(settings.host, settings.port):
        return _error(f"port {settings.port} on {settings.host} is already in use (use --port)")
    if settings.scene_enabled and settings.viser_port:
        if settings.viser_port == settings.port:
            return _error(f"the API and the 3D scene cannot share port {settings.port}")
        if not port_is_free(settings.host, settings.viser_port):
            return _error(
                f"3D scene port {settings.viser_port} on {settings.host} is already in use "
                "(use --viser-port)"
            )
    try:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return _error(f"cannot create the data directory {settings.data_dir}: {exc.strerror}")

    import uvicorn

    from app.main import create_app

    host = "127.0.0.1" if settings.host == "0.0.0.0" else settings.host
    shown = f"[{host}]" if ":" in host else host
    base = f"http://{shown}:{settings.port}"
    print(f"motion-transfer API: {base}/  (docs: {base}/docs; data: {settings.data_dir})")
    # The scene prints its own URL once it is listening (app lifespan).
    sys.stdout.flush()
    # Planning threads hold the GIL for long stretches; a shorter switch interval hands it
    # to the event loop sooner, so /api/health stays quick while plans are computed.
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    app = create_app(settings)
    # Everything imported so far lives as long as the process: keep it out of the cyclic
    # collector, whose full passes over it otherwise stall the event loop for tens of ms.
    gc.freeze()
    config = uvicorn.Config(
        app,
        host=settings.host,
        port=settings.port,
        log_level=log_level,
        access_log=log_level in {"debug", "trace"},
    )
    try:
        uvicorn.Server(config).run()
    except SystemExit as exc:  # uvicorn exits when it cannot bind (lost a race for the port)
        return int(exc.code) if isinstance(exc.code, int) and exc.code else EXIT_USAGE
    except KeyboardInterrupt:
        pass
    return 0
