"""Plans as records: what was asked (:class:`PlanJob`), what came out (:class:`PlanRecord`),
and the stored ones (:class:`Records`: get, list, count, delete, save).

A record's ``request`` is stored as it came: the caller's own description of the request when
it gave one (the REST API stores its request body), otherwise :meth:`PlanJob.to_json` of the
job (the scene's plans), which :meth:`PlanRecord.job` reads back as a typed value.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.errors import Conflict, NotFound
from app.options import PlanningOptions
from app.storage import PlanRow, Storage
from app.worker import EncodedPlan
from planner.containers import Container
from planner.demonstration import container_to_json
from planner.demonstration.task_file import tool_to_json
from planner.demonstration.task_json import ToolJson
from planner.document import PlanDocument, report_from_dict, report_to_dict
from planner.errors import InvalidInputError
from planner.export import export_refusal
from planner.library import LibraryBudget
from planner.tasks import TaskKind
from planner.transfer import Method, Plan, PlanReport, TaskInstance

__all__ = ["DEFAULT_OPTIONS", "PLAN_SOURCES", "PlanJob", "PlanRecord", "Records", "check_source"]

DEFAULT_OPTIONS = PlanningOptions()
# Where a stored plan came from: the REST API, or the 3D scene's Save button.
PLAN_SOURCES = ("api", "scene")


def check_source(source: str) -> None:
    """Raises: InvalidInputError: ``source`` is not one of :data:`PLAN_SOURCES`."""
    if source not in PLAN_SOURCES:
        raise InvalidInputError(
            f"plan source must be one of {', '.join(PLAN_SOURCES)}, got {source!r}"
        )


@dataclass(frozen=True)
class PlanJob:
    """What to plan: one instance of a demonstration (or of a library of them) with one
    method or several.

    Attributes:
        demonstration_id: The demonstration to transfer from (a library job: its first
            recording; the records name the one each plan used).
        instance: The new task (containers, passive pose, optional start joints, a scoop's
            tool).
        methods: One plan per method, in this order.
        options: What the request tunes.
        library_ids: Non-empty: plan from these demonstrations with
            :func:`planner.library.plan_from_library` (ranked, tried within ``budget``, one
            task kind) instead of from ``demonstration_id`` alone; :meth:`of_library`.
        budget: Of a library job (``None``: :class:`~planner.library.LibraryBudget`'s).
        task: The task kind declared by the request (``None``: the demonstration's own,
            declared in its ``task.json`` or recognised); a kind the recording does not
            show is refused by the planner.
    """

    demonstration_id: int
    instance: TaskInstance
    methods: tuple[Method, ...] = (Method.CFRAME,)
    options: PlanningOptions = DEFAULT_OPTIONS
    library_ids: tuple[int, ...] = ()
    budget: LibraryBudget | None = None
    task: TaskKind | None = None

    def __post_init__(self) -> None:
        ids = tuple(int(i) for i in self.library_ids)
        object.__setattr__(self, "library_ids", ids)
        if len(set(ids)) != len(ids):
            raise InvalidInputError(f"demonstration_ids name a demonstration twice: {list(ids)}")
        if ids and self.demonstration_id not in ids:
            raise InvalidInputError("a library job's demonstration_id must be one of its ids")
        if self.task is not None:
            object.__setattr__(self, "task", TaskKind.parse(self.task))

    @classmethod
    def of_library(
        cls,
        demonstration_ids: Sequence[int],
        instance: TaskInstance,
        methods: tuple[Method, ...] = (Method.CFRAME,),
        options: PlanningOptions = DEFAULT_OPTIONS,
        budget: LibraryBudget | None = None,
        task: TaskKind | None = None,
    ) -> PlanJob:
        """A job planned from the library of ``demonstration_ids`` (at least one).

        Raises:
            InvalidInputError: No ids, or an id given twice.
        """
        ids = tuple(demonstration_ids)
        if not ids:
            raise InvalidInputError("a library plan needs at least one demonstration id")
        return cls(ids[0], instance, methods, options, ids, budget, task)

    @property
    def demonstration_ids(self) -> tuple[int, ...]:
        """Every demonstration the job may use."""
        return self.library_ids or (self.demonstration_id,)

    def to_json(self, method: str) -> dict[str, Any]:
        """The stored request of this job's plan with ``method`` (the grasp is not kept: it
        is the demonstration's unless the caller gave one, and only the API's body can)."""
        inst = self.instance
        instance: dict[str, Any] = {
            "primary": container_to_json(inst.primary),
            "passive": container_to_json(inst.passive),
            "T_world_passive": np.asarray(inst.T_world_passive).tolist(),
        }
        if inst.q_start is not None:
            instance["q_start"] = [float(v) for v in inst.q_start]
        if inst.tool is not None:
            instance["tool"] = tool_to_json(inst.tool)
        out: dict[str, Any] = {
            "demonstration_id": self.demonstration_id,
            "method": method,
            "instance": instance,
            "options": self.options.to_json(),
        }
        if self.library_ids:
            out["demonstration_ids"] = list(self.library_ids)
            if self.budget is not None:
                out["budget"] = dataclasses.asdict(self.budget)
        if self.task is not None:
            out["task"] = self.task.value
        return out

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> PlanJob | None:
        """The job of a stored request in :meth:`to_json`'s layout (``None`` for a request
        stored in its caller's own layout)."""
        inst = obj.get("instance")
        if not isinstance(inst, Mapping):
            return None
        q_start = inst.get("q_start")
        tool = inst.get("tool")
        instance = TaskInstance(
            Container(**inst["primary"]),
            Container(**inst["passive"]),
            np.asarray(inst["T_world_passive"], dtype=float),
            q_start=None if q_start is None else np.asarray(q_start, dtype=float),
            tool=None if tool is None else ToolJson.model_validate(tool).tool("request"),
        )
        budget = obj.get("budget")
        task = obj.get("task")
        return cls(
            int(obj["demonstration_id"]),
            instance,
            (Method.parse(obj["method"]),),
            PlanningOptions.from_json(obj.get("options", {})),
            tuple(int(i) for i in obj.get("demonstration_ids", ())),
            None if budget is None else LibraryBudget(**budget),
            None if task is None else TaskKind.parse(task),
        )


