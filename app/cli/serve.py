"""``motion-transfer serve``: run the API (and the 3D scene) with uvicorn.

Command-line values override ``MOTION_TRANSFER_*`` environment variables, which override the
defaults of :class:`~app.settings.Settings`. A port that is already taken is a one-line error
and exit status 2; the server never moves to another port on its own.
"""

from __future__ import annotations

import argparse
import gc
import logging
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "serve"]

log = logging.getLogger(__name__)

EXIT_USAGE = 2
GIL_SWITCH_INTERVAL_S = 0.001  # CPython's default is 0.005 s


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
    allow_remote_without_token: bool | None = None,
) -> int:
    """Serve until interrupted; the exit status (0, or 2 for a bad setting or a busy port).

    Args:
        host: Interface to bind (default 127.0.0.1).
        port: API port (default 8000).
        viser_port: 3D scene port (default 8080).
        data_dir: Folder of the database (default: per-user data directory).
        log_level: uvicorn log level.
        allow_remote_without_token: Listen on a non-loopback interface without
            ``MOTION_TRANSFER_TOKEN`` (refused otherwise).
    """
    from pydantic import ValidationError  # pydantic and the settings: only when serving

    from app.api.errors import validation_message  # the web stack: only when serving
    from app.net import browser_host, port_is_free
    from app.security import is_loopback
    from app.settings import Settings

    overrides = {
        key: value
        for key, value in {
            "host": host,
            "port": port,
            "viser_port": viser_port,
            "data_dir": data_dir,
            "allow_remote_without_token": allow_remote_without_token,
        }.items()
        if value is not None
    }
    try:
        settings = Settings(**overrides)  # type: ignore[arg-type]
    except ValidationError as exc:
        return _error(f"invalid setting: {validation_message(exc.errors())}")
    if not is_loopback(settings.host) and not settings.token:
        if not settings.allow_remote_without_token:
            return _error(
                f"refusing to listen on {settings.host} (not loopback) without a token: set "
                "MOTION_TRANSFER_TOKEN, or pass --allow-remote-without-token to accept writes "
                "from anyone who can reach this machine"
            )
        log.warning(
            "listening on %s without a token: anyone who can reach it may write", settings.host
        )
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

    from app.api.main import create_app
    from app.connections import guarded_h11_protocol, install_repeat_filter

    _log_to_stdout()
    base = f"http://{browser_host(settings.host)}:{settings.port}"
    log.info("motion-transfer API: %s/  (docs: %s/docs; data: %s)", base, base, settings.data_dir)
    # The scene logs its own URL once it is listening (app lifespan).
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
        # Slow clients: deadlines for headers and bodies, a cap on connections (open ones in
        # the protocol, requests in flight here: 503 beyond), idle keep-alive closed.
        http=guarded_h11_protocol(settings),
        limit_concurrency=settings.max_connections,
        timeout_keep_alive=settings.keep_alive_s,
    )
    install_repeat_filter("uvicorn.error", "app.connections", "app.security", "app.pool")
    try:
        uvicorn.Server(config).run()
    except SystemExit as exc:  # uvicorn exits when it cannot bind (lost a race for the port)
        return int(exc.code) if isinstance(exc.code, int) and exc.code else EXIT_USAGE
    except KeyboardInterrupt:
        pass
    return 0


class _StdoutHandler(logging.StreamHandler):
    """One line per message on stdout, as the start-up messages were printed."""

    def __init__(self) -> None:
        super().__init__(sys.stdout)
        self.setFormatter(logging.Formatter("%(message)s"))


def _log_to_stdout() -> None:
    """Messages of ``app.*`` loggers at INFO and above on stdout (uvicorn configures only
    its own loggers); once per process, however often :func:`serve` runs."""
    logger = logging.getLogger("app")
    if not any(isinstance(h, _StdoutHandler) for h in logger.handlers):
        logger.addHandler(_StdoutHandler())
    logger.setLevel(logging.INFO)


def _cmd_serve(args: argparse.Namespace) -> int:
    return serve(
        host=args.host,
        port=args.port,
        viser_port=args.viser_port,
        data_dir=args.data_dir,
        allow_remote_without_token=args.allow_remote_without_token or None,
    )


def add_parser(subparsers: Any) -> None:
    """Register ``serve``."""
    serve = subparsers.add_parser("serve", help="run the REST API and the 3D scene")
    serve.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="API port (default 8000)")
    serve.add_argument("--viser-port", type=int, default=None, help="scene port (default 8080)")
    serve.add_argument("--data-dir", default=None, help="where the SQLite database lives")
    serve.add_argument(
        "--allow-remote-without-token",
        action="store_true",
        help="listen on a non-loopback --host without MOTION_TRANSFER_TOKEN",
    )
    serve.set_defaults(func=_cmd_serve)
