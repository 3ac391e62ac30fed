"""Conversions between the API models (:mod:`app.api.schemas`) and planner / service types."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.api.schemas import (
    BudgetIn,
    CFramesOut,
    CompareRequest,
    ContainerOut,
    ContainerSpec,
    DemonstrationDetail,
    DemonstrationSummary,
    GuidingOut,
    PlanOptions,
    PlanOut,
    PlanSummary,
    PoseOut,
    PresetRef,
    QualityOut,
    RecognitionOut,
    RecordedOut,
    ToolIn,
    ToolOut,
)
from app.service import DemonstrationRecord, PlanJob, PlanRecord
from planner.containers import Container
from planner.demonstration import container_to_json
from planner.demonstration.task_file import tool_to_json
from planner.demonstration.task_json import ToolJson
from planner.document import pose_to_dict, report_to_dict
from planner.library import LibraryBudget
from planner.options import PassivePlacement, PlanningOptions
from planner.presets import get_preset
from planner.quality import RecordingQuality
from planner.se3 import yaw_of
from planner.tasks import TaskKind
from planner.tools import Tool
from planner.transfer import DemonstrationIdentity, Method, PreparedDemonstration, TaskInstance

__all__ = [
    "container_from_spec",
    "container_out",
    "demonstration_detail",
    "demonstration_summary",
    "instance_from_request",
    "plan_job",
    "plan_out",
    "plan_summary",
    "planning_options",
    "request_body",
    "tool_from_spec",
]


def container_out(c: Container) -> ContainerOut:
    return ContainerOut.model_validate(container_to_json(c))


def container_from_spec(spec: ContainerSpec) -> Container:
    """A preset's container, or one built from a, b, n, h (raises ``InvalidInputError``)."""
    if isinstance(spec, PresetRef):
        return get_preset(spec.preset).container
    extra = {} if spec.wall_m is None else {"wall_m": spec.wall_m}
    return Container(a=spec.a, b=spec.b, n=spec.n, h=spec.h, **extra)


def tool_from_spec(spec: ToolIn | None) -> Tool | None:
    """The tool of a request: the preset with the dimensions given replaced (``task.json``'s
    ``tool`` rules, :class:`planner.demonstration.task_json.ToolJson`).

    Raises:
        DemonstrationFormatError: A tool the planner does not accept (named ``tool``).
    """
    if spec is None:
        return None
    return ToolJson.model_validate(spec.model_dump(exclude_none=True)).tool("tool")


def instance_from_request(req: CompareRequest) -> TaskInstance:
    """The task instance of a plan request; the passive stands on the table.

    Raises:
        InvalidInputError: Unknown preset, geometry out of range; ``OffTableError``: the
            passive off the table's workspace (the schema's bounds say so first).
    """
    primary = container_from_spec(req.primary)
    passive = container_from_spec(req.passive)
    pose = req.passive_pose
    q_start = None if req.q_start is None else np.asarray(req.q_start, dtype=float)
    placement = PassivePlacement(pose.x, pose.y, pose.yaw)
    return placement.instance(primary, passive, q_start=q_start, tool=tool_from_spec(req.tool))


def budget_of(budget: BudgetIn | None) -> LibraryBudget | None:
    return None if budget is None else LibraryBudget(budget.max_recordings, budget.max_plans)


def plan_job(req: CompareRequest, methods: tuple[Method, ...]) -> PlanJob:
    """The service's job of a plan or compare request: from one demonstration, or from the
    library of ``demonstration_ids``."""
    instance = instance_from_request(req)
    options = planning_options(req.options)
    task = None if req.task is None else TaskKind(req.task)
    if req.demonstration_ids is not None:
        budget = budget_of(req.budget)
        return PlanJob.of_library(req.demonstration_ids, instance, methods, options, budget, task)
    assert req.demonstration_id is not None  # the request model holds exactly one
    return PlanJob(req.demonstration_id, instance, methods, options, task=task)


def planning_options(options: PlanOptions) -> PlanningOptions:
    """The planner's options of a request (the same fields, checked again)."""
    return PlanningOptions(**options.model_dump())


def _pose(T: np.ndarray) -> PoseOut:
    return PoseOut.model_validate(pose_to_dict(np.asarray(T)))


def tool_out(tool: Tool) -> ToolOut:
    return ToolOut(
        description=tool.describe(),
        estimated=tool.estimated,
        shape=tool.shape.value,  # type: ignore[arg-type]  # a ToolShape value
        bowl=container_out(tool.bowl),
        handle_length_m=tool.handle_length_m,
        handle_width_m=tool.handle_width_m,
        tip_gripper_m=[float(v) for v in tool.tip_gripper_m],
    )


def recognition_out(prepared: PreparedDemonstration | DemonstrationIdentity) -> RecognitionOut:
    r = prepared.recognition
    if r is None:  # prepared without recognition: only older callers build such
        return RecognitionOut(
            declared=False,
            detected=None,
            evidence="",
            ambiguous=False,
            warning="",
            description=prepared.kind.value,
        )
    return RecognitionOut(
        declared=r.declared,
        detected=None if r.detected is None else r.detected.value,  # type: ignore[arg-type]
        evidence=r.evidence,
        ambiguous=r.ambiguous,
        warning=r.warning,
        description=r.describe(),
    )


def quality_out(quality: RecordingQuality | None) -> QualityOut | None:
    """A recording's quality grade (``None``: not probed yet)."""
    if quality is None:
        return None
    return QualityOut(
        grade=quality.grade.value,  # type: ignore[arg-type]  # a Grade value
        passed=quality.passed,
        probes=quality.probes,
        reasons=list(quality.reasons),
        summary=quality.summary,
        probe_time_s=quality.probe_time_s,
    )