@dataclass(frozen=True)
class PlanRecord:
    """A plan, stored or not yet (``store=False``: ``id`` and ``created_at`` are ``None``).

    Attributes:
        id: Database id (``None`` until stored, see :meth:`Records.save`).
        demonstration_id: The demonstration it was transferred from.
        method: ``"cframe"`` or ``"baseline"``.
        created_at: ISO 8601 UTC time it was stored (``None`` until then).
        request: The request that produced it, as stored (see the module's doc;
            :attr:`job` reads the service's own layout back).
        report: The plan's verdict (stored beside the document, so that listing plans
            reads no document).
        document: The whole plan document (:class:`~planner.document.PlanDocument`, with
            its path unless read without); ``None`` in :meth:`Records.recent`.
        plan: The in-memory :class:`~planner.transfer.Plan` of a plan made in the calling
            thread (``None`` from the pool and when read back from the database).
        source: Where it came from: ``"api"`` or ``"scene"``.
    """

    id: int | None
    demonstration_id: int
    method: str
    created_at: str | None
    request: dict[str, Any]
    report: PlanReport
    document: PlanDocument | None = None
    plan: Plan | None = field(default=None, compare=False, repr=False)
    source: str = "api"

    @property
    def stored_id(self) -> int:
        """:attr:`id` of a stored record (raises ``ValueError`` for an unsaved one)."""
        if self.id is None:
            raise ValueError("the plan is not stored (save it first)")
        return self.id

    @property
    def export_refusal(self) -> str | None:
        """Why it may not be played on the robot (:func:`planner.export.export_refusal`)."""
        return export_refusal(self.report)

    @property
    def job(self) -> PlanJob | None:
        """The request as a typed :class:`PlanJob` when it was stored in the service's layout
        (a plan made without the caller's own request, e.g. in the scene); otherwise ``None``
        and :attr:`request` is the caller's."""
        return PlanJob.from_json(self.request)

    @property
    def path_q(self) -> np.ndarray | None:
        """Joint path (M, 7) [rad] from the plan or the document, if present."""
        if self.plan is not None:
            return np.asarray(self.plan.q)
        if self.document is not None and self.document.path is not None:
            return self.document.path.q
        return None


