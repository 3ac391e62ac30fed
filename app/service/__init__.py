"""The planning service: the one layer the REST routes and the 3D scene both call.

:class:`PlanningService` holds the storage, a bounded :class:`~app.pool.WorkerPool`
(``self.pool``) of ``settings.workers`` worker processes (``settings.executor = "process"``,
the default: planning never holds this process's GIL and runs at a lower CPU priority, see
:mod:`app.worker`) or threads (``"thread"``, tests), and one part per concept:

* :mod:`~app.service.catalogue` (``self.catalogue``): demonstrations, their caches, uploads;
* :mod:`~app.service.plans` (``self.plans``): running plans, one way in
  (:meth:`~app.service.plans.PlanRunner.submit` → a future) with a blocking and an async
  adapter;
* :mod:`~app.service.records` (``self.records``): stored plans;
* :mod:`~app.service.export` (``self.export``): the playback CSV of a stored plan;
* :mod:`~app.service.evaluations` (``self.evaluations``): library evaluations as background
  jobs with progress and cancel (``start(EvaluationRequest) -> EvaluationJob``).

Its methods are the callers' short names for those parts: :meth:`~PlanningService.plan` /
:meth:`~PlanningService.compare` plan in the calling thread (the command line, tests; the
in-memory ``Plan`` is kept), :meth:`~PlanningService.submit_plans` in the pool, nothing stored
(the scene, which stores on Save); the REST API awaits ``self.plans.run_async``.

Errors: :class:`NotFound` (unknown id), :class:`Conflict` (name taken, built-in demonstration,
demonstration still has plans, plan already saved), :class:`Overloaded` / :class:`PlanTimeout`
(try again later), :class:`ResourceLimitExceeded`, and
:class:`~planner.errors.InvalidInputError` from the planner or from the request's checks
(:mod:`planner.workspace`: a passive off the table; :mod:`planner.options`: a bad tilt; a bad
name). A plan that fails kinematically is *not* an error: it is returned with
``report["reached_goal"] == False`` and the reason.
"""

from __future__ import annotations

import concurrent.futures
import importlib.metadata
import logging
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from app.errors import (
    Conflict,
    NotFound,
    Overloaded,
    PlanTimeout,
    ResourceLimitExceeded,
    ServiceError,
)
from app.options import PlanningOptions
from app.pool import WorkerPool
from app.service.arm import thread_arm
from app.service.catalogue import (
    BUILTIN_DEMONSTRATIONS_DIR,
    MAX_NAME_LENGTH,
    Catalogue,
    DemonstrationRecord,
    Upload,
    check_name,
    ensure_builtin_demonstrations,
)
from app.service.evaluations import EvaluationJob, EvaluationRequest, Evaluations
from app.service.export import Exporter
from app.service.plans import PlanRunner, check_request
from app.service.records import (
    DEFAULT_OPTIONS,
    PLAN_SOURCES,
    PlanJob,
    PlanRecord,
    Records,
)
from app.settings import Settings
from app.storage import Storage
from app.worker import EncodedPlan, init_process
from planner.defaults import PLAYBACK_SPEED_FRACTION
from planner.presets import Preset, load_presets
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
from planner.transfer import Method, PreparedDemonstration, TaskInstance
from planner.workspace import OffTableError, check_passive_on_table

__all__ = [
    "BUILTIN_DEMONSTRATIONS_DIR",
    "DEFAULT_OPTIONS",
    "MAX_NAME_LENGTH",
    "PASSIVE_WORKSPACE_X_M",
    "PASSIVE_WORKSPACE_Y_M",
    "PLAN_SOURCES",
    "Conflict",
    "DemonstrationRecord",
    "EvaluationJob",
    "EvaluationRequest",
    "NotFound",
    "OffTableError",
    "Overloaded",
    "PlanJob",
    "PlanRecord",
    "PlanTimeout",
    "PlanningService",
    "ResourceLimitExceeded",
    "ServiceError",
    "Upload",
    "app_version",
    "check_name",
    "check_passive_on_table",
    "check_request",
    "thread_arm",
]

log = logging.getLogger(__name__)

BOTH_METHODS = (Method.CFRAME, Method.BASELINE)


def app_version() -> str:
    try:
        return importlib.metadata.version("motion-transfer")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


def _by_method(records: list[PlanRecord]) -> dict[str, PlanRecord]:
    return {r.method: r for r in records}


