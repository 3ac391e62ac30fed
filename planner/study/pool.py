"""The local backend: this process (one worker) or a pool of spawned processes.

The backend runs any worker type built as ``worker_type(config, demonstrations)`` with a
``run(key)`` method (:class:`~planner.study.worker.StudyWorker` by default; the library's
evaluation has its own), so studies and library evaluations share one pool.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from planner.demonstration import Demonstration
from planner.study.worker import StudyWorker

__all__ = ["LocalBackend", "WorkerType"]

# A worker class (or factory): ``worker_type(config, demonstrations)`` has ``run(key)``.
WorkerType = Callable[[Any, Mapping[str, Demonstration]], Any]

_WORKER: Any = None


def _init_worker(
    config: Any,
    demonstrations: Mapping[str, Demonstration],
    ignore_sigint: bool,
    worker_type: WorkerType = StudyWorker,
) -> None:
    """Pool initializer: one worker per process."""
    global _WORKER
    if ignore_sigint:
        # Ctrl-C reaches the whole process group; only the parent handles it.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER = worker_type(config, demonstrations)


def _run_unit(key: Any) -> Any:
    if _WORKER is None:
        raise RuntimeError("worker not initialised (call _init_worker first)")
    return _WORKER.run(key)


def _chunksize(remaining: int, workers: int) -> int:
    # Small chunks keep the ETA smooth and lose little on an interrupt.
    return max(1, min(8, remaining // (workers * 16)))


class LocalBackend:
    """Processes on this machine; ``workers == 1`` plans in this process.

    Workers are *spawned*, so a script running a study needs the
    ``if __name__ == "__main__":`` guard.
    """

    name = "local"

    def __init__(
        self,
        config: Any,
        demonstrations: Mapping[str, Demonstration],
        workers: int,
        worker_type: WorkerType = StudyWorker,
    ) -> None:
        self.config = config
        self.demonstrations = demonstrations
        self.workers = workers
        self.worker_type = worker_type
        self._pool: Any = None

    def results(self, todo: Sequence[Any]) -> Iterator[Any]:
        """The result of every unit in ``todo`` (a study's rows), in order of completion."""
        if self.workers == 1:
            _init_worker(self.config, self.demonstrations, False, self.worker_type)
            return (_run_unit(key) for key in todo)
        # spawn: workers do not inherit the parent's threads (tqdm's monitor) or locks.
        # Children are born ignoring SIGINT (an ignored signal stays ignored across exec), so
        # a Ctrl-C while they import is handled by the parent alone.
        context = mp.get_context("spawn")
        in_main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if in_main else None
        try:
            self._pool = context.Pool(
                self.workers,
                initializer=_init_worker,
                initargs=(self.config, dict(self.demonstrations), True, self.worker_type),
            )
        finally:
            if in_main:
                signal.signal(signal.SIGINT, previous)
        chunk = _chunksize(len(todo), self.workers)
        return self._pool.imap_unordered(_run_unit, todo, chunk)

    def stop(self, finished: bool) -> None:
        """Wait for the pool (``finished``) or end it at once (interrupt, crash)."""
        if self._pool is None:
            return
        if finished:
            self._pool.close()
        else:
            self._pool.terminate()
        self._pool.join()
        self._pool = None
