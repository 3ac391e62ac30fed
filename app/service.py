"""The planning service: the one layer the REST routes and the 3D scene both call.

It owns the storage, the demonstration caches (parsed demonstrations and their
:class:`~planner.transfer.PreparedDemonstration`), and a bounded :class:`~app.pool.WorkerPool`
(``self.pool``) of ``settings.workers`` worker processes (``settings.executor = "process"``,
the default: planning never holds this process's GIL and runs at a lower CPU priority, see
:mod:`app.worker`) or threads (``"thread"``, tests).

Ways to plan (one computation, :func:`app.worker.compute_plans`):

* :meth:`PlanningService.plan_async` / :meth:`PlanningService.compare_async`: in the pool,
  for event-loop callers (the REST API). At most ``workers + queue_limit`` requests are
  admitted at a time; one more raises :class:`Overloaded` at once (503 with ``Retry-After``).
  A request not done within ``settings.plan_timeout_s`` raises :class:`PlanTimeout` and its
  worker is killed and replaced; one whose worker passes ``settings.worker_memory_limit_mb``
  raises :class:`ResourceLimitExceeded`. Nothing is stored then.
* :meth:`PlanningService.plan_pooled` / :meth:`PlanningService.compare_pooled`: the same pool,
  blocking, for threads such as the scene's callbacks; not stored by default
  (``store=False``, ``source="scene"``): :meth:`PlanningService.save_plan` stores the record
  later (the scene's Save button).
* :meth:`PlanningService.submit_plans`: the raw pool submission, a
  :class:`concurrent.futures.Future` of the plan documents, nothing stored (many plans at once,
  e.g. a feasibility map; each counts against the same admission).
* :meth:`PlanningService.plan` / :meth:`PlanningService.compare`: in the calling thread,
  outside the pool's bounds (the command line, tests); they keep the in-memory ``Plan``.

Every plan method takes ``store`` and ``source`` (``"api"`` or ``"scene"``, stored with the
plan). Uploads are parsed and prepared in the pool too
(:meth:`PlanningService.add_demonstration_async`), under the same admission, deadline and
memory ceiling; everything else is a short SQLite read or write (plain methods; the routes call
them from FastAPI's thread pool).

Errors: :class:`NotFound` (unknown id), :class:`Conflict` (name taken, built-in demonstration,
demonstration still has plans, plan already saved), :class:`Overloaded` / :class:`PlanTimeout`
(try again later), :class:`ResourceLimitExceeded`, and
:class:`~planner.errors.InvalidInputError` from the planner or from the checks here (a
passive off the table, a bad name). A plan that fails kinematically is *not* an error: it is
returned with ``report["reached_goal"] == False`` and the reason.

Deleting a demonstration that still has plans raises :class:`Conflict` unless
``cascade=True``, which deletes its plans with it; built-in demonstrations cannot be deleted.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import dataclasses
import importlib.metadata
import json
import logging
import math
import threading
import time
import unicodedata
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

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
from app.settings import Settings
from app.storage import DemonstrationRow, PlanRow, Storage
from app.worker import (
    PlanDocument,
    compute_plans,
    documents_in_process,
    init_process,
    plan_documents,
    prepare_upload,
    prepare_upload_in_process,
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
    "PLAN_SOURCES",
    "Conflict",
    "DemonstrationRecord",
    "NotFound",
    "OffTableError",
    "Overloaded",
    "PlanRecord",
    "PlanTimeout",
    "PlanningService",
    "ResourceLimitExceeded",
    "ServiceError",
    "app_version",
    "check_name",
    "check_passive_on_table",
]

log = logging.getLogger(__name__)

BUILTIN_DEMONSTRATIONS_DIR = DEMONSTRATIONS_DIR

# Where the passive may stand (REFERENCE §3), in Baxter's base frame [m].
# A passive base this far above or below the table surface is not standing on it [m].
TABLE_Z_TOLERANCE_M = 0.01
DEFAULT_OPTIONS = PlanningOptions()
MAX_NAME_LENGTH = 200
# Where a stored plan came from: the REST API, or the 3D scene's Save button.
PLAN_SOURCES = ("api", "scene")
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


def check_name(name: object, field_name: str = "name") -> str:
    """A name stripped of surrounding spaces: 1–:data:`MAX_NAME_LENGTH` printable characters.

    Raises:
        InvalidInputError: Empty, too long, or with control, format or unassigned characters
            (NUL, escape sequences, bidirectional overrides); the message names the field.
    """
    text = name.strip() if isinstance(name, str) else ""
    if not text or len(text) > MAX_NAME_LENGTH:
        raise InvalidInputError(
            f"{field_name}: must be 1–{MAX_NAME_LENGTH} characters, got {len(text)}"
        )
    for ch in text:
        if unicodedata.category(ch) in _UNPRINTABLE:
            raise InvalidInputError(
                f"{field_name}: may not contain control or invisible characters "
                f"(found U+{ord(ch):04X})"
            )
    return text


_UNPRINTABLE = frozenset({"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"})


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
    """A plan, stored or not yet (``store=False``: ``id`` and ``created_at`` are ``None``).

    Attributes:
        id: Database id (``None`` until stored, see :meth:`PlanningService.save_plan`).
        demonstration_id: The demonstration it was transferred from.
        method: ``"cframe"`` or ``"baseline"``.
        created_at: ISO 8601 UTC time it was stored (``None`` until then).
        request: The request that produced it (API request body layout).
        report: ``plan_to_dict(plan)["report"]``.
        document: The whole :func:`planner.export.plan_to_dict` document (with ``"path"``
            unless asked without); ``None`` in :meth:`PlanningService.list_plans`.
        plan: The in-memory :class:`~planner.transfer.Plan`, set by the blocking
            :meth:`PlanningService.plan` and :meth:`PlanningService.compare` only (``None``
            from the pool and when read back from the database).
        source: Where it came from: ``"api"`` or ``"scene"``.
    """

    id: int | None
    demonstration_id: int
    method: str
    created_at: str | None
    request: dict[str, Any]
    report: dict[str, Any]
    document: dict[str, Any] | None = None
    plan: Plan | None = field(default=None, compare=False, repr=False)
    source: str = "api"

    @property
    def stored_id(self) -> int:
        """:attr:`id` of a stored record (raises ``ValueError`` for an unsaved one)."""
        if self.id is None:
            raise ValueError("the plan is not stored (save it first)")
        return self.id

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
        self._closed = False
        self._threads: list[threading.Thread] = []
        if builtin_dir is not None:
            self.ensure_builtin_demonstrations(builtin_dir)
        self.pool = self._new_pool()

    # ------------------------------------------------------------------ lifecycle

    def close(self) -> None:
        """Stop the pool (running plans finish, queued ones are dropped) and the storage."""
        if self._closed:
            return
        self._closed = True
        self.pool.close()
        for thread in self._threads:  # they use the storage: finish before it closes
            thread.join()
        if self._owns_storage:
            self.storage.close()

    def _new_pool(self) -> WorkerPool:
        s = self.settings
        # Every worker process (replacements too) prepares the built-in demonstrations first.
        builtin = tuple(r.id for r in self.storage.list_demonstrations() if r.builtin)
        return WorkerPool(
            s.workers,
            s.queue_limit,
            s.plan_timeout_s,
            s.retry_after_s,
            executor=s.executor,
            memory_limit_bytes=s.worker_memory_limit_mb * 2**20,
            initializer=init_process,
            initargs=(str(self.storage.db_path), builtin),
        )

    def warm_up(self) -> None:
        """Prepare the built-in demonstrations in this process in the background (for
        :meth:`prepared` and :meth:`plan`; worker processes prepare them when they start)."""
        ids = [r.id for r in self.storage.list_demonstrations() if r.builtin]

        def work() -> None:
            from planner.resolved_rate import warm_up

            warm_up()  # the compiled kernels, for plans run in this process (the scene's)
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
        name = self._check_new_name(name)
        demo, prepared = prepare_upload(
            joint_angles_text, object_poses_text, task_json_text, name, self._arm()
        )
        return self._insert_demonstration(
            joint_angles_text, object_poses_text, task_json_text, demo, prepared
        )

    async def add_demonstration_async(
        self,
        joint_angles_text: str,
        object_poses_text: str,
        task_json_text: str | None,
        name: str,
    ) -> DemonstrationRecord:
        """:meth:`add_demonstration` with the parsing and preparation in the bounded pool,
        for event-loop callers: the same admission (503 when full), deadline and memory
        ceiling as plans. Nothing is stored unless the preparation succeeded.

        Raises:
            As :meth:`add_demonstration`, and Overloaded, PlanTimeout, ResourceLimitExceeded.
        """
        name = await asyncio.to_thread(self._check_new_name, name)
        texts = (joint_angles_text, object_poses_text, task_json_text, name)
        if self.settings.executor == "process":
            future = self.pool.submit(prepare_upload_in_process, *texts)
        else:
            future = self.pool.submit(lambda: prepare_upload(*texts, self._arm()))
        demo, prepared = await asyncio.wrap_future(future)
        return await asyncio.to_thread(
            self._insert_demonstration,
            joint_angles_text,
            object_poses_text,
            task_json_text,
            demo,
            prepared,
        )

    def _check_new_name(self, name: str) -> str:
        name = check_name(name, "name")
        if self.storage.find_demonstration(name, texts=False) is not None:
            raise Conflict(f"a demonstration called {name!r} already exists")
        return name

    def _insert_demonstration(
        self,
        joint_angles_text: str,
        object_poses_text: str,
        task_json_text: str | None,
        demo: Demonstration,
        prepared: PreparedDemonstration,
    ) -> DemonstrationRecord:
        row = self.storage.insert_demonstration(  # Conflict if the name was taken meanwhile
            demo.name, joint_angles_text, object_poses_text, task_json_text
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
    #
    # Three ways to plan, one computation (app.worker.compute_plans):
    #
    # * plan / compare: blocking, in the calling thread (the CLI, tests; Plan objects kept);
    # * plan_pooled / compare_pooled: blocking, in the bounded pool (threads such as the
    #   scene's callbacks: Overloaded when full, PlanTimeout at the deadline);
    # * plan_async / compare_async: the pool from an event loop (the REST API).
    #
    # Each stores its result unless store=False; an unsaved record (id None) can be stored
    # later with save_plan. submit_plans is the raw pool submission (nothing stored).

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

    @staticmethod
    def _check_source(source: str) -> None:
        if source not in PLAN_SOURCES:
            raise InvalidInputError(
                f"plan source must be one of {', '.join(PLAN_SOURCES)}, got {source!r}"
            )

    def _compute(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions,
    ) -> list[Plan]:
        """Plan in the calling thread (with its own arm model); the request is checked."""
        return compute_plans(self.prepared(demo_id), instance, methods, options, self._arm())

    def _records(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions,
        documents: list[PlanDocument],
        request: Mapping[str, Any] | None,
        plans: list[Plan] | None,
        *,
        store: bool,
        source: str,
    ) -> list[PlanRecord]:
        """Records of plan documents: stored in one transaction if ``store``, else unsaved
        (``id`` and ``created_at`` ``None``); records keep ``plans`` if given."""
        base = (
            dict(request)
            if request is not None
            else _request_from_instance(demo_id, instance, options)
        )
        requests = [{**base, "method": doc.method} for doc in documents]
        in_memory: list[Plan | None] = list(plans) if plans is not None else [None] * len(documents)
        ids: list[int | None] = [None] * len(documents)
        times: list[str | None] = [None] * len(documents)
        if store:
            rows = [
                (doc.method, json.dumps(req), doc.report_json, doc.result_json)
                for doc, req in zip(documents, requests, strict=True)
            ]
            stored = self.storage.insert_plans(demo_id, rows, source)  # NotFound if deleted
            ids, times = [r.id for r in stored], [r.created_at for r in stored]
        return [
            PlanRecord(
                plan_id,
                demo_id,
                doc.method,
                created_at,
                req,
                json.loads(doc.report_json),
                json.loads(doc.result_json),
                plan,
                source=source,
            )
            for plan_id, created_at, req, doc, plan in zip(
                ids, times, requests, documents, in_memory, strict=True
            )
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
        *,
        store: bool = True,
        source: str = "api",
    ) -> PlanRecord:
        """Transfer, plan, check and (unless ``store`` is false) store one plan, in the
        calling thread (blocking, thread-safe, outside the pool's bounds).

        Args:
            demo_id: Demonstration to transfer from.
            instance: The new task (containers, passive pose, optional start joints).
            method: ``"cframe"`` or ``"baseline"``.
            options: Tilt threshold of the pouring check, re-routing on or off.
            request: The API request to store with it; by default one is derived from
                ``instance`` (containers as a, b, n, h).
            store: Store it now; otherwise the record has ``id`` ``None`` and
                :meth:`save_plan` stores it later.
            source: Where it came from, ``"api"`` or ``"scene"`` (stored with it).

        Returns:
            The record, with :attr:`PlanRecord.plan` set. A kinematic failure is a normal
            result (``record.report["reached_goal"]`` false, with the reason).

        Raises:
            NotFound: Unknown demonstration.
            InvalidInputError: Unknown method, passive off the table, bad threshold or start.
        """
        methods = (Method.parse(method),)
        return self._run_here(demo_id, instance, methods, options, request, store, source)[0]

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
        """Plan one instance with both methods; ``{"cframe": ..., "baseline": ...}``.

        Blocking and thread-safe like :meth:`plan`; both plans are stored together.
        """
        methods = (Method.CFRAME, Method.BASELINE)
        records = self._run_here(demo_id, instance, methods, options, request, store, source)
        return {r.method: r for r in records}

    def _run_here(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions,
        request: Mapping[str, Any] | None,
        store: bool,
        source: str,
    ) -> list[PlanRecord]:
        """Plan in the calling thread, then store; the blocking twin of :meth:`_run_pooled`."""
        self._check_request(instance, options)
        self._check_source(source)
        plans = self._compute(demo_id, instance, methods, options)
        documents = plan_documents(plans)
        return self._records(
            demo_id, instance, options, documents, request, plans, store=store, source=source
        )

    def submit_plans(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions = DEFAULT_OPTIONS,
    ) -> concurrent.futures.Future[list[PlanDocument]]:
        """Submit plans to the pool; nothing is stored. The raw interface for many plans
        (e.g. a feasibility map): call it from any thread, collect ``future.result()``.

        The future's result is one :class:`~app.worker.PlanDocument` per method (the report
        and the whole document as JSON text). It fails with :class:`PlanTimeout` after
        ``settings.plan_timeout_s``, :class:`NotFound` or an ``InvalidInputError`` as
        :meth:`plan` would raise; a crashed worker gives :class:`Overloaded`.

        Raises:
            NotFound: No such demonstration (checked first).
            Overloaded: At once when the pool and its queue are full (retry later).
            InvalidInputError: The instance or options are invalid (checked before).
        """
        if self.storage.get_demonstration(demo_id, texts=False) is None:
            raise NotFound(f"demonstration {demo_id} not found")  # before taking a slot
        self._check_request(instance, options)
        # The JSON documents are made by the worker: encoding a path is the costliest part of
        # a plan outside the planner, and in a process it does not take the server's GIL.
        if self.settings.executor == "process":
            return self.pool.submit(documents_in_process, demo_id, instance, methods, options)
        return self.pool.submit(self._compute_documents, demo_id, instance, methods, options)

    def store_documents(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions,
        documents: Sequence[PlanDocument],
        source: str = "scene",
    ) -> list[PlanRecord]:
        """Store plan documents from :meth:`submit_plans` (one transaction), as the API
        stores its own plans; the records with their ids.

        Raises:
            NotFound: The demonstration was deleted meanwhile.
            InvalidInputError: An unknown ``source``.
        """
        self._check_source(source)
        return self._records(
            demo_id, instance, options, list(documents), None, None, store=True, source=source
        )

    def save_plan(self, record: PlanRecord, source: str | None = None) -> PlanRecord:
        """Store an unsaved record (``store=False``) and return it with its id and time.

        Args:
            record: From :meth:`plan`, :meth:`plan_pooled` (or the ``compare`` twins) with
                ``store=False``; its document must carry the path.
            source: Overrides ``record.source``.

        Raises:
            Conflict: The record is already stored.
            NotFound: Its demonstration was deleted meanwhile.
        """
        if record.id is not None:
            raise Conflict(f"plan {record.id} is already stored")
        if record.document is None:
            raise InvalidInputError("an unsaved plan record needs its document to be saved")
        source = record.source if source is None else source
        self._check_source(source)
        row = (
            record.method,
            json.dumps(record.request),
            json.dumps(record.report, allow_nan=False),
            json.dumps(record.document, allow_nan=False),
        )
        (stored,) = self.storage.insert_plans(record.demonstration_id, [row], source)
        return dataclasses.replace(
            record, id=stored.id, created_at=stored.created_at, source=source
        )

    def plan_pooled(
        self,
        demo_id: int,
        instance: TaskInstance,
        method: Method | str = Method.CFRAME,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
        *,
        store: bool = False,
        source: str = "scene",
    ) -> PlanRecord:
        """:meth:`plan` in the bounded pool, blocking: for threads such as the 3D scene's
        callbacks. Not stored by default (the scene's Save button calls :meth:`save_plan`).

        Raises:
            Overloaded: The pool and its queue are full (at once).
            PlanTimeout: Not done within ``settings.plan_timeout_s``.
            ResourceLimitExceeded: The worker passed its memory ceiling.
            NotFound, InvalidInputError: As :meth:`plan`.
        """
        methods = (Method.parse(method),)
        self._check_source(source)
        documents = self.submit_plans(demo_id, instance, methods, options).result()
        return self._records(
            demo_id, instance, options, documents, request, None, store=store, source=source
        )[0]

    def compare_pooled(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
        *,
        store: bool = False,
        source: str = "scene",
    ) -> dict[str, PlanRecord]:
        """:meth:`compare` in the bounded pool, blocking (one slot for both plans)."""
        methods = (Method.CFRAME, Method.BASELINE)
        self._check_source(source)
        documents = self.submit_plans(demo_id, instance, methods, options).result()
        records = self._records(
            demo_id, instance, options, documents, request, None, store=store, source=source
        )
        return {r.method: r for r in records}

    async def _run_pooled(
        self,
        demo_id: int,
        instance: TaskInstance,
        methods: tuple[Method, ...],
        options: PlanningOptions,
        request: Mapping[str, Any] | None,
        store: bool,
        source: str,
    ) -> list[PlanRecord]:
        """Admit, plan in the pool within the time limit, then store (in a thread).

        The result is stored only when it arrived in time, so a timed-out request leaves
        nothing behind (a worker process past its deadline is killed and replaced).
        """
        self._check_source(source)
        future = self.submit_plans(demo_id, instance, methods, options)
        documents = await asyncio.wrap_future(future)
        return await asyncio.to_thread(
            self._records,
            demo_id,
            instance,
            options,
            documents,
            request,
            None,
            store=store,
            source=source,
        )

    async def plan_async(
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
        """:meth:`plan` in the bounded worker pool, for event-loop callers.

        Raises:
            Overloaded: The pool and its queue are full (try again in ``retry_after_s``).
            PlanTimeout: Not done within ``settings.plan_timeout_s`` (nothing stored).
            ResourceLimitExceeded: The worker passed its memory ceiling (nothing stored).
            NotFound, InvalidInputError: As :meth:`plan`.
        """
        methods = (Method.parse(method),)
        records = await self._run_pooled(
            demo_id, instance, methods, options, request, store, source
        )
        return records[0]

    async def compare_async(
        self,
        demo_id: int,
        instance: TaskInstance,
        options: PlanningOptions = DEFAULT_OPTIONS,
        request: Mapping[str, Any] | None = None,
        *,
        store: bool = True,
        source: str = "api",
    ) -> dict[str, PlanRecord]:
        """:meth:`compare` in the bounded worker pool (one slot for both plans)."""
        methods = (Method.CFRAME, Method.BASELINE)
        records = await self._run_pooled(
            demo_id, instance, methods, options, request, store, source
        )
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
            source=row.source,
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
            InvalidInputError: ``speed_fraction`` not in [0.01, 1].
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
