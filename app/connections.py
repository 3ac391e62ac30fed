"""Slow and stalled clients: read deadlines, a connection cap, and warnings that cannot flood.

uvicorn (0.56) times out idle keep-alive connections but not a request that arrives slowly,
so one byte every few seconds would hold a connection, and its file descriptor, forever.
:func:`guarded_h11_protocol` is uvicorn's h11 protocol with three more rules:

* a request's headers must arrive within ``header_timeout_s`` of the connection opening (or
  of the previous response on a keep-alive connection);
* its body must arrive within ``body_timeout_s`` of its headers (time the server spends not
  reading, while the application is busy, does not count);
* at most ``max_connections`` connections are open at once, and at most
  ``max_connections_per_client`` from one peer address: one more is closed at once, so one
  client holding silent sockets cannot lock the others out.

A connection that breaks a deadline is closed. :class:`RepeatFilter` keeps one warning that
repeats (a flood of malformed requests) to a few lines per interval.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from app.settings import Settings

__all__ = ["RepeatFilter", "guarded_h11_protocol", "install_repeat_filter"]

log = logging.getLogger(__name__)


def guarded_h11_protocol(settings: Settings) -> type[H11Protocol]:
    """uvicorn's h11 protocol class with the deadlines and the caps of ``settings``."""
    header_timeout_s = settings.header_timeout_s
    body_timeout_s = settings.body_timeout_s
    max_connections = settings.max_connections
    max_per_client = settings.max_connections_per_client
    # Open connections per peer address (the event loop's thread alone touches it).
    per_client: collections.Counter[str] = collections.Counter()

    class GuardedH11Protocol(H11Protocol):
        _timer: asyncio.TimerHandle | None = None
        _waiting_for: object = None  # the cycle whose headers or body are awaited
        _peer: str | None = None  # counted in per_client while open

        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            if len(self.connections) > max_connections:
                log.warning(
                    "refused a connection: %d are open (MOTION_TRANSFER_MAX_CONNECTIONS)",
                    len(self.connections) - 1,
                )
                transport.abort()
                return
            peer = self.client[0] if self.client else None
            if peer is not None:
                if per_client[peer] >= max_per_client:
                    log.warning(
                        "refused a connection from %s: it has %d open "
                        "(MOTION_TRANSFER_MAX_CONNECTIONS_PER_CLIENT)",
                        peer,
                        per_client[peer],
                    )
                    transport.abort()
                    return
                per_client[peer] += 1
                self._peer = peer
            self._expect_headers()

        def connection_lost(self, exc: Exception | None) -> None:
            self._cancel()
            if self._peer is not None:
                per_client[self._peer] -= 1
                if per_client[self._peer] <= 0:
                    del per_client[self._peer]
                self._peer = None
            super().connection_lost(exc)

        def data_received(self, data: bytes) -> None:
            super().data_received(data)
            self._follow()

        def on_response_complete(self) -> None:
            super().on_response_complete()
            if not self.transport.is_closing():
                self._expect_headers()  # the next request on this connection
                self._follow()  # it may be buffered already (pipelining)

        def _follow(self) -> None:
            """Move the deadline on once a request's headers, then its body, are in."""
            if self.cycle is None or self.cycle is self._waiting_for:
                if self._waiting_for is not None and self.conn.their_state is not h11.SEND_BODY:
                    self._cancel()  # the body is complete
                return
            # A new cycle: its headers arrived.
            self._cancel()
            if self.conn.their_state is h11.SEND_BODY:
                self._waiting_for = self.cycle
                self._arm(body_timeout_s, "its body")

        def _expect_headers(self) -> None:
            self._cancel()
            self._waiting_for = self.cycle  # a cycle other than this one means: headers in
            self._arm(header_timeout_s, "its request headers")

        def _arm(self, timeout_s: float, what: str) -> None:
            self._timer = self.loop.call_later(timeout_s, self._expired, timeout_s, what)

        def _cancel(self) -> None:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            self._waiting_for = None

        def _expired(self, timeout_s: float, what: str) -> None:
            self._timer = None
            if self.transport.is_closing():
                return
            if self.flow.read_paused:  # the server is not reading: not the client's fault
                self._arm(timeout_s, what)
                return
            log.warning("closed a connection that did not send %s within %g s", what, timeout_s)
            self.transport.close()

    return GuardedH11Protocol


class RepeatFilter(logging.Filter):
    """Let at most ``burst`` records of one message template through per ``interval_s``;
    the first record after a quiet spell says how many were dropped."""

    def __init__(
        self,
        burst: int = 5,
        interval_s: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__()
        self.burst = burst
        self.interval_s = interval_s
        self._clock = clock
        self._lock = threading.Lock()
        self._windows: dict[tuple[str, str], tuple[float, int, int]] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno >= logging.ERROR:
            return True  # errors are rare and each one matters
        key = (record.name, str(record.msg))
        now = self._clock()
        with self._lock:
            start, passed, dropped = self._windows.get(key, (now, 0, 0))
            if now - start >= self.interval_s:
                if dropped:
                    record.msg = f"{record.msg} ({dropped} similar message(s) suppressed)"
                start, passed, dropped = now, 0, 0
            if passed < self.burst:
                self._windows[key] = (start, passed + 1, dropped)
                if len(self._windows) > 1000:  # bound the memory of distinct templates
                    self._windows.clear()
                return True
            self._windows[key] = (start, passed, dropped + 1)
            return False


def install_repeat_filter(*names: str, **kwargs: Any) -> RepeatFilter:
    """Add one :class:`RepeatFilter` to each named logger (e.g. ``uvicorn.error``, ``app``)."""
    flt = RepeatFilter(**kwargs)
    for name in names:
        logger = logging.getLogger(name)
        if not any(isinstance(f, RepeatFilter) for f in logger.filters):
            logger.addFilter(flt)
    return flt
