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
import hashlib
import itertools
import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from app import worker
from app.errors import NotFound, Overloaded
from app.pool import WorkerPool
from app.service.arm import thread_arm
from app.service.catalogue import Catalogue
from app.settings import Settings
from planner.containers import Container
from planner.demonstration import container_to_json
from planner.errors import InvalidInputError, PlannerError
from planner.library import DemonstrationLibrary, LibraryBudget, RegionGrid
from planner.library.bounds import BoundMethod
from planner.library.config import DEFAULT_CONFIDENCE, EvaluationConfig
from planner.library.coverage import Coverage, coverage_from_rows, coverage_to_dict
from planner.library.evaluate import LibraryWorker
from planner.library.results import InstanceRow, rows_in_order
from planner.library.sampling import (
    DEFAULT_SIZE_SPREAD,
    DEFAULT_YAW_RANGE_DEG,
    InstanceDistribution,
)
from planner.study.config import DemonstrationSource
from planner.transfer import Method, PreparedDemonstration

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

MAX_REGION_SIDE = 8  # regions along x and along y, at most
MAX_INSTANCES_PER_REGION = 16
MAX_LIBRARY = 8  # recordings of one evaluation, at most
KEEP_FINISHED = 16  # finished jobs kept readable (oldest forgotten first)
RETRY_WHEN_BUSY_S = 0.2  # a unit refused by a full pool is submitted again after this [s]


@dataclass(frozen=True)
class EvaluationRequest:
    """What an evaluation runs (the instance distribution of
    :class:`~planner.library.sampling.InstanceDistribution`).

    Attributes:
        demonstration_ids: The library (1–:data:`MAX_LIBRARY` stored demonstrations of one
            task kind).
        primary: Nominal held container.
        passive: Nominal receiving container.
        regions: (nx, ny) regions over the passive's workspace, each side
            1–:data:`MAX_REGION_SIDE`.
        instances_per_region: 1–:data:`MAX_INSTANCES_PER_REGION`.
        seed: Root seed of the draws (≥ 0).
        confidence: Of the lower bounds, in (0, 1).
        bound: ``"clopper-pearson"`` or ``"hoeffding"``.
        budget: Of each library plan (``None``: the default).
        method: ``"cframe"`` or ``"baseline"``.
        size_spread: Relative spread of a, b, h of both containers, in [0, 0.5].
        yaw_range_deg: Passive yaw range [deg].
    """

    demonstration_ids: tuple[int, ...]
    primary: Container
    passive: Container
    regions: tuple[int, int] = (4, 4)
    instances_per_region: int = 2
    seed: int = 0
    confidence: float = DEFAULT_CONFIDENCE
    bound: str = BoundMethod.CLOPPER_PEARSON.value
    budget: LibraryBudget | None = None
    method: str = Method.CFRAME.value
    size_spread: float = DEFAULT_SIZE_SPREAD
    yaw_range_deg: tuple[float, float] = DEFAULT_YAW_RANGE_DEG

    def to_json(self) -> dict[str, Any]:
        """The request as JSON-ready data (containers as a, b, n, h, wall_m)."""
        budget = self.budget or LibraryBudget()
        return {
            "demonstration_ids": list(self.demonstration_ids),
            "primary": container_to_json(self.primary),
            "passive": container_to_json(self.passive),
            "regions": {"nx": self.regions[0], "ny": self.regions[1]},
            "instances_per_region": self.instances_per_region,
            "seed": self.seed,
            "confidence": self.confidence,
            "bound": BoundMethod.parse(self.bound).value,
            "method": Method.parse(self.method).value,
            "budget": {"max_recordings": budget.max_recordings, "max_plans": budget.max_plans},
            "size_spread": self.size_spread,
            "yaw_range_deg": list(self.yaw_range_deg),
        }

    def check(self) -> None:
        """The bounds of the module docstring.

        Raises:
            InvalidInputError: A bound broken; the message names it.
        """
        ids = self.demonstration_ids
        if not 1 <= len(ids) <= MAX_LIBRARY:
            raise InvalidInputError(
                f"an evaluation takes 1–{MAX_LIBRARY} demonstrations, got {len(ids)}"
            )
        if len(set(ids)) != len(ids):
            raise InvalidInputError(f"demonstration_ids name a demonstration twice: {list(ids)}")
        nx, ny = self.regions
        if not (1 <= nx <= MAX_REGION_SIDE and 1 <= ny <= MAX_REGION_SIDE):
            raise InvalidInputError(
                f"regions must be 1–{MAX_REGION_SIDE} along each side, got {nx} × {ny}"
            )
        n = self.instances_per_region
        if not 1 <= n <= MAX_INSTANCES_PER_REGION:
            raise InvalidInputError(
                f"instances_per_region must be 1–{MAX_INSTANCES_PER_REGION}, got {n}"
            )
        Method.parse(self.method)
        BoundMethod.parse(self.bound)


