"""The demonstration catalogue: stored demonstrations, parsed and prepared once, and uploads.

The shipped demonstrations (:data:`BUILTIN_DEMONSTRATIONS_DIR`) are ensured at start and
cannot be deleted; an upload is parsed and prepared before it is stored (in the calling thread
by :meth:`Catalogue.add`, in the bounded pool by :meth:`Catalogue.add_async`). Parsed
demonstrations and their identities are cached by id (ids are never reused), the
``demonstration_cache`` most recently used only; their
:class:`~planner.transfer.PreparedDemonstration` too, the ``prepared_cache`` most recently used
only (each holds a replay and C-frames). A dropped entry is parsed (or identified, or
prepared) again from the stored texts when asked for. A listing needs neither the replay nor
the C-frames:
:meth:`Catalogue.listing` identifies each recording (task kind, tool) without preparing it,
and leaves out a demonstration deleted while the list is built.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import json
import logging
import threading
import unicodedata
from dataclasses import dataclass, replace
from pathlib import Path

from app.errors import Conflict, NotFound
from app.lru import LruCache
from app.pool import WorkerPool
from app.service.arm import thread_arm
from app.service.grades import Grades
from app.storage import DemonstrationRow, Storage
from app.worker import prepare_upload_graded, prepare_upload_graded_in_process
from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import (
    JOINT_ANGLES_FILE,
    OBJECT_POSES_FILE,
    TASK_FILE,
    Demonstration,
    load_demonstration_texts,
)
from planner.errors import DemonstrationFormatError, InvalidInputError, PlannerError
from planner.quality import RecordingQuality
from planner.tasks import TaskKind
from planner.transfer import (
    DemonstrationIdentity,
    PreparedDemonstration,
    identify_demonstration,
    prepare_demonstration,
)

__all__ = [
    "BUILTIN_DEMONSTRATIONS_DIR",
    "MAX_NAME_LENGTH",
    "Catalogue",
    "DemonstrationRecord",
    "Upload",
    "check_name",
    "declare_task",
    "ensure_builtin_demonstrations",
]

log = logging.getLogger(__name__)

BUILTIN_DEMONSTRATIONS_DIR = DEMONSTRATIONS_DIR
MAX_NAME_LENGTH = 200
_UNPRINTABLE = frozenset({"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"})


def check_name(name: object, field_name: str = "name") -> str:
    """A name in Unicode NFC stripped of surrounding spaces: 1–:data:`MAX_NAME_LENGTH`
    printable characters.

    Raises:
        InvalidInputError: Empty, too long, or with control, format or unassigned characters
            (NUL, escape sequences, bidirectional overrides); the message names the field.
    """
    # NFC: "é" typed as one code point or as e + combining accent is one name.
    text = unicodedata.normalize("NFC", name).strip() if isinstance(name, str) else ""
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


def declare_task(task_json_text: str | None, kind: TaskKind | str) -> str:
    """``task.json``'s text with its ``"task"`` set to ``kind`` (the way an upload declares
    the task kind without writing a ``task.json``).

    Raises:
        DemonstrationFormatError: The text is not a JSON object, or it declares another kind.
        InvalidInputError: An unknown kind.
    """
    kind = TaskKind.parse(kind)
    obj: object = {}
    if task_json_text is not None and task_json_text.strip():
        try:
            obj = json.loads(task_json_text.removeprefix("\ufeff"))
        except json.JSONDecodeError as exc:
            msg = f"not valid JSON: {exc.msg}"
            raise DemonstrationFormatError(TASK_FILE, msg, exc.lineno) from None
    if not isinstance(obj, dict):
        raise DemonstrationFormatError(TASK_FILE, "must be a JSON object")
    if obj.get("task") not in (None, kind.value):
        raise DemonstrationFormatError(
            TASK_FILE, f"declares task {obj['task']!r}, but the upload declares {kind.value!r}"
        )
    return json.dumps({**obj, "task": kind.value})


@dataclass(frozen=True)
class Upload:
    """An uploaded demonstration as it came.

    Attributes:
        joint_angles: Content of ``joint_angles.csv`` (recorder layout).
        object_poses: Content of ``object_poses.csv`` (4×4 pose).
        task_json: Content of ``task.json``, or ``None`` for the default task.
        name: Unique name of the new demonstration.
    """

    joint_angles: str
    object_poses: str
    task_json: str | None
    name: str

    @property
    def texts(self) -> tuple[str, str, str | None, str]:
        """The arguments of :func:`app.worker.prepare_upload_graded` before its arm."""
        return (self.joint_angles, self.object_poses, self.task_json, self.name)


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


def ensure_builtin_demonstrations(storage: Storage, folder: Path) -> list[int]:
    """Insert (or refresh) every demonstration folder under ``folder`` as built-in; the ids
    of the refreshed ones (their caches are stale).

    The shipped files are authoritative: a built-in whose files changed is updated. A folder
    that does not parse is logged and skipped (a packaging bug must not stop the server); an
    uploaded demonstration holding the same name is left alone.
    """
    if not folder.is_dir():
        log.warning("no shipped demonstrations at %s", folder)
        return []
    refreshed = []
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
        row = storage.find_demonstration(sub.name)
        if row is None:
            storage.insert_demonstration(sub.name, joints, poses, task, builtin=True)
        elif not row.builtin:
            log.warning("an uploaded demonstration is called %r; not shipping ours", sub.name)
        elif (row.joint_angles, row.object_poses, row.task_json) != (joints, poses, task):
            log.info("refreshing shipped demonstration %s", sub.name)
            storage.update_demonstration_texts(row.id, joints, poses, task)
            refreshed.append(row.id)
    return refreshed


class Catalogue:
    """Demonstrations: list, get, add, delete, and their preparation (cached).

    Args:
        storage: The open storage.
        pool: The bounded pool that prepares uploads in :meth:`add_async`.
        executor: The pool's kind, ``"process"`` or ``"thread"``.
        prepared_cache: Prepared demonstrations kept (least recently used dropped).
        demonstration_cache: Parsed demonstrations kept, and as many identities (least
            recently used dropped).
    """

    def __init__(
        self,
        storage: Storage,
        pool: WorkerPool,
        executor: str,
        prepared_cache: int = 32,
        demonstration_cache: int = 256,
    ) -> None:
        self.storage = storage
        self._pool = pool
        self._executor = executor
        self._lock = threading.Lock()
        self._demos: LruCache[int, DemonstrationRecord] = LruCache(demonstration_cache)
        # By (id, the kind a request declared, None: the demonstration's own).
        self._prepared: LruCache[tuple[int, TaskKind | None], PreparedDemonstration] = LruCache(
            prepared_cache
        )
        self._identities: LruCache[int, DemonstrationIdentity] = LruCache(demonstration_cache)
        self._prepare_locks: dict[tuple[int, TaskKind | None], threading.Lock] = {}
        self.grades = Grades(storage, pool, executor, self.prepared)

    # ------------------------------------------------------------------ read

    def require(self, demo_id: int) -> DemonstrationRow:
        """The stored row (without its texts).

        Raises:
            NotFound: No such id.
        """
        row = self.storage.get_demonstration(demo_id, texts=False)
        if row is None:
            raise NotFound(f"demonstration {demo_id} not found")
        return row

    def demonstrations(self) -> list[DemonstrationRecord]:
        """Every demonstration, built-in ones first, then uploads in upload order."""
        records = [self._record(r) for r in self.storage.list_demonstrations()]
        return sorted(records, key=lambda r: (not r.builtin, r.id))

    def listing(self) -> list[tuple[DemonstrationRecord, DemonstrationIdentity]]:
        """Every demonstration (in :meth:`demonstrations`' order) with its task kind and tool,
        without preparing any; one deleted while the list is built is left out."""
        listed = []
        for row in self.storage.list_demonstrations():
            try:
                record = self._record(row)
            except NotFound:  # deleted since the rows were read
                continue
            listed.append((record, self.identity(record)))
        return sorted(listed, key=lambda item: (not item[0].builtin, item[0].id))

    def identity(self, record: DemonstrationRecord) -> DemonstrationIdentity:
        """Task kind, recognition and tool of a demonstration: its preparation's if one is
        cached, else identified alone (milliseconds; cached)."""
        with self._lock:
            prepared = self._prepared.get((record.id, None))
            cached = self._identities.get(record.id)
        if prepared is not None:
            return DemonstrationIdentity(prepared.kind, prepared.recognition, prepared.tool)
        if cached is None:
            cached = identify_demonstration(record.demonstration, arm=thread_arm())
            with self._lock:
                self._identities.put(record.id, cached)
        return cached

    def get(self, demo_id: int) -> DemonstrationRecord:
        """The demonstration with its plan count.

        Raises:
            NotFound: No such id.
        """
        record = self._record(self.require(demo_id))
        return replace(record, plan_count=self.storage.count_plans(demo_id))

    def record(self, demo_id: int) -> DemonstrationRecord:
        """The demonstration without counting its plans.

        Raises:
            NotFound: No such id.
        """
        return self._record(self.require(demo_id))

    def prepared(self, demo_id: int, task: TaskKind | None = None) -> PreparedDemonstration:
        """Guiding poses, replay and C-frames of a demonstration (computed once, cached), as
        the task ``task`` when a request declares one (``None``: its own kind).

        Raises:
            NotFound: No such id.
        """
        key = (demo_id, task)
        with self._lock:
            cached = self._prepared.get(key)
            lock = self._prepare_locks.setdefault(key, threading.Lock())
        if cached is not None:
            return cached
        with lock:  # one thread prepares, the others wait for its result
            with self._lock:
                cached = self._prepared.get(key)
            if cached is not None:
                return cached
            demo = self.record(demo_id).demonstration
            prepared = prepare_demonstration(demo, arm=thread_arm(), task=task)
            with self._lock:
                self._prepared.put(key, prepared)
        with self._lock:
            self._prepare_locks.pop(key, None)  # the cache holds it now (or drops it later)
        return prepared

    def quality(self, demo_id: int) -> RecordingQuality | None:
        """The recording's quality grade, ``None`` while it is probed
        (:class:`~app.service.grades.Grades`)."""
        return self.grades.get(demo_id)

    def builtin_ids(self) -> tuple[int, ...]:
        return tuple(r.id for r in self.storage.list_demonstrations() if r.builtin)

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
            self._demos.put(row.id, record)
        return record

    def forget(self, demo_id: int) -> None:
        """Drop the cached parse, preparation and grade (the texts changed or it was
        deleted)."""
        self.grades.forget(demo_id)
        with self._lock:
            self._demos.discard(demo_id)
            self._identities.discard(demo_id)
            self._prepared.drop(lambda key: key[0] == demo_id)

    # ------------------------------------------------------------------ write

    def add(self, upload: Upload) -> DemonstrationRecord:
        """Parse, prepare and store an uploaded demonstration.

        Raises:
            DemonstrationFormatError: A file is malformed (message names file and line).
            InvalidInputError: Bad name, or the demonstration cannot be prepared.
            Conflict: The name is taken.
        """
        upload = replace(upload, name=self._check_new_name(upload.name))
        return self._insert(upload, *prepare_upload_graded(*upload.texts, thread_arm()))

    async def add_async(self, upload: Upload) -> DemonstrationRecord:
        """:meth:`add` with the parsing and preparation in the bounded pool, for event-loop
        callers: the same admission (503 when full), deadline and memory ceiling as plans.
        Nothing is stored unless the preparation succeeded. The recording's quality grade
        is probed in the same job (~0.1 s of CPU more) and stored with it.

        Raises:
            As :meth:`add`, and Overloaded, PlanTimeout, ResourceLimitExceeded.
        """
        upload = replace(upload, name=await asyncio.to_thread(self._check_new_name, upload.name))
        demo, prepared, quality = await asyncio.wrap_future(self._prepare_in_pool(upload))
        return await asyncio.to_thread(self._insert, upload, demo, prepared, quality)

    def add_admitted(self, upload: Upload) -> DemonstrationRecord:
        """:meth:`add_async` for a blocking caller (the scene's upload): the pool's admission,
        deadline and memory ceiling, the caller's thread waiting.

        Raises:
            As :meth:`add_async`.
        """
        upload = replace(upload, name=self._check_new_name(upload.name))
        demo, prepared, quality = self._prepare_in_pool(upload).result()
        return self._insert(upload, demo, prepared, quality)

    def _prepare_in_pool(
        self, upload: Upload
    ) -> concurrent.futures.Future[
        tuple[Demonstration, PreparedDemonstration, RecordingQuality | None]
    ]:
        """Parse, prepare and grade an upload in the pool (its admission and deadline)."""
        if self._executor == "process":
            return self._pool.submit(prepare_upload_graded_in_process, *upload.texts)
        return self._pool.submit(lambda: prepare_upload_graded(*upload.texts, thread_arm()))

    def _check_new_name(self, name: str) -> str:
        name = check_name(name, "name")
        if self.storage.find_demonstration(name, texts=False) is not None:
            raise Conflict(f"a demonstration called {name!r} already exists")
        return name

    def _insert(
        self,
        upload: Upload,
        demo: Demonstration,
        prepared: PreparedDemonstration,
        quality: RecordingQuality | None = None,
    ) -> DemonstrationRecord:
        row = self.storage.insert_demonstration(  # Conflict if the name was taken meanwhile
            demo.name, upload.joint_angles, upload.object_poses, upload.task_json
        )
        if quality is not None:
            self.grades.remember(row.id, quality)
        record = DemonstrationRecord(row.id, row.name, row.created_at, False, demo)
        with self._lock:
            self._demos.put(row.id, record)
            self._prepared.put((row.id, None), prepared)
        return record

    def delete(self, demo_id: int, cascade: bool = False) -> int:
        """Delete an uploaded demonstration; returns how many plans went with it.

        Raises:
            NotFound: No such id.
            Conflict: It is built-in, or it has plans and ``cascade`` is false.
        """
        row = self.require(demo_id)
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
        self.forget(demo_id)
        return plans
