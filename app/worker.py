"""Planning off the event loop: the computation shared by threads and worker processes.

:func:`compute_plans` is the one place a transfer is planned for the service. It runs either
in a thread of the server (the blocking :meth:`~app.service.PlanningService.plan`, or the
thread pool in tests) or in a worker process of :class:`~app.pool.WorkerPool`
(:func:`documents_in_process`; uploads: :func:`prepare_upload_graded_in_process`). Worker processes
keep the GIL away from the event loop and run at a lower CPU priority, so ``/api/health`` stays
quick however busy the planners are; each one owns its arm model and reads demonstrations from
the database itself (read only), caching their preparation.

Errors cross the process boundary as they are: every planner and service error pickles with
its attributes (see :mod:`planner.errors` and :mod:`app.errors`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import signal
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from app.errors import NotFound
from app.lru import LruCache
from app.options import PlanningOptions
from app.storage import read_demonstration_texts
from planner.demonstration import Demonstration, load_demonstration_texts
from planner.document import PlanDocument, plan_document
from planner.errors import PlannerError
from planner.library import DemonstrationLibrary, LibraryBudget, LibraryPlan, plan_from_library
from planner.library.document import library_plan_document
from planner.prepared_cache import prepare_cached
from planner.quality import RecordingQuality, recording_quality
from planner.robot import BaxterLeftArm
from planner.tasks import TaskKind
from planner.transfer import (
    Method,
    Plan,
    PreparedDemonstration,
    TaskInstance,
    plan_transfer,
    prepare_demonstration,
)

__all__ = [
    "PLANNER_NICENESS",
    "EncodedPlan",
    "compute_library_plans",
    "compute_plans",
    "documents_in_process",
    "grade_in_process",
    "grade_recording",
    "init_process",
    "library_documents",
    "library_documents_in_process",
    "plan_documents",
    "prepare_upload",
    "prepare_upload_graded",
    "prepare_upload_graded_in_process",
    "warm_process",
]

log = logging.getLogger(__name__)

# Worker processes yield the CPU to the server process (event loop, storage) [nice steps].
PLANNER_NICENESS = 10


def compute_plans(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    methods: tuple[Method, ...],
    options: PlanningOptions,
    arm: BaxterLeftArm,
) -> list[Plan]:
    """Plan ``instance`` with each method; ``arm`` must belong to the calling thread."""
    transfer = options.transfer_options()
    return [plan_transfer(prepared, instance, m, transfer, arm=arm) for m in methods]


def compute_library_plans(
    library: Sequence[tuple[int, PreparedDemonstration]],
    instance: TaskInstance,
    methods: tuple[Method, ...],
    options: PlanningOptions,
    budget: LibraryBudget | None,
    arm: BaxterLeftArm,
) -> tuple[dict[str, int], list[LibraryPlan]]:
    """Plan ``instance`` from the library of (id, prepared) with each method
    (:func:`~planner.library.plan_from_library`); the ids by recording name, and the plans.

    Raises:
        MixedTaskKindsError: The recordings do not all do the same task.
        NoLibraryPlanError: The planner refused every recording tried.
    """
    lib = DemonstrationLibrary.of(p for _, p in library)
    transfer = options.transfer_options()
    plans = [plan_from_library(lib, instance, m, transfer, budget, arm=arm) for m in methods]
    return {p.demo.name: demo_id for demo_id, p in library}, plans


@dataclass(frozen=True)
class EncodedPlan:
    """A plan as stored: its method, and JSON texts of the report and of the whole
    :class:`~planner.document.PlanDocument` (:meth:`~planner.document.PlanDocument.to_json_dict`).

    ``plan`` is the in-memory plan when it was made in the process that reads it (never sent
    between processes); ``demonstration_id`` the recording a library plan used (``None``:
    the job's own)."""

    method: str
    report_json: str
    result_json: str
    plan: Plan | None = field(default=None, compare=False, repr=False)
    demonstration_id: int | None = None

    @property
    def document(self) -> PlanDocument:
        """The decoded document."""
        return PlanDocument.from_json_dict(json.loads(self.result_json))


def plan_documents(plans: list[Plan], keep_plans: bool = False) -> list[EncodedPlan]:
    """:func:`planner.document.plan_document` (with the path) of each plan, as JSON text;
    with ``keep_plans`` each keeps its plan."""
    return [_encoded(plan_document(p, include_path=True), p, keep_plans) for p in plans]


def library_documents(
    ids: Mapping[str, int], plans: list[LibraryPlan], keep_plans: bool = False
) -> list[EncodedPlan]:
    """:func:`planner.library.document.library_plan_document` (with the path) of each library
    plan, naming the id of the recording it used (``demonstration_id``, also in each
    attempt); ``ids``: recording name → id."""
    out = []
    for lp in plans:
        doc = library_plan_document(lp, include_path=True)
        assert doc.library is not None
        attempts = tuple(
            dataclasses.replace(a, demonstration_id=ids[a.demonstration])
            for a in doc.library.attempts
        )
        doc = dataclasses.replace(doc, library=dataclasses.replace(doc.library, attempts=attempts))
        out.append(_encoded(doc, lp.plan, keep_plans, ids[lp.demonstration]))
    return out


def _encoded(
    doc: PlanDocument, plan: Plan, keep_plan: bool, demo_id: int | None = None
) -> EncodedPlan:
    # allow_nan=False: NaN is not JSON; a NaN here is a planner bug and must fail loudly.
    obj = doc.to_json_dict()
    return EncodedPlan(
        plan.method.value,
        json.dumps(obj["report"], allow_nan=False),
        json.dumps(obj, allow_nan=False),
        plan if keep_plan else None,
        demo_id,
    )


# ------------------------------------------------------------------------------- processes

_db_path: Path | None = None
_arm: BaxterLeftArm | None = None
_prepared: LruCache[tuple[int, TaskKind | None], PreparedDemonstration] = LruCache(32)


def init_process(db_path: str, warm_ids: tuple[int, ...] = (), prepared_cache: int = 32) -> None:
    """Initializer of a worker process: lower priority, own arm model, database path, room
    for ``prepared_cache`` prepared demonstrations; then prepare the demonstrations
    ``warm_ids`` so that the first plans are fast."""
    global _db_path, _arm, _prepared
    # Ctrl-C is for the server, which then shuts the pool down in order.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(PLANNER_NICENESS)
    _db_path = Path(db_path)
    _arm = BaxterLeftArm()
    _prepared = LruCache(prepared_cache)
    # The planner's compiled kernels: loaded from numba's on-disk cache (~0.4 s), compiled
    # only on the first start after an install; either way not on a request's clock.
    from planner.resolved_rate import warm_up

    warm_up()
    warm_process(list(warm_ids))


def _load_prepared(demo_id: int, task: TaskKind | None = None) -> PreparedDemonstration:
    """The demonstration prepared in this process (cached), as the task ``task`` when one is
    declared by the request."""
    cached = _prepared.get((demo_id, task))
    if cached is not None:
        return cached
    assert _db_path is not None and _arm is not None, "init_process was not run"
    # Ids are never reused (AUTOINCREMENT), so a cached id always means the same texts.
    row = read_demonstration_texts(_db_path, demo_id)
    if row is None:
        raise NotFound(f"demonstration {demo_id} not found")
    assert row.joint_angles is not None and row.object_poses is not None
    demo = load_demonstration_texts(row.joint_angles, row.object_poses, row.task_json, row.name)
    prepared = prepare_demonstration(demo, arm=_arm, task=task)
    _prepared.put((demo_id, task), prepared)
    return prepared


def documents_in_process(
    demo_id: int,
    instance: TaskInstance,
    methods: tuple[Method, ...],
    options: PlanningOptions,
    task: TaskKind | None = None,
) -> list[EncodedPlan]:
    """Worker-process entry point: :func:`compute_plans`, then :func:`plan_documents`.

    Raises:
        NotFound: The demonstration is not in the database (deleted meanwhile).
        PlannerError: As :func:`~planner.transfer.plan_transfer`.
    """
    prepared = _load_prepared(demo_id, task)
    assert _arm is not None
    return plan_documents(compute_plans(prepared, instance, methods, options, _arm))


def library_documents_in_process(
    demo_ids: tuple[int, ...],
    instance: TaskInstance,
    methods: tuple[Method, ...],
    options: PlanningOptions,
    budget: LibraryBudget | None,
    task: TaskKind | None = None,
) -> list[EncodedPlan]:
    """Worker-process entry point: :func:`compute_library_plans`, then
    :func:`library_documents`.

    Raises:
        NotFound: A demonstration is not in the database (deleted meanwhile).
        PlannerError: As :func:`compute_library_plans`.
    """
    library = [(i, _load_prepared(i, task)) for i in demo_ids]
    assert _arm is not None
    ids, plans = compute_library_plans(library, instance, methods, options, budget, _arm)
    return library_documents(ids, plans)


def prepare_upload(
    joint_angles_text: str,
    object_poses_text: str,
    task_json_text: str | None,
    name: str,
    arm: BaxterLeftArm,
) -> tuple[Demonstration, PreparedDemonstration]:
    """Parse and prepare an uploaded demonstration (the costly part of an upload), from the
    prepared-recording cache when the same content was prepared before
    (:mod:`planner.prepared_cache`, ``MOTION_TRANSFER_CACHE_DIR``; a broken entry is a miss),
    so a second upload of the same files skips the preparation.

    Raises:
        DemonstrationFormatError: A file is malformed.
        InvalidInputError: It cannot be prepared (e.g. ``ReplayBudgetError``).
    """
    demo = load_demonstration_texts(joint_angles_text, object_poses_text, task_json_text, name)
    # The catalogue keeps the prepared demonstrations it serves: no second in-process copy.
    return demo, prepare_cached(demo, arm=arm, memory=False)


def grade_recording(prepared: PreparedDemonstration, arm: BaxterLeftArm) -> RecordingQuality | None:
    """:func:`planner.quality.recording_quality` (~0.1 s CPU), or ``None`` if the probe
    crashed: a bug in the grade must not refuse an upload (it is logged, and the grade is
    tried again when the demonstration is next read)."""
    try:
        return recording_quality(prepared, arm=arm)
    except Exception:
        log.exception("grading demonstration %r failed", prepared.demo.name)
        return None


def prepare_upload_graded(
    joint_angles_text: str,
    object_poses_text: str,
    task_json_text: str | None,
    name: str,
    arm: BaxterLeftArm,
) -> tuple[Demonstration, PreparedDemonstration, RecordingQuality | None]:
    """An upload's job: :func:`prepare_upload`, then the recording's grade
    (:func:`grade_recording`).

    Raises:
        As :func:`prepare_upload`.
    """
    demo, prepared = prepare_upload(joint_angles_text, object_poses_text, task_json_text, name, arm)
    return demo, prepared, grade_recording(prepared, arm)


def prepare_upload_graded_in_process(
    joint_angles_text: str, object_poses_text: str, task_json_text: str | None, name: str
) -> tuple[Demonstration, PreparedDemonstration, RecordingQuality | None]:
    """Worker-process entry point of :func:`prepare_upload_graded` (with the process's arm)."""
    assert _arm is not None, "init_process was not run"
    return prepare_upload_graded(joint_angles_text, object_poses_text, task_json_text, name, _arm)


def grade_in_process(demo_id: int) -> RecordingQuality | None:
    """Worker-process entry point of :func:`grade_recording` of a stored demonstration.

    Raises:
        NotFound: It is not in the database (deleted meanwhile).
    """
    prepared = _load_prepared(demo_id)
    assert _arm is not None
    return grade_recording(prepared, _arm)


def warm_process(demo_ids: list[int]) -> int:
    """Prepare demonstrations in a worker so that its first plans are fast."""
    for demo_id in demo_ids:
        with contextlib.suppress(PlannerError):  # NotFound included
            _load_prepared(demo_id)
    return os.getpid()