def _source(catalogue: Catalogue, demo_id: int) -> DemonstrationSource:
    """A stored demonstration as an evaluation's recording: its name, a folder-like label
    (``demonstrations/<id>``, not read) and the digest of its stored texts."""
    row = catalogue.storage.get_demonstration(demo_id)
    if row is None:
        raise NotFound(f"demonstration {demo_id} not found")
    digest = hashlib.sha256()
    for text in (row.joint_angles, row.object_poses, row.task_json):
        digest.update((text or "").encode())
        digest.update(b"\0")
    return DemonstrationSource(row.name, Path("demonstrations") / str(demo_id), digest.hexdigest())


def _config(request: EvaluationRequest, sources: Sequence[DemonstrationSource]) -> EvaluationConfig:
    nx, ny = request.regions
    return EvaluationConfig(
        demonstrations=tuple(sources),
        distribution=InstanceDistribution(
            request.primary, request.passive, request.size_spread, request.yaw_range_deg
        ),
        grid=RegionGrid(nx, ny),
        instances_per_region=request.instances_per_region,
        seed=request.seed,
        confidence=request.confidence,
        bound=BoundMethod.parse(request.bound),
        budget=request.budget or LibraryBudget(),
        method=Method.parse(request.method),
        name="library evaluation",
    )


# ------------------------------------------------------------------------------- units


def _kinds(library: Sequence[PreparedDemonstration]) -> None:
    DemonstrationLibrary.of(library)  # MixedTaskKindsError names the kinds


def kinds_in_process(demo_ids: tuple[int, ...]) -> None:
    """Worker-process entry point: raise ``MixedTaskKindsError`` for a library of mixed
    task kinds (the preparations stay cached for the units)."""
    _kinds([worker._load_prepared(i) for i in demo_ids])


# One LibraryWorker per evaluation config in each worker process (the last few).
_workers: dict[str, LibraryWorker] = {}
_MAX_CACHED_WORKERS = 2


def _library_worker(
    config: EvaluationConfig, library: Callable[[], DemonstrationLibrary], arm: Any
) -> LibraryWorker:
    key = config.digest()
    cached = _workers.get(key)
    if cached is None:
        while len(_workers) >= _MAX_CACHED_WORKERS:
            _workers.pop(next(iter(_workers)))
        cached = _workers[key] = LibraryWorker(config, {}, library(), arm)
    return cached


def units_in_process(
    config: EvaluationConfig, demo_ids: tuple[int, ...], keys: list[tuple[int, int]]
) -> list[InstanceRow]:
    """Worker-process entry point: the rows of units ``keys`` (region, index)."""
    lib = lambda: DemonstrationLibrary.of(worker._load_prepared(i) for i in demo_ids)  # noqa: E731
    runner = _library_worker(config, lib, worker._arm)
    return [runner.run(k) for k in keys]


# ------------------------------------------------------------------------------- jobs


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

    def _run(self) -> None:
        todo = list(self.config.keys)
        pending: set[concurrent.futures.Future[list[InstanceRow]]] = set()
        status, error = EvaluationStatus.DONE, None
        try:
            while (todo or pending) and not self._cancelled.is_set():
                # A slot shared by every evaluation: together they leave a worker for plans.
                while todo and self._slots.acquire(blocking=False):
                    try:
                        future = self._submit(todo[0])
                    except Overloaded:
                        self._slots.release()
                        if self._pool.closed:
                            raise
                        break  # the pool is busy with other requests: this unit waits
                    future.add_done_callback(lambda _: self._slots.release())
                    pending.add(future)
                    todo.pop(0)
                if not pending:
                    self._cancelled.wait(RETRY_WHEN_BUSY_S)
                    continue
                finished, pending = concurrent.futures.wait(
                    pending, timeout=0.2, return_when=concurrent.futures.FIRST_COMPLETED
                )
                for future in finished:
                    rows = future.result()
                    with self._lock:
                        self._state.rows.extend(rows)
            if self._cancelled.is_set():
                status = EvaluationStatus.CANCELLED
        except (PlannerError, RuntimeError) as exc:  # RuntimeError: a unit crashed, or shutdown
            status, error = EvaluationStatus.FAILED, f"{type(exc).__name__}: {exc}"
        except BaseException as exc:  # a bug: said in the job and logged, not lost in a thread
            log.exception("library evaluation %s crashed", self.id)
            status, error = EvaluationStatus.FAILED, f"{type(exc).__name__}: {exc}"
        finally:
            for future in pending:
                future.cancel()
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
        sources = [_source(self._catalogue, i) for i in request.demonstration_ids]
        config = _config(request, sources)
        with self._lock:
            self._check_room()
        ids = request.demonstration_ids
        if self._settings.executor == "process":
            self._pool.submit(kinds_in_process, ids).result()
        else:
            self._pool.submit(lambda: _kinds([self._catalogue.prepared(i) for i in ids])).result()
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
