"""Running plans: one way in, :meth:`PlanRunner.submit` → a :class:`~concurrent.futures.Future`.

Every plan is one computation (:func:`app.worker.compute_plans`) submitted once:

* in the bounded :class:`~app.pool.WorkerPool` (the default): at most ``workers +
  queue_limit`` jobs are admitted at a time, one more raises :class:`~app.errors.Overloaded`
  at once; a job not done within the pool's deadline fails with
  :class:`~app.errors.PlanTimeout` (its worker is killed and replaced), one whose worker
  passes the memory ceiling with :class:`~app.errors.ResourceLimitExceeded`;
* or ``here=True``: in the calling thread, outside the pool's bounds (the command line,
  tests), keeping the in-memory :class:`~planner.transfer.Plan`.

Two thin adapters turn the future into records (:mod:`app.service.records`), stored unless
``store=False``: :meth:`PlanRunner.run` blocks (threads such as the scene's callbacks),
:meth:`PlanRunner.run_async` awaits (the REST API). A result is stored only when it arrived
in time, so a timed-out job leaves nothing behind.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
from collections.abc import Mapping
from typing import Any

from app.options import PlanningOptions
from app.pool import WorkerPool
from app.service.arm import thread_arm
from app.service.catalogue import Catalogue
from app.service.records import PlanJob, PlanRecord, Records, check_source
from app.worker import (
    PlanDocument,
    compute_library_plans,
    compute_plans,
    documents_in_process,
    library_documents,
    library_documents_in_process,
    plan_documents,
)
from planner.transfer import TaskInstance
from planner.workspace import check_task

__all__ = ["PlanRunner", "check_request"]


def check_request(instance: TaskInstance, options: PlanningOptions) -> None:
    """The planner's rules for a requested task (:func:`planner.workspace.check_task`).

    Raises:
        InvalidInputError: A bad tilt threshold; ``OffTableError``: the passive is off the
            table or out of the workspace.
    """
    check_task(instance.T_world_passive, options.tilt_threshold_deg)


class PlanRunner:
    """Plans of the catalogue's demonstrations, in the pool or here, turned into records.

    Args:
        catalogue: Where demonstrations and their preparations come from.
        records: Where plans are stored.
        pool: The bounded worker pool.
        executor: The pool's kind: ``"process"`` (workers read the database themselves) or
            ``"thread"`` (they use ``catalogue``).
    """

    def __init__(
        self, catalogue: Catalogue, records: Records, pool: WorkerPool, executor: str
    ) -> None:
        self.catalogue = catalogue
        self.records = records
        self.pool = pool
        self.executor = executor

    def submit(
        self, job: PlanJob, *, here: bool = False
    ) -> concurrent.futures.Future[list[PlanDocument]]:
        """Start a job; its future gives one :class:`~app.worker.PlanDocument` per method
        (made here: with its :class:`~planner.transfer.Plan`), nothing stored.

        The future fails with :class:`~app.errors.PlanTimeout` after the pool's deadline,
        :class:`~app.errors.NotFound` if the demonstration went meanwhile, a
        ``PlannerError`` from the planner; a crashed worker gives
        :class:`~app.errors.Overloaded`.

        A library job (``job.library_ids``) plans from those demonstrations
        (:func:`~app.worker.compute_library_plans`); each document names the one it used.

        Raises:
            NotFound: No such demonstration (every id checked first, before taking a slot;
                the message names the first missing one).
            InvalidInputError: The instance or options break :func:`check_request`.
            Overloaded: At once when the pool and its queue are full (retry later).
        """
        for demo_id in job.demonstration_ids:
            self.catalogue.require(demo_id)
        check_request(job.instance, job.options)
        if here:
            done: concurrent.futures.Future[list[PlanDocument]] = concurrent.futures.Future()
            try:
                done.set_result(self._compute(job, keep_plans=True))
            except Exception as exc:  # the caller meets it at result(), as from the pool
                done.set_exception(exc)
            return done
        # The JSON documents are made by the worker: encoding a path is the costliest part
        # of a plan outside the planner, and in a process it does not take the server's GIL.
        if self.executor != "process":
            return self.pool.submit(lambda: self._compute(job))
        common = (job.instance, job.methods, job.options)
        if job.library_ids:
            args = (job.library_ids, *common, job.budget, job.task)
            return self.pool.submit(library_documents_in_process, *args)
        return self.pool.submit(documents_in_process, job.demonstration_id, *common, job.task)

    def run(
        self,
        job: PlanJob,
        request: Mapping[str, Any] | None = None,
        *,
        here: bool = False,
        store: bool = True,
        source: str = "api",
    ) -> list[PlanRecord]:
        """:meth:`submit`, wait, then the records (stored unless ``store`` is false).

        Args:
            request: The caller's own description of the request, stored with the plans
                (see :meth:`Records.create`).
            source: ``"api"`` or ``"scene"``, stored with the plans.

        Raises:
            As :meth:`submit` and its future; InvalidInputError: an unknown ``source``.
        """
        check_source(source)
        documents = self.submit(job, here=here).result()
        return self.records.create(job, documents, request, store=store, source=source)

    async def run_async(
        self,
        job: PlanJob,
        request: Mapping[str, Any] | None = None,
        *,
        store: bool = True,
        source: str = "api",
    ) -> list[PlanRecord]:
        """:meth:`run` in the pool for event-loop callers (the storing in a thread)."""
        check_source(source)
        documents = await asyncio.wrap_future(self.submit(job))
        return await asyncio.to_thread(
            self.records.create, job, documents, request, store=store, source=source
        )

    def _compute(self, job: PlanJob, keep_plans: bool = False) -> list[PlanDocument]:
        """Plan in the calling thread (with its own arm model); the request is checked."""
        arm = thread_arm()
        if job.library_ids:
            library = [(i, self.catalogue.prepared(i, job.task)) for i in job.library_ids]
            ids, plans = compute_library_plans(
                library, job.instance, job.methods, job.options, job.budget, arm
            )
            return library_documents(ids, plans, keep_plans)
        prepared = self.catalogue.prepared(job.demonstration_id, job.task)
        computed = compute_plans(prepared, job.instance, job.methods, job.options, arm)
        return plan_documents(computed, keep_plans)
