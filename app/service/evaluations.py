"""Library evaluations on the server's worker pool: one background job per evaluation, with
progress and cancel, for ``/api/library/evaluations`` and the scene's coverage map.

An evaluation plans every instance (region, index) of a library of stored demonstrations with
:class:`planner.library.evaluate.LibraryWorker` — the library plan and each recording on its
own, every check — exactly as ``motion-transfer library evaluate`` does, and summarises the
rows with :func:`planner.library.coverage.coverage_from_rows` (the ``coverage.json`` layout of
:func:`~planner.library.coverage.coverage_to_dict`).

Admission, like the feasibility map's (:mod:`app.feasibility`): a job is refused at once when
the pool is full or ``settings.max_evaluations`` jobs are running
(:class:`~app.errors.Overloaded`, a 503); its recordings' task kinds are checked in the pool
before it starts (a mix is a 422). It then submits one instance at a time through the pool's
admission (each with the plan deadline); all evaluations together keep at most ``workers - 1``
(at least one) instances in flight, so a worker is left for single plans and a plan submitted
meanwhile waits for one instance at most. Bounds: :data:`MAX_REGION_SIDE`,
:data:`MAX_INSTANCES_PER_REGION`, :data:`MAX_LIBRARY`, and ``settings.evaluation_max_instances``
in all. Nothing is stored in
SQLite: the jobs live in memory (the last :data:`KEEP_FINISHED` finished ones stay readable,
one cancelled through :meth:`Evaluations.remove` is forgotten) and are gone after a restart.
"""

from __future__ import annotations

import concurrent.futures
import itertools
import logging
import threading
import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from app.errors import NotFound, Overloaded
from app.pool import WorkerPool
from app.service.arm import thread_arm
from app.service.catalogue import Catalogue
from app.service.evaluation_request import (
    MAX_INSTANCES_PER_REGION,
    MAX_LIBRARY,
    MAX_REGION_SIDE,
    EvaluationRequest,
    evaluation_config,
    stored_source,
)
from app.service.evaluation_units import check_kinds, kinds_in_process, units_in_process
from app.service.pooled import run_units
from app.settings import Settings
from planner.errors import InvalidInputError, PlannerError
from planner.library import DemonstrationLibrary
from planner.library.config import EvaluationConfig
from planner.library.coverage import Coverage, coverage_from_rows, coverage_to_dict
from planner.library.evaluate import LibraryWorker
from planner.library.results import InstanceRow, rows_in_order

__all__ = [
    "KEEP_FINISHED",
    "MAX_INSTANCES_PER_REGION",
    "MAX_LIBRARY",
    "MAX_REGION_SIDE",
    "EvaluationJob",
    "EvaluationRequest",
    "EvaluationStatus",
    "Evaluations",
    "units_in_process",
]

log = logging.getLogger(__name__)

KEEP_FINISHED = 16  # finished jobs kept readable (oldest forgotten first)


class EvaluationStatus(StrEnum):
    RUNNING = "running"
    DONE = "done"
    CANCELLED = "cancelled"
    FAILED = "failed"


@dataclass
class _State:
    rows: list[InstanceRow] = field(default_factory=list)
    status: EvaluationStatus = EvaluationStatus.RUNNING
    error: str | None = None
    finished_at: float | None = None


