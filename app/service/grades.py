"""Quality grades of the stored demonstrations (:mod:`planner.quality`), cached in memory and
in the database with each demonstration.

An upload is graded in its own pool job, with its preparation (the catalogue stores the
grade here); the others (the shipped demonstrations, rows stored before the grade existed,
shipped ones whose files changed) are graded on first read in the pool in the background,
and only while a worker is free, so that a probe never takes a plan's place in the queue
nor makes a request wait or see 503 (busy: tried again at the next read).
"""

from __future__ import annotations

import concurrent.futures
import json
import logging
import threading
from collections.abc import Callable

from app.errors import ServiceError
from app.pool import WorkerPool
from app.service.arm import thread_arm
from app.storage import Storage
from app.worker import grade_in_process, grade_recording
from planner.quality import RecordingQuality
from planner.transfer import PreparedDemonstration

__all__ = ["Grades"]

log = logging.getLogger(__name__)


class Grades:
    """The quality grade of each demonstration by id.

    Args:
        storage: The open storage.
        pool: The bounded pool that probes grades not stored yet.
        executor: The pool's kind, ``"process"`` or ``"thread"``.
        prepared: The catalogue's cached preparation by id (thread pools grade with it).
    """

    def __init__(
        self,
        storage: Storage,
        pool: WorkerPool,
        executor: str,
        prepared: Callable[[int], PreparedDemonstration],
    ) -> None:
        self.storage = storage
        self._pool = pool
        self._executor = executor
        self._prepared = prepared
        self._lock = threading.Lock()
        self._cache: dict[int, RecordingQuality] = {}
        self._grading: set[int] = set()  # ids being probed in the pool

    def get(self, demo_id: int) -> RecordingQuality | None:
        """The grade: cached, else stored, else ``None`` while it is probed (module
        docstring)."""
        with self._lock:
            cached = self._cache.get(demo_id)
        if cached is not None:
            return cached
        text = self.storage.demonstration_quality(demo_id)
        if text is not None:
            try:
                quality = RecordingQuality.from_dict(json.loads(text))
            except (ValueError, KeyError, TypeError):  # an older layout: probe again
                pass
            else:
                with self._lock:
                    self._cache[demo_id] = quality
                return quality
        self._grade_later(demo_id)
        return None

    def remember(self, demo_id: int, quality: RecordingQuality) -> None:
        """Store a demonstration's grade."""
        self.storage.set_demonstration_quality(demo_id, json.dumps(quality.to_dict()))
        with self._lock:
            self._cache[demo_id] = quality

    def forget(self, demo_id: int) -> None:
        """Drop the cached grade (the texts changed, which clears the stored one, or the
        demonstration was deleted)."""
        with self._lock:
            self._cache.pop(demo_id, None)

    def _grade_later(self, demo_id: int) -> None:
        status = self._pool.status()
        with self._lock:
            if demo_id in self._grading or status.running + status.queued >= status.workers:
                return
            self._grading.add(demo_id)
        try:
            if self._executor == "process":
                future = self._pool.submit(grade_in_process, demo_id)
            else:
                future = self._pool.submit(
                    lambda: grade_recording(self._prepared(demo_id), thread_arm())
                )
        except ServiceError:  # full or closing meanwhile: the next read tries again
            with self._lock:
                self._grading.discard(demo_id)
            return

        def done(f: concurrent.futures.Future[RecordingQuality | None]) -> None:
            try:
                quality = None if f.cancelled() or f.exception() else f.result()
                if quality is not None:
                    self.remember(demo_id, quality)
            except Exception:  # e.g. the storage closed at shutdown: graded next time
                log.exception("storing the grade of demonstration %s failed", demo_id)
            finally:
                with self._lock:
                    self._grading.discard(demo_id)

        future.add_done_callback(done)