def _record_of_row(row: PlanRow, include_path: bool = True) -> PlanRecord:
    doc = None
    if row.result_json is not None:
        doc = PlanDocument.from_json_dict(json.loads(row.result_json), include_path)
    return PlanRecord(
        row.id,
        row.demonstration_id,
        row.method,
        row.created_at,
        json.loads(row.request_json),
        report_from_dict(json.loads(row.report_json)),
        doc,
        source=row.source,
    )


class Records:
    """Stored plans over :class:`~app.storage.Storage`."""

    def __init__(self, storage: Storage) -> None:
        self.storage = storage

    def get(self, plan_id: int, include_path: bool = True) -> PlanRecord:
        """A stored plan with its document (joint path ``document.path`` included unless
        ``include_path`` is false), enough for the scene to replay it.

        Raises:
            NotFound: No such id.
        """
        row = self.storage.get_plan(plan_id)
        if row is None:
            raise NotFound(f"plan {plan_id} not found")
        return _record_of_row(row, include_path)

    def recent(
        self, demonstration_id: int | None = None, limit: int = 100, offset: int = 0
    ) -> list[PlanRecord]:
        """Stored plans, newest first, without documents (``document`` is ``None``)."""
        rows = self.storage.list_plans(demonstration_id, limit=limit, offset=offset)
        return [_record_of_row(r) for r in rows]

    def count(self, demonstration_id: int | None = None) -> int:
        return self.storage.count_plans(demonstration_id)

    def delete(self, plan_id: int) -> None:
        """Raises: NotFound: No such id."""
        if not self.storage.delete_plan(plan_id):
            raise NotFound(f"plan {plan_id} not found")

    def create(
        self,
        job: PlanJob,
        documents: Sequence[EncodedPlan],
        request: Mapping[str, Any] | None,
        *,
        store: bool,
        source: str,
    ) -> list[PlanRecord]:
        """Records of a job's plan documents: stored in one transaction if ``store``, else
        unsaved (``id`` and ``created_at`` ``None``); a document's in-memory plan is kept.

        Args:
            request: The caller's own description of the request, stored as given with each
                plan's ``method``; ``None``: :meth:`PlanJob.to_json`.

        Raises:
            NotFound: The demonstration was deleted meanwhile (``store`` only).
            InvalidInputError: An unknown ``source``.

        A library job's plans are stored under the recording each used.
        """
        check_source(source)
        requests = [
            job.to_json(doc.method) if request is None else {**request, "method": doc.method}
            for doc in documents
        ]
        ids: list[int | None] = [None] * len(documents)
        times: list[str | None] = [None] * len(documents)
        # A library plan is stored under the recording it used.
        demo_ids = [
            job.demonstration_id if doc.demonstration_id is None else doc.demonstration_id
            for doc in documents
        ]
        if store:
            rows = [
                (doc.method, json.dumps(req), doc.report_json, doc.result_json)
                for doc, req in zip(documents, requests, strict=True)
            ]
            stored = self.storage.insert_plans(demo_ids, rows, source)
            ids, times = [r.id for r in stored], [r.created_at for r in stored]
        return [
            PlanRecord(
                plan_id,
                demo_id,
                doc.method,
                created_at,
                req,
                report_from_dict(json.loads(doc.report_json)),
                doc.document,
                doc.plan,
                source=source,
            )
            for plan_id, demo_id, created_at, req, doc in zip(
                ids, demo_ids, times, requests, documents, strict=True
            )
        ]

    def save(self, record: PlanRecord, source: str | None = None) -> PlanRecord:
        """Store an unsaved record (``store=False``) and return it with its id and time.

        Args:
            record: An unsaved record; its document must carry the path.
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
        check_source(source)
        row = (
            record.method,
            json.dumps(record.request),
            json.dumps(report_to_dict(record.report), allow_nan=False),
            json.dumps(record.document.to_json_dict(), allow_nan=False),
        )
        (stored,) = self.storage.insert_plans(record.demonstration_id, [row], source)
        return dataclasses.replace(
            record, id=stored.id, created_at=stored.created_at, source=source
        )