class EvaluationJob:
    """An evaluation being computed; see :meth:`Evaluations.start`.

    Attributes:
        id: Its id (per server run; ids are not reused while it runs).
        request: What it computes.
        config: The evaluation config of the planner.
        total: Instances to plan.
        started_at: Wall-clock time it started (``time.time()``).
    """

    def __init__(
        self,
        job_id: int,
        request: EvaluationRequest,
        config: EvaluationConfig,
        pool: WorkerPool,
        settings: Settings,
        catalogue: Catalogue,
        slots: threading.Semaphore,
    ) -> None:
        self.id = job_id
        self.request = request
        self.config = config
        self.total = len(config.keys)
        self.started_at = time.time()
        self._pool = pool
        self._settings = settings
        self._catalogue = catalogue
        self._slots = slots
        self._lock = threading.Lock()
        self._state = _State()
        self._cancelled = threading.Event()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"evaluation-{job_id}", daemon=True)

    # ------------------------------------------------------------------ reading

    @property
    def status(self) -> EvaluationStatus:
        with self._lock:
            return self._state.status

    @property
    def progress(self) -> tuple[int, int]:
        """(instances done, instances in all)."""
        with self._lock:
            return len(self._state.rows), self.total

    @property
    def error(self) -> str | None:
        """Why it failed (``None`` unless :attr:`status` is ``failed``)."""
        with self._lock:
            return self._state.error

    @property
    def done(self) -> bool:
        """Finished in any way (done, cancelled or failed)."""
        return self._done.is_set()

    @property
    def finished_at(self) -> float | None:
        with self._lock:
            return self._state.finished_at

    def rows(self) -> list[InstanceRow]:
        """The rows done so far, in unit order."""
        with self._lock:
            return rows_in_order(self._state.rows)

    def coverage(self) -> Coverage:
        """The coverage of the rows done so far (every region, since units run
        instance-major; complete once :attr:`status` is ``done``)."""
        c = self.config
        return coverage_from_rows(self.rows(), c.grid, c.names, c.confidence, c.bound)

    def coverage_dict(self) -> dict[str, Any]:
        """:meth:`coverage` in ``coverage.json``'s layout, with ``instances_done``,
        ``instances_total`` and ``complete``."""
        done, total = self.progress
        extra = {"instances_done": done, "instances_total": total, "complete": done == total}
        return coverage_to_dict(self.coverage(), extra)

    def wait(self, timeout_s: float | None = None) -> EvaluationStatus:
        """Wait until it has finished; its final status.

        Raises:
            TimeoutError: Not finished within ``timeout_s``.
        """
        if not self._done.wait(timeout_s):
            raise TimeoutError(f"the library evaluation was not done within {timeout_s} s")
        return self.status

    # ------------------------------------------------------------------ control

    def cancel(self) -> None:
        """Stop: no more units are submitted, running ones finish and are discarded."""
        self._cancelled.set()

    def _submit(self, key: tuple[int, int]) -> concurrent.futures.Future[list[InstanceRow]]:
        ids = self.request.demonstration_ids
        if self._settings.executor == "process":
            return self._pool.submit(units_in_process, self.config, ids, [key])

        def here() -> list[InstanceRow]:
            lib = lambda: DemonstrationLibrary.of(self._catalogue.prepared(i) for i in ids)  # noqa: E731
            return [LibraryWorker(self.config, {}, lib(), thread_arm()).run(key)]

        return self._pool.submit(here)

    def _finish(self, status: EvaluationStatus, error: str | None = None) -> None:
        with self._lock:
            self._state.status = status
            self._state.error = error
            self._state.finished_at = time.time()
        self._done.set()

    def _take_slot(
        self, key: tuple[int, int]
    ) -> concurrent.futures.Future[list[InstanceRow]] | None:
        """:meth:`_submit` within a slot shared by every evaluation (together they leave a
        worker for plans); ``None`` when every slot is taken."""
        if not self._slots.acquire(blocking=False):
            return None
        try:
            future = self._submit(key)
        except BaseException:
            self._slots.release()
            raise
        future.add_done_callback(lambda _: self._slots.release())
        return future

    def _take_rows(self, rows: list[InstanceRow]) -> None:
        with self._lock:
            self._state.rows.extend(rows)

    def _run(self) -> None:
        status, error = EvaluationStatus.DONE, None
        try:
            run_units(
                self.config.keys, self._take_slot, self._take_rows, self._pool, self._cancelled
            )
            if self._cancelled.is_set():
                status = EvaluationStatus.CANCELLED
        except (PlannerError, RuntimeError) as exc:  # RuntimeError: a unit crashed, or shutdown
            status, error = EvaluationStatus.FAILED, f"{type(exc).__name__}: {exc}"
        except BaseException as exc:  # a bug: said in the job and logged, not lost in a thread
            log.exception("library evaluation %s crashed", self.id)
            status, error = EvaluationStatus.FAILED, f"{type(exc).__name__}: {exc}"
        finally:
            self._finish(status, error)