class PlanningService:
    """Demonstrations, plans and the planning pool behind the REST API and the 3D scene.

    Args:
        settings: Server settings (pool size, queue limit, timeout, database path).
        storage: An open :class:`~app.storage.Storage`; by default one is opened at
            ``settings.db_path`` and closed by :meth:`close`.
        builtin_dir: Folder of shipped demonstrations ensured at start (``None``: none).
    """

    def __init__(
        self,
        settings: Settings | None = None,
        storage: Storage | None = None,
        builtin_dir: Path | None = BUILTIN_DEMONSTRATIONS_DIR,
    ) -> None:
        self.settings = s = settings or Settings()
        self._owns_storage = storage is None
        self.storage = storage or Storage(s.db_path)
        self.started_at = time.time()
        self._started_monotonic = time.monotonic()
        self._closed = False
        self._threads: list[threading.Thread] = []
        if builtin_dir is not None:
            ensure_builtin_demonstrations(self.storage, builtin_dir)
        # Every worker process (replacements too) prepares the built-in demonstrations first.
        builtin = tuple(r.id for r in self.storage.list_demonstrations() if r.builtin)
        self.pool = WorkerPool(
            s.workers,
            s.queue_limit,
            s.plan_timeout_s,
            s.retry_after_s,
            executor=s.executor,
            memory_limit_bytes=s.worker_memory_limit_mb * 2**20,
            initializer=init_process,
            initargs=(str(self.storage.db_path), builtin, s.prepared_cache),
        )
        self.catalogue = Catalogue(
            self.storage, self.pool, s.executor, s.prepared_cache, s.demonstration_cache
        )
        self.records = Records(self.storage)
        self.plans = PlanRunner(self.catalogue, self.records, self.pool, s.executor)
        self.export = Exporter(self.records, self.catalogue)
        self.evaluations = Evaluations(self.catalogue, self.pool, s)

    # ------------------------------------------------------------------ lifecycle

    def close(self) -> None:
        """Stop the pool (running plans finish, queued ones are dropped) and the storage."""
        if self._closed:
            return
        self._closed = True
        self.evaluations.close()
        self.pool.close()
        for thread in self._threads:  # they use the storage: finish before it closes
            thread.join()
        if self._owns_storage:
            self.storage.close()

    def warm_up(self) -> None:
        """Prepare the built-in demonstrations in this process in the background (for
        :meth:`prepared` and :meth:`plan`; worker processes prepare them when they start)."""
        ids = self.catalogue.builtin_ids()

        def work() -> None:
            from planner import cavity
            from planner.resolved_rate import warm_up

            # The cavity kernel first: listing a recording recognises its task, which builds
            # a tool's cavity, and numba's compiler lock is then held for tens of seconds by
            # the resolved-rate kernels' first compile (a fresh install) — a listing must not
            # wait for that.
            cavity.warm_up()
            warm_up()  # the compiled kernels, for plans run in this process (the scene's)
            for demo_id in ids:
                if self._closed:
                    return
                try:
                    self.catalogue.prepared(demo_id)
                except Exception:  # a broken demonstration answers on use, not here
                    log.exception("preparing demonstration %s failed", demo_id)

        # toppra is imported with stand-ins for scipy.interpolate, scipy.sparse and matplotlib
        # in sys.modules for a moment (planner.topp): here, before other threads import.
        import planner.topp  # noqa: F401

        thread = threading.Thread(target=work, name="warm-up", daemon=True)
        self._threads.append(thread)
        thread.start()

    def status(self) -> dict[str, Any]:
        """``{"uptime_s", "workers", "running", "queued", "capacity"}`` of the pool."""
        pool = self.pool.status()
        return {
            "uptime_s": time.monotonic() - self._started_monotonic,
            "workers": pool.workers,
            "running": pool.running,
            "queued": pool.queued,
            "capacity": pool.capacity,
        }

    def scene_url(self, plan_id: int) -> str:
        """Relative URL that opens the plan in the 3D scene (``GET /scene`` redirects)."""
        return f"/scene?plan={plan_id}"

    def list_objects(self) -> list[Preset]:
        """Container presets, by name."""
        return sorted(load_presets().values(), key=lambda p: p.name)

    # ------------------------------------------------------------------ demonstrations

    def ensure_builtin_demonstrations(self, folder: Path = BUILTIN_DEMONSTRATIONS_DIR) -> None:
        """:func:`~app.service.catalogue.ensure_builtin_demonstrations`, caches refreshed."""
        for demo_id in ensure_builtin_demonstrations(self.storage, folder):
            self.catalogue.forget(demo_id)

    def list_demonstrations(self) -> list[DemonstrationRecord]:
        return self.catalogue.demonstrations()

    def get_demonstration(self, demo_id: int) -> DemonstrationRecord:
        return self.catalogue.get(demo_id)

    def prepared(self, demo_id: int) -> PreparedDemonstration:
        return self.catalogue.prepared(demo_id)

    def add_demonstration(
        self, joint_angles_text: str, object_poses_text: str, task_json_text: str | None, name: str
    ) -> DemonstrationRecord:
        upload = Upload(joint_angles_text, object_poses_text, task_json_text, name)
        return self.catalogue.add(upload)

    def delete_demonstration(self, demo_id: int, cascade: bool = False) -> int:
        return self.catalogue.delete(demo_id, cascade)

    # ------------------------------------------------------------------ planning
    #
    # One way to plan, self.plans.submit(job) -> Future; these are its callers' shapes
    # (in the pool, blocking or awaited: self.plans.run(job) / self.plans.run_async(job)).

    def plan(
        self,
        demo_id: int,
        instance: TaskInstance,
        method: Method | str = Method.CFRAME,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
        *,
        store: bool = True,
        source: str = "api",
    ) -> PlanRecord:
        """One plan in the calling thread (blocking, thread-safe, outside the pool's bounds),
        stored unless ``store`` is false; the record keeps the in-memory plan."""
        job = PlanJob(demo_id, instance, (Method.parse(method),), options)
        return self.plans.run(job, request, here=True, store=store, source=source)[0]

    def compare(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
        *,
        store: bool = True,
        source: str = "api",
    ) -> dict[str, PlanRecord]:
        """Both methods in the calling thread; ``{"cframe": ..., "baseline": ...}``."""
        job = PlanJob(demo_id, instance, BOTH_METHODS, options)
        return _by_method(self.plans.run(job, request, here=True, store=store, source=source))

    def submit_plans(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions = DEFAULT_OPTIONS,
    ) -> concurrent.futures.Future[list[EncodedPlan]]:
        """The pool's plan documents of one instance, nothing stored (see
        :meth:`~app.service.plans.PlanRunner.submit`); :meth:`store_documents` stores them."""
        return self.plans.submit(PlanJob(demo_id, instance, methods, options))

    def submit(self, job: PlanJob) -> concurrent.futures.Future[list[EncodedPlan]]:
        """Any job in the pool, nothing stored (:meth:`~app.service.plans.PlanRunner.submit`):
        e.g. a library plan, ``PlanJob.of_library(ids, instance)``, whose documents name the
        recording used (``document.demonstration_id``); :meth:`store_job` stores them."""
        return self.plans.submit(job)

    def store_job(
        self, job: PlanJob, documents: Sequence[EncodedPlan], source: str = "scene"
    ) -> list[PlanRecord]:
        """Store the documents of :meth:`submit` (one transaction; a library plan under the
        recording it used)."""
        return self.records.create(job, documents, None, store=True, source=source)

    def store_documents(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions,
        documents: Sequence[EncodedPlan],
        source: str = "scene",
    ) -> list[PlanRecord]:
        """Store plan documents from :meth:`submit_plans` (one transaction)."""
        job = PlanJob(demo_id, instance, tuple(Method.parse(d.method) for d in documents), options)
        return self.records.create(job, documents, None, store=True, source=source)

    # ------------------------------------------------------------------ stored plans

    def save_plan(self, record: PlanRecord, source: str | None = None) -> PlanRecord:
        return self.records.save(record, source)

    def get_plan(self, plan_id: int, include_path: bool = True) -> PlanRecord:
        return self.records.get(plan_id, include_path)

    def list_plans(
        self, demonstration_id: int | None = None, limit: int = 100, offset: int = 0
    ) -> list[PlanRecord]:
        return self.records.recent(demonstration_id, limit, offset)

    def count_plans(self, demonstration_id: int | None = None) -> int:
        return self.records.count(demonstration_id)

    def delete_plan(self, plan_id: int) -> None:
        self.records.delete(plan_id)

    def export_refusal(self, plan_id: int) -> str | None:
        return self.export.refusal(plan_id)

    def plan_csv(
        self, plan_id: int, force: bool = False, speed_fraction: float = PLAYBACK_SPEED_FRACTION
    ) -> str:
        return self.export.csv(plan_id, force, speed_fraction)