def demonstration_summary(
    record: DemonstrationRecord, prepared: PreparedDemonstration | DemonstrationIdentity
) -> DemonstrationSummary:
    """What every listing says of a demonstration, its task kind and tool included (from
    its preparation or its identity, cached by the service)."""
    demo = record.demonstration
    return DemonstrationSummary(
        task=prepared.kind.value,  # type: ignore[arg-type]  # a TaskKind value
        recognition=recognition_out(prepared),
        tool=None if prepared.tool is None else tool_out(prepared.tool),
        id=record.id,
        name=record.name,
        builtin=record.builtin,
        created_at=record.created_at,  # type: ignore[arg-type]  # ISO text, parsed by pydantic
        description=demo.task.description,
        rows=demo.recording.n_rows,
        duration_s=demo.recording.duration_s,
        rate_hz=demo.recording.rate_hz,
        primary=container_out(demo.task.primary),
        passive=container_out(demo.task.passive),
        T_world_passive=np.asarray(demo.T_world_passive).tolist(),
    )


def demonstration_detail(
    record: DemonstrationRecord,
    prepared: PreparedDemonstration,
    quality: RecordingQuality | None = None,
) -> DemonstrationDetail:
    """Summary plus guiding poses, demonstration C-frames and the quality grade (``None``:
    not probed yet)."""
    guiding = prepared.guiding
    cframes = prepared.cframes
    return DemonstrationDetail(
        **demonstration_summary(record, prepared).model_dump(),
        quality=quality_out(quality),
        plan_count=record.plan_count,
        q_start=[float(v) for v in prepared.q_start],
        guiding=GuidingOut(
            rows=[int(r) for r in guiding.rows],
            n_segments=int(guiding.n_segments),
            T_world_gripper=[_pose(T) for T in guiding.T_world_gripper],
            T_passive_gripper=[_pose(T) for T in guiding.T_passive_gripper],
        ),
        cframes=CFramesOut(
            T_primary_cframe=_pose(cframes.T_primary_cframe),
            T_passive_cframe=_pose(cframes.T_passive_cframe),
            lowest_row=int(cframes.lowest_row),
            lip_world=[float(v) for v in cframes.lip_world],
        ),
        T_gripper_primary=_pose(prepared.T_gripper_primary),
        recorded=recorded_out(prepared),
        warnings=list(prepared.warnings),
    )


def recorded_out(prepared: PreparedDemonstration) -> RecordedOut:
    """The checks of a demonstration's recorded path."""
    rec = prepared.recorded
    pouring = np.flatnonzero(prepared.pour_rows)
    return RecordedOut(
        pours_in=rec.pours_in,
        collision_free=rec.collision_free,
        table_collision_free=rec.table_collision_free,
        max_tilt_deg=float(rec.tilt_deg.max()),
        max_tilt_outside_deg=float(rec.max_tilt_outside_deg),
        pour_rows=[int(pouring[0]), int(pouring[-1])] if len(pouring) else None,
    )


def request_body(record: PlanRecord) -> dict[str, Any]:
    """The request of a plan in this API's layout: the body it was asked with, or, for a plan
    made without one (in the scene), the body that asks for it (containers as a, b, n, h)."""
    job = record.job
    if job is None:
        return record.request
    inst = job.instance
    T = np.asarray(inst.T_world_passive)
    source: dict[str, Any] = (
        {"demonstration_ids": list(job.library_ids)}
        if job.library_ids
        else {"demonstration_id": job.demonstration_id}
    )
    body: dict[str, Any] = {
        **source,
        "method": record.method,
        "primary": container_to_json(inst.primary),
        "passive": container_to_json(inst.passive),
        "passive_pose": {"x": float(T[0, 3]), "y": float(T[1, 3]), "yaw": yaw_of(T)},
        "options": job.options.to_json(),
    }
    if inst.q_start is not None:
        body["q_start"] = [float(v) for v in inst.q_start]
    if job.library_ids and job.budget is not None:
        body["budget"] = {
            "max_recordings": job.budget.max_recordings,
            "max_plans": job.budget.max_plans,
        }
    if job.task is not None:
        body["task"] = job.task.value
    if inst.tool is not None:
        tool = tool_to_json(inst.tool)
        tool.pop("grip")  # the API's tool has its preset grip
        body["tool"] = tool
    return body


def _links(record: PlanRecord, scene_url: str) -> dict[str, Any]:
    plan_id = record.stored_id  # the API answers with stored plans only
    return {
        "id": plan_id,
        "demonstration_id": record.demonstration_id,
        "method": record.method,
        "created_at": record.created_at,
        "source": record.source,
        "scene_url": scene_url,
        "csv_url": f"/api/plans/{plan_id}/csv",
        "report": report_to_dict(record.report),
    }


def plan_summary(record: PlanRecord, scene_url: str) -> PlanSummary:
    return PlanSummary.model_validate(_links(record, scene_url))


def plan_out(record: PlanRecord, scene_url: str) -> PlanOut:
    """The full plan document (path included when the record's document has it)."""
    doc = {} if record.document is None else record.document.to_json_dict()
    doc.pop("method", None)
    doc.pop("report", None)  # the record's own (the links'), which listing plans reads
    links = _links(record, scene_url)
    return PlanOut.model_validate({**doc, **links, "request": request_body(record)})