class Evaluations:
    """The server's library evaluations: start, get, cancel (in memory).

    Args:
        catalogue: Where the demonstrations come from.
        pool: The bounded worker pool the units run in.
        settings: ``workers``, ``executor``, ``max_evaluations`` (jobs running at once) and
            ``evaluation_max_instances`` (instances of one job).
    """

    def __init__(self, catalogue: Catalogue, pool: WorkerPool, settings: Settings) -> None:
        self._catalogue = catalogue
        self._pool = pool
        self._settings = settings
        self._lock = threading.Lock()
        self._jobs: dict[int, EvaluationJob] = {}
        self._ids = itertools.count(1)
        # Instances of all evaluations in the pool at a time: one worker is left for plans.
        self.in_flight = max(1, settings.workers - 1)
        self._slots = threading.Semaphore(self.in_flight)

    def start(self, request: EvaluationRequest) -> EvaluationJob:
        """Check the request and its library, then start the job in the background
        (blocking: the kinds are checked in the pool; call it off the event loop).

        Raises:
            InvalidInputError: A bound broken (:meth:`EvaluationRequest.check`, more than
                ``evaluation_max_instances``), bad containers, budget or confidence.
            NotFound: An unknown demonstration (the message names it).
            MixedTaskKindsError: Recordings of different task kinds (the message names them).
            Overloaded: The pool is full, or ``max_evaluations`` jobs are running.
        """
        request.check()
        total = request.regions[0] * request.regions[1] * request.instances_per_region
        limit = self._settings.evaluation_max_instances
        if total > limit:
            raise InvalidInputError(
                f"an evaluation plans at most {limit} instances on this server "
                f"(MOTION_TRANSFER_EVALUATION_MAX_INSTANCES); {request.regions[0]} × "
                f"{request.regions[1]} regions × {request.instances_per_region} asks for {total}"
            )
        sources = [stored_source(self._catalogue, i) for i in request.demonstration_ids]
        config = evaluation_config(request, sources)
        with self._lock:
            self._check_room()
        ids = request.demonstration_ids
        if self._settings.executor == "process":
            self._pool.submit(kinds_in_process, ids).result()
        else:
            self._pool.submit(
                lambda: check_kinds([self._catalogue.prepared(i) for i in ids])
            ).result()
        with self._lock:
            self._check_room()
            job = EvaluationJob(
                next(self._ids),
                request,
                config,
                self._pool,
                self._settings,
                self._catalogue,
                self._slots,
            )
            self._jobs[job.id] = job
            self._forget_old()
        job._thread.start()
        return job

    def remove(self, job_id: int) -> EvaluationJob:
        """Cancel a job and forget it (a later :meth:`get` raises ``NotFound``); the job, in
        its last state (``cancelled`` unless it had finished).

        Raises:
            NotFound: No such job.
        """
        job = self.cancel(job_id)
        with self._lock:
            self._jobs.pop(job_id, None)
        return job

    def get(self, job_id: int) -> EvaluationJob:
        """Raises: NotFound: No such job (or it was forgotten: see :data:`KEEP_FINISHED`)."""
        with self._lock:
            job = self._jobs.get(job_id)
        if job is None:
            raise NotFound(f"library evaluation {job_id} not found")
        return job

    def cancel(self, job_id: int) -> EvaluationJob:
        """Cancel a running job (a finished one is left as it is); the job.

        Raises:
            NotFound: No such job.
        """
        job = self.get(job_id)
        job.cancel()
        return job

    def running(self) -> int:
        """Jobs running now."""
        with self._lock:
            return self._running()

    def _running(self) -> int:  # with self._lock held
        return sum(not j.done for j in self._jobs.values())

    def close(self) -> None:
        """Cancel every job and wait for their threads."""
        with self._lock:
            jobs = list(self._jobs.values())
        for job in jobs:
            job.cancel()
        for job in jobs:
            if job._thread.is_alive():
                job._thread.join()

    def _check_room(self) -> None:  # with self._lock held
        limit = self._settings.max_evaluations
        if self._running() >= limit:
            raise Overloaded(
                f"{limit} library evaluation(s) are running, the most at once; retry later",
                self._settings.retry_after_s,
            )
        self._pool.check_room()

    def _forget_old(self) -> None:  # with self._lock held
        finished = sorted(
            (j for j in self._jobs.values() if j.done), key=lambda j: j.finished_at or 0.0
        )
        for job in finished[: max(0, len(finished) - KEEP_FINISHED)]:
            del self._jobs[job.id]
