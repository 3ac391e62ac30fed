"""Small network helpers shared by the server start-up and the 3D scene."""

from __future__ import annotations

import socket

__all__ = ["browser_host", "port_is_free"]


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


def browser_host(host: str) -> str:
    """The host part of a URL a browser can open for a server bound to ``host``.

    A wildcard bind (``0.0.0.0``, ``::``) is reached on loopback; an IPv6 literal is bracketed.
    """
    host = "127.0.0.1" if host in {"", "0.0.0.0", "::"} else host
    return f"[{host}]" if ":" in host else host
