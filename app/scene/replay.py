"""The replay clock of one tab: a daemon thread that advances replay time at a fixed rate.

The thread runs only while a replay plays: it ends when the replay reaches its last row, is
paused, or the tab closes, and :meth:`Replay.start` starts a new one when needed. Every tick
runs under the tab's lock.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["REPLAY_HZ", "Replay"]

log = logging.getLogger(__name__)

REPLAY_HZ = 20.0


class Replay:
    """Args:
    lock: The tab's lock, held during each tick.
    closed: Set when the tab is gone (the thread stops at once).
    name: Thread name.
    tick: Called with the seconds since the last tick; returns False when the replay is over.
    ended: Called under the lock when the thread stops.
    """

    def __init__(
        self,
        lock: Any,
        closed: threading.Event,
        name: str,
        tick: Callable[[float], bool],
        ended: Callable[[], None],
    ) -> None:
        self._lock = lock
        self._closed = closed
        self._name = name
        self._tick = tick
        self._ended = ended
        self._thread: threading.Thread | None = None

    @property
    def running(self) -> bool:
        thread = self._thread
        return thread is not None and thread.is_alive()

    def start(self) -> None:
        """Start ticking (call under the lock; a running thread is kept)."""
        if self._thread is None:  # the thread clears this, under the lock, as it ends
            self._thread = threading.Thread(target=self._loop, name=self._name, daemon=True)
            self._thread.start()

    def join(self, timeout_s: float = 2.0) -> None:
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=timeout_s)

    def _loop(self) -> None:
        last = time.monotonic()
        running = True
        while running:
            self._closed.wait(1.0 / REPLAY_HZ)
            with self._lock:
                now = time.monotonic()
                try:
                    running = self._tick(now - last)
                except Exception:
                    if not self._closed.is_set():
                        log.exception("replay failed (%s)", self._name)
                    running = False
                last = now
                if not running:
                    self._thread = None
                    self._ended()
