"""The planning service: the one layer the REST routes and the 3D scene both call.

It owns the storage, the demonstration caches (parsed demonstrations and their
:class:`~planner.transfer.PreparedDemonstration`), and the bounded planning pool.

Threading model:

* :meth:`PlanningService.plan` and :meth:`PlanningService.compare` are blocking and
  thread-safe: they plan in the calling thread with that thread's own
  :class:`~planner.robot.BaxterLeftArm` (the arm model is not thread-safe). Call them from a
  worker thread (e.g. a viser callback), never from an event loop.
* :meth:`PlanningService.plan_async` / :meth:`PlanningService.compare_async` run the same work
  in a pool of ``settings.workers`` worker processes (``settings.executor = "process"``, the
  default: planning never holds this process's GIL and runs at a lower CPU priority, see
  :mod:`app.worker`) or threads (``"thread"``). At most ``workers + queue_limit`` requests
  are admitted at a time; one more raises :class:`Overloaded` at once (the API answers 503
  with ``Retry-After``). A request not done within ``settings.plan_timeout_s`` raises
  :class:`PlanTimeout`; its result is discarded when it arrives, never stored. A worker
  process that dies is replaced (the requests it held get :class:`Overloaded`).
* Everything else is a short SQLite read or write (a plain method; the routes call them from
  FastAPI's thread pool).

Errors: :class:`NotFound` (unknown id), :class:`Conflict` (name taken, built-in demonstration,
demonstration still has plans), :class:`Overloaded` / :class:`PlanTimeout` (try again later),
and :class:`~planner.errors.InvalidInputError` from the planner or from the checks here (a
passive off the table, a bad name). A plan that fails kinematically is *not* an error: it is
stored and returned with ``report["reached_goal"] == False`` and the reason.

Deleting a demonstration that still has plans raises :class:`Conflict` unless
``cascade=True``, which deletes its plans with it; built-in demonstrations cannot be deleted.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import importlib.metadata
import json
import logging
import math
import multiprocessing
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import Conflict, NotFound, Overloaded, PlanTimeout, ServiceError
from app.options import PlanningOptions
from app.settings import Settings
from app.storage import DemonstrationRow, PlanRow, Storage
from app.worker import (
    PlanDocument,
    compute_plans,
    documents_in_process,
    init_process,
    plan_documents,
    warm_process,
)
from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import (
    JOINT_ANGLES_FILE,
    OBJECT_POSES_FILE,
    TASK_FILE,
    Demonstration,
    JointRecording,
    container_to_json,
    format_joint_angles,
    load_demonstration_texts,
)
from planner.errors import InvalidInputError, PlannerError
from planner.export import export_refusal, recording_from_timing, report_from_dict
from planner.presets import Preset, load_presets
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M, BaxterLeftArm
from planner.se3 import yaw_of
from planner.timing import DEFAULT_SPEED_FRACTION, time_parametrize
from planner.transfer import (
    Method,
    Plan,
    PreparedDemonstration,
    TaskInstance,
    prepare_demonstration,
)

__all__ = [
    "BUILTIN_DEMONSTRATIONS_DIR",
    "DEFAULT_OPTIONS",
    "MAX_NAME_LENGTH",
    "PASSIVE_WORKSPACE_X_M",
    "PASSIVE_WORKSPACE_Y_M",
    "Conflict",
    "DemonstrationRecord",
    "NotFound",
    "OffTableError",
    "Overloaded",
    "PlanRecord",
    "PlanTimeout",
    "PlanningService",
    "ServiceError",
    "app_version",
    "check_passive_on_table",
]

log = logging.getLogger(__name__)

BUILTIN_DEMONSTRATIONS_DIR = DEMONSTRATIONS_DIR

# Where the passive may stand (REFERENCE §3), in Baxter's base frame [m].
# A passive base this far above or below the table surface is not standing on it [m].
TABLE_Z_TOLERANCE_M = 0.01
DEFAULT_OPTIONS = PlanningOptions()
MAX_NAME_LENGTH = 200
# Speed of the exported playback, as a fraction of the joint velocity and acceleration limits.
CSV_SPEED_FRACTION = DEFAULT_SPEED_FRACTION


# ------------------------------------------------------------------------------- errors


class OffTableError(InvalidInputError):
    """The passive container does not stand on the table inside the workspace."""


def app_version() -> str:
    try:
        return importlib.metadata.version("motion-transfer")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


def check_passive_on_table(T_world_passive: np.ndarray) -> None:
    """Raise :class:`OffTableError` unless the passive's base stands on the table in reach.

    The base origin must lie in :data:`PASSIVE_WORKSPACE_X_M` × :data:`PASSIVE_WORKSPACE_Y_M`
    and within :data:`TABLE_Z_TOLERANCE_M` of the table surface (z = ``TABLE_Z_M``).
    """
    T = np.asarray(T_world_passive, dtype=float)
    x, y, z = (float(v) for v in T[:3, 3])
    (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise OffTableError(
            f"passive pose (x, y) = ({x:.3f}, {y:.3f}) m is off the table workspace: "
            f"x must be in [{x0}, {x1}] m and y in [{y0}, {y1}] m"
        )
    if abs(z - TABLE_Z_M) > TABLE_Z_TOLERANCE_M:
        raise OffTableError(f"passive base z = {z:.3f} m is not on the table (z = {TABLE_Z_M} m)")


# ------------------------------------------------------------------------------- records


@dataclass(frozen=True)
class DemonstrationRecord:
    """A stored demonstration.

    Attributes:
        id: Database id.
        name: Unique name.
        created_at: ISO 8601 UTC time it was stored.
        builtin: Shipped with the program (cannot be deleted).
        demonstration: The parsed demonstration.
        plan_count: Plans stored for it.
    """

    id: int
    name: str
    created_at: str
    builtin: bool
    demonstration: Demonstration
    plan_count: int = 0


@dataclass(frozen=True)
class PlanRecord:
    """A stored plan.

    Attributes:
        id: Database id.
        demonstration_id: The demonstration it was transferred from.
        method: ``"cframe"`` or ``"baseline"``.
        created_at: ISO 8601 UTC time it was stored.
        request: The request that produced it (API request body layout).
        report: ``plan_to_dict(plan)["report"]``.
        document: The whole :func:`planner.export.plan_to_dict` document (with ``"path"``
            unless asked without); ``None`` in :meth:`PlanningService.list_plans`.
        plan: The in-memory :class:`~planner.transfer.Plan`, set by the blocking
            :meth:`PlanningService.plan` and :meth:`PlanningService.compare` only (``None``
            from the pool and when read back from the database).
    """

    id: int
    demonstration_id: int
    method: str
    created_at: str
    request: dict[str, Any]
    report: dict[str, Any]
    document: dict[str, Any] | None = None
    plan: Plan | None = field(default=None, compare=False, repr=False)

    @property
    def path_q(self) -> np.ndarray | None:
        """Joint path (M, 7) [rad] from the plan or the document, if present."""
        if self.plan is not None:
            return np.asarray(self.plan.q)
        if self.document is not None and "path" in self.document:
            return np.asarray(self.document["path"]["q"], dtype=float).reshape(-1, 7)
        return None


# ------------------------------------------------------------------------------- service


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
        self.settings = settings or Settings()
        self._owns_storage = storage is None
        self.storage = storage or Storage(self.settings.db_path)
        self.started_at = time.time()
        self._started_monotonic = time.monotonic()
        self._local = threading.local()
        self._lock = threading.Lock()
        self._demos: dict[int, DemonstrationRecord] = {}
        self._prepared: dict[int, PreparedDemonstration] = {}
        self._prepare_locks: dict[int, threading.Lock] = {}
        self._admitted = 0
        self._capacity = self.settings.workers + self.settings.queue_limit
        self._closed = False
        self._threads: list[threading.Thread] = []
        self._executor = self._new_executor()
        if builtin_dir is not None:
            self.ensure_builtin_demonstrations(builtin_dir)

    # ------------------------------------------------------------------ lifecycle

    def close(self) -> None:
        """Stop the pool (running plans finish, queued ones are dropped) and the storage."""
        if self._closed:
            return
        self._closed = True
        self._executor.shutdown(wait=True, cancel_futures=True)
        for thread in self._threads:  # they use the storage: finish before it closes
            thread.join()
        if self._owns_storage:
            self.storage.close()

    def _new_executor(self) -> concurrent.futures.Executor:
        workers = self.settings.workers
        if self.settings.executor == "process":
            # spawn, not fork: the server process has threads (event loop, SQLite, pools).
            return concurrent.futures.ProcessPoolExecutor(
                max_workers=workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=init_process,
                initargs=(str(self.storage.db_path),),
            )
        return concurrent.futures.ThreadPoolExecutor(
            max_workers=workers, thread_name_prefix="planner"
        )

    def warm_up(self) -> None:
        """Prepare the built-in demonstrations in the background (first plans are faster):
        in this process (for :meth:`prepared` and :meth:`plan`) and in the worker processes.
        """
        ids = [r.id for r in self.storage.list_demonstrations() if r.builtin]

        def work() -> None:
            for demo_id in ids:
                if self._closed:
                    return
                try:
                    self.prepared(demo_id)
                except Exception:  # a broken demonstration answers on use, not here
                    log.exception("preparing demonstration %s failed", demo_id)

        thread = threading.Thread(target=work, name="warm-up", daemon=True)
        self._threads.append(thread)
        thread.start()
        if self.settings.executor == "process":
            with contextlib.suppress(RuntimeError):  # already closed
                for _ in range(self.settings.workers):
                    self._executor.submit(warm_process, ids)

    def status(self) -> dict[str, Any]:
        """``{"uptime_s", "workers", "running", "queued", "capacity"}`` of the pool.

        ``running`` counts admitted requests up to the worker count, ``queued`` the rest.
        """
        with self._lock:
            admitted = self._admitted
        running = min(admitted, self.settings.workers)
        return {
            "uptime_s": time.monotonic() - self._started_monotonic,
            "workers": self.settings.workers,
            "running": running,
            "queued": admitted - running,
            "capacity": self._capacity,
        }

    def scene_url(self, plan_id: int) -> str:
        """Relative URL that opens the plan in the 3D scene (``GET /scene`` redirects)."""
        return f"/scene?plan={plan_id}"

    # ------------------------------------------------------------------ objects

    def list_objects(self) -> list[Preset]:
        """Container presets, by name."""
        return sorted(load_presets().values(), key=lambda p: p.name)

    # ------------------------------------------------------------------ demonstrations

    def ensure_builtin_demonstrations(self, folder: Path = BUILTIN_DEMONSTRATIONS_DIR) -> None:
        """Insert (or refresh) every demonstration folder under ``folder`` as built-in.

        The shipped files are authoritative: a built-in whose files changed is updated. A
        folder that does not parse is logged and skipped (a packaging bug must not stop the
        server); an uploaded demonstration holding the same name is left alone.
        """
        if not folder.is_dir():
            log.warning("no shipped demonstrations at %s", folder)
            return
        for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
            try:
                joints = (sub / JOINT_ANGLES_FILE).read_text(encoding="utf-8")
                poses = (sub / OBJECT_POSES_FILE).read_text(encoding="utf-8")
                task_path = sub / TASK_FILE
                task = task_path.read_text(encoding="utf-8") if task_path.exists() else None
                load_demonstration_texts(joints, poses, task, sub.name)
            except (OSError, UnicodeDecodeError, PlannerError) as exc:
                log.error("skipping shipped demonstration %s: %s", sub, exc)
                continue
            row = self.storage.find_demonstration(sub.name)
            if row is None:
                self.storage.insert_demonstration(sub.name, joints, poses, task, builtin=True)
            elif not row.builtin:
                log.warning("an uploaded demonstration is called %r; not shipping ours", sub.name)
            elif (row.joint_angles, row.object_poses, row.task_json) != (joints, poses, task):
                log.info("refreshing shipped demonstration %s", sub.name)
                self.storage.update_demonstration_texts(row.id, joints, poses, task)
                self._forget(row.id)

    def _record(self, row: DemonstrationRow) -> DemonstrationRecord:
        with self._lock:
            cached = self._demos.get(row.id)
        if cached is not None:
            return cached
        full = row if row.joint_angles is not None else self.storage.get_demonstration(row.id)
        if full is None:
            raise NotFound(f"demonstration {row.id} not found")
        assert full.joint_angles is not None and full.object_poses is not None
        demo = load_demonstration_texts(
            full.joint_angles, full.object_poses, full.task_json, full.name
        )
        record = DemonstrationRecord(full.id, full.name, full.created_at, full.builtin, demo)
        with self._lock:
            self._demos[row.id] = record
        return record

    def _forget(self, demo_id: int) -> None:
        with self._lock:
            self._demos.pop(demo_id, None)
            self._prepared.pop(demo_id, None)

    def list_demonstrations(self) -> list[DemonstrationRecord]:
        """Every demonstration, built-in ones first, then uploads in upload order."""
        rows = self.storage.list_demonstrations()
        records = [self._record(r) for r in rows]
        return sorted(records, key=lambda r: (not r.builtin, r.id))

    def get_demonstration(self, demo_id: int) -> DemonstrationRecord:
        """The demonstration with its plan count.

        Raises:
            NotFound: No such id.
        """
        row = self.storage.get_demonstration(demo_id, texts=False)
        if row is None:
            raise NotFound(f"demonstration {demo_id} not found")
        record = self._record(row)
        return DemonstrationRecord(
            record.id,
            record.name,
            record.created_at,
            record.builtin,
            record.demonstration,
            plan_count=self.storage.count_plans(demo_id),
        )

    def prepared(self, demo_id: int) -> PreparedDemonstration:
        """Guiding poses, replay and C-frames of a demonstration (computed once, cached).

        Raises:
            NotFound: No such id.
        """
        with self._lock:
            cached = self._prepared.get(demo_id)
            lock = self._prepare_locks.setdefault(demo_id, threading.Lock())
        if cached is not None:
            return cached
        with lock:  # one thread prepares, the others wait for its result
            with self._lock:
                cached = self._prepared.get(demo_id)
            if cached is not None:
                return cached
            record = self.get_demonstration(demo_id)
            prepared = prepare_demonstration(record.demonstration, arm=self._arm())
            with self._lock:
                self._prepared[demo_id] = prepared
            return prepared

    def add_demonstration(
        self,
        joint_angles_text: str,
        object_poses_text: str,
        task_json_text: str | None,
        name: str,
    ) -> DemonstrationRecord:
        """Parse, prepare and store an uploaded demonstration.

        Args:
            joint_angles_text: Content of ``joint_angles.csv`` (recorder layout).
            object_poses_text: Content of ``object_poses.csv`` (4×4 pose).
            task_json_text: Content of ``task.json``, or ``None`` for the default task.
            name: Unique name of the new demonstration.

        Raises:
            DemonstrationFormatError: A file is malformed (message names file and line).
            InvalidInputError: Bad name, or the demonstration cannot be prepared.
            Conflict: The name is taken.
        """
        name = name.strip() if isinstance(name, str) else ""
        if not name or len(name) > MAX_NAME_LENGTH:
            raise InvalidInputError(
                f"demonstration name must be 1–{MAX_NAME_LENGTH} characters, got {len(name)}"
            )
        if self.storage.find_demonstration(name, texts=False) is not None:
            raise Conflict(f"a demonstration called {name!r} already exists")
        demo = load_demonstration_texts(joint_angles_text, object_poses_text, task_json_text, name)
        prepared = prepare_demonstration(demo, arm=self._arm())
        row = self.storage.insert_demonstration(
            name, joint_angles_text, object_poses_text, task_json_text
        )
        record = DemonstrationRecord(row.id, row.name, row.created_at, False, demo)
        with self._lock:
            self._demos[row.id] = record
            self._prepared[row.id] = prepared
        return record

    def delete_demonstration(self, demo_id: int, cascade: bool = False) -> int:
        """Delete an uploaded demonstration; returns how many plans went with it.

        Raises:
            NotFound: No such id.
            Conflict: It is built-in, or it has plans and ``cascade`` is false.
        """
        row = self.storage.get_demonstration(demo_id, texts=False)
        if row is None:
            raise NotFound(f"demonstration {demo_id} not found")
        if row.builtin:
            raise Conflict(
                f"demonstration {demo_id} ({row.name!r}) is built in and cannot be deleted"
            )
        plans = self.storage.count_plans(demo_id)
        if plans and not cascade:
            raise Conflict(
                f"demonstration {demo_id} has {plans} plan(s); delete them first or "
                "pass cascade=true to delete them with it"
            )
        if not self.storage.delete_demonstration(demo_id, cascade=cascade):
            raise NotFound(f"demonstration {demo_id} not found")
        self._forget(demo_id)
        return plans

    # ------------------------------------------------------------------ planning

    def _arm(self) -> BaxterLeftArm:
        arm: BaxterLeftArm | None = getattr(self._local, "arm", None)
        if arm is None:
            arm = BaxterLeftArm()
            self._local.arm = arm
        return arm

    @staticmethod
    def _check_request(instance: TaskInstance, options: PlanningOptions) -> None:
        tilt = options.tilt_threshold_deg
        if not isinstance(tilt, int | float) or not (math.isfinite(tilt) and 0.0 < tilt < 180.0):
            raise InvalidInputError(
                f"tilt threshold must be a number of degrees in (0, 180), got {tilt!r}"
            )
        check_passive_on_table(np.asarray(instance.T_world_passive))

    def _compute(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions,
    ) -> list[Plan]:
        """Plan in the calling thread (with its own arm model); the request is checked."""
        return compute_plans(self.prepared(demo_id), instance, methods, options, self._arm())

    def _store(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions,
        documents: list[PlanDocument],
        request: Mapping[str, Any] | None,
        plans: list[Plan] | None = None,
    ) -> list[PlanRecord]:
        """Store plan documents in one transaction; records keep ``plans`` if given."""
        base = (
            dict(request)
            if request is not None
            else _request_from_instance(demo_id, instance, options)
        )
        rows: list[tuple[str, str, str, str]] = []
        requests: list[dict[str, Any]] = []
        for doc in documents:
            req = {**base, "method": doc.method}
            requests.append(req)
            rows.append((doc.method, json.dumps(req), doc.report_json, doc.result_json))
        stored = self.storage.insert_plans(demo_id, rows)  # NotFound if deleted meanwhile
        in_memory: list[Plan | None] = list(plans) if plans is not None else [None] * len(rows)
        return [
            PlanRecord(
                row.id,
                demo_id,
                row.method,
                row.created_at,
                req,
                json.loads(doc.report_json),
                json.loads(doc.result_json),
                plan,
            )
            for row, req, doc, plan in zip(stored, requests, documents, in_memory, strict=True)
        ]

    def _compute_documents(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions,
    ) -> list[PlanDocument]:
        return plan_documents(self._compute(demo_id, instance, methods, options))

    def plan(
        self,
        demo_id: int,
        instance: TaskInstance,
        method: Method | str = Method.CFRAME,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
    ) -> PlanRecord:
        """Transfer, plan, check and store one plan (blocking, thread-safe).

        Args:
            demo_id: Demonstration to transfer from.
            instance: The new task (containers, passive pose, optional start joints).
            method: ``"cframe"`` or ``"baseline"``.
            options: Tilt threshold of the pouring check, re-routing on or off.
            request: The API request to store with it; by default one is derived from
                ``instance`` (containers as a, b, n, h).

        Returns:
            The stored record, with :attr:`PlanRecord.plan` set. A kinematic failure is a
            normal result (``record.report["reached_goal"]`` false, with the reason).

        Raises:
            NotFound: Unknown demonstration.
            InvalidInputError: Unknown method, passive off the table, bad threshold or start.
        """
        return self._run_here(demo_id, instance, (Method.parse(method),), options, request)[0]

    def compare(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
    ) -> dict[str, PlanRecord]:
        """Plan one instance with both methods; ``{"cframe": ..., "baseline": ...}``.

        Blocking and thread-safe like :meth:`plan`; both plans are stored together.
        """
        methods = (Method.CFRAME, Method.BASELINE)
        records = self._run_here(demo_id, instance, methods, options, request)
        return {r.method: r for r in records}

    def _run_here(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions,
        request: Mapping[str, Any] | None,
    ) -> list[PlanRecord]:
        """Plan in the calling thread, then store; the blocking twin of :meth:`_run_pooled`."""
        self._check_request(instance, options)
        plans = self._compute(demo_id, instance, methods, options)
        return self._store(demo_id, instance, options, plan_documents(plans), request, plans)

    def _admit(self) -> None:
        with self._lock:
            if self._closed:
                raise Overloaded("the server is shutting down", self.settings.retry_after_s)
            if self._admitted >= self._capacity:
                raise Overloaded(
                    f"all {self.settings.workers} planning workers are busy and "
                    f"{self.settings.queue_limit} request(s) are waiting; retry later",
                    self.settings.retry_after_s,
                )
            self._admitted += 1

    def _release(self, _: object = None) -> None:
        with self._lock:
            self._admitted -= 1

    def _submit(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions,
    ) -> concurrent.futures.Future[list[PlanDocument]]:
        # The JSON documents are made by the worker: encoding a path is the costliest part of
        # a plan outside the planner, and in a process it does not take the server's GIL.
        if self.settings.executor == "process":
            return self._executor.submit(documents_in_process, demo_id, instance, methods, options)
        return self._executor.submit(self._compute_documents, demo_id, instance, methods, options)

    def _replace_broken_pool(self, broken: concurrent.futures.Executor) -> None:
        log.error("a planning worker process died; starting a new pool")
        with self._lock:
            if self._executor is not broken or self._closed:
                return
            self._executor = self._new_executor()
        broken.shutdown(wait=False, cancel_futures=True)

    async def _run_pooled(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions,
        request: Mapping[str, Any] | None,
    ) -> list[PlanRecord]:
        """Admit, plan in the pool within the time limit, then store (in a thread).

        The result is stored only when it arrived in time, so a timed-out request leaves
        nothing behind; its worker finishes in the background and frees its slot then.
        """
        self._check_request(instance, options)
        if self.storage.get_demonstration(demo_id, texts=False) is None:
            raise NotFound(f"demonstration {demo_id} not found")
        self._admit()
        executor = self._executor
        try:
            future = self._submit(demo_id, instance, methods, options)
        except (RuntimeError, concurrent.futures.BrokenExecutor):  # shut down or broken
            self._release()
            if isinstance(executor, concurrent.futures.ProcessPoolExecutor):
                self._replace_broken_pool(executor)
            raise Overloaded(
                "the planning pool is restarting; retry", self.settings.retry_after_s
            ) from None
        future.add_done_callback(self._release)
        waiter = asyncio.wrap_future(future)
        # Collect the outcome even if nobody awaits it any more (after a timeout).
        waiter.add_done_callback(lambda f: f.cancelled() or f.exception())
        try:
            documents = await asyncio.wait_for(
                asyncio.shield(waiter), timeout=self.settings.plan_timeout_s
            )
        except TimeoutError:
            raise PlanTimeout(
                f"planning took longer than {self.settings.plan_timeout_s:g} s; nothing was stored",
                self.settings.retry_after_s,
            ) from None
        except concurrent.futures.BrokenExecutor:
            self._replace_broken_pool(executor)
            raise Overloaded(
                "a planning worker stopped unexpectedly; retry", self.settings.retry_after_s
            ) from None
        return await asyncio.to_thread(self._store, demo_id, instance, options, documents, request)

    async def plan_async(
        self,
        demo_id: int,
        instance: TaskInstance,
        method: Method | str = Method.CFRAME,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
    ) -> PlanRecord:
        """:meth:`plan` in the bounded worker pool, for event-loop callers.

        Raises:
            Overloaded: The pool and its queue are full (try again in ``retry_after_s``).
            PlanTimeout: Not done within ``settings.plan_timeout_s`` (nothing stored).
            NotFound, InvalidInputError: As :meth:`plan`.
        """
        methods = (Method.parse(method),)
        return (await self._run_pooled(demo_id, instance, methods, options, request))[0]

    async def compare_async(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
    ) -> dict[str, PlanRecord]:
        """:meth:`compare` in the bounded worker pool (one slot for both plans)."""
        methods = (Method.CFRAME, Method.BASELINE)
        records = await self._run_pooled(demo_id, instance, methods, options, request)
        return {r.method: r for r in records}

    # ------------------------------------------------------------------ stored plans

    @staticmethod
    def _plan_record(row: PlanRow, include_path: bool = True) -> PlanRecord:
        doc: dict[str, Any] | None = None
        if row.result_json is not None:
            doc = json.loads(row.result_json)
            if not include_path:
                doc.pop("path", None)
        return PlanRecord(
            row.id,
            row.demonstration_id,
            row.method,
            row.created_at,
            json.loads(row.request_json),
            json.loads(row.report_json),
            doc,
        )

    def get_plan(self, plan_id: int, include_path: bool = True) -> PlanRecord:
        """A stored plan with its document (joint path ``document["path"]["q"]`` included
        unless ``include_path`` is false), enough for the scene to replay it.

        Raises:
            NotFound: No such id.
        """
        row = self.storage.get_plan(plan_id)
        if row is None:
            raise NotFound(f"plan {plan_id} not found")
        return self._plan_record(row, include_path)

    def list_plans(
        self, demonstration_id: int | None = None, limit: int = 100, offset: int = 0
    ) -> list[PlanRecord]:
        """Stored plans, newest first, without documents (``document`` is ``None``)."""
        return [
            self._plan_record(r)
            for r in self.storage.list_plans(demonstration_id, limit=limit, offset=offset)
        ]

    def count_plans(self, demonstration_id: int | None = None) -> int:
        return self.storage.count_plans(demonstration_id)

    def delete_plan(self, plan_id: int) -> None:
        """Raises: NotFound: No such id."""
        if not self.storage.delete_plan(plan_id):
            raise NotFound(f"plan {plan_id} not found")

    def export_refusal(self, plan_id: int) -> str | None:
        """Why a stored plan may not be played on the robot (``None``: it may); see
        :func:`planner.export.export_refusal`.

        Raises:
            NotFound: No such plan.
        """
        return export_refusal(report_from_dict(self.get_plan(plan_id, include_path=False).report))

    def plan_csv(
        self, plan_id: int, force: bool = False, speed_fraction: float = CSV_SPEED_FRACTION
    ) -> str:
        """The plan as a Baxter playback CSV (recorder layout, 100 Hz).

        The left arm follows the planned path within ``speed_fraction`` (default
        :data:`CSV_SPEED_FRACTION`, the clock of the stored document's ``path.time_s``) of the
        velocity and acceleration limits (:mod:`planner.timing`); the right arm and both
        grippers hold the demonstration's first recorded row.

        Raises:
            NotFound: No such plan.
            Conflict: The plan did not pass its checks (the reason) and ``force`` is false.
            InvalidInputError: ``speed_fraction`` not in (0, 1].
        """
        record = self.get_plan(plan_id)
        if not force:
            refusal = export_refusal(report_from_dict(record.report))
            if refusal is not None:
                raise Conflict(
                    f"plan {plan_id} is not exportable to the robot: {refusal} "
                    "(?force=true exports it anyway)"
                )
        q = record.path_q
        if q is None:  # stored documents always carry the path
            raise NotFound(f"plan {plan_id} has no joint path")
        template = self._record_by_id(record.demonstration_id).demonstration.recording
        return format_joint_angles(_recording_from_path(q, template, speed_fraction))

    def _record_by_id(self, demo_id: int) -> DemonstrationRecord:
        row = self.storage.get_demonstration(demo_id, texts=False)
        if row is None:
            raise NotFound(f"demonstration {demo_id} not found")
        return self._record(row)


# ------------------------------------------------------------------------------- helpers


def _request_from_instance(
    demo_id: int, instance: TaskInstance, options: PlanningOptions
) -> dict[str, Any]:
    """An API-layout request describing a plan made without one (e.g. from the scene)."""
    T = np.asarray(instance.T_world_passive)
    req: dict[str, Any] = {
        "demonstration_id": demo_id,
        "primary": container_to_json(instance.primary),
        "passive": container_to_json(instance.passive),
        "passive_pose": {"x": float(T[0, 3]), "y": float(T[1, 3]), "yaw": yaw_of(T)},
        "options": options.to_json(),
    }
    if instance.q_start is not None:
        req["q_start"] = [float(v) for v in instance.q_start]
    return req


def _recording_from_path(
    q: np.ndarray, template: JointRecording, speed_fraction: float = CSV_SPEED_FRACTION
) -> JointRecording:
    """The stored joint path (M, 7) as the playback recording (see planner.export)."""
    return recording_from_timing(time_parametrize(q, speed_fraction), template)
