"""Demonstrations: list, upload (multipart, the recorder's files), get, delete."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, File, Form, Query, UploadFile
from starlette.concurrency import run_in_threadpool

from app.api.convert import demonstration_detail, demonstration_summary
from app.api.deps import ERRORS, IdPath, ServiceDep, SettingsDep, require_multipart
from app.api.errors import PayloadTooLarge
from app.api.schemas import DeletedOut, DemonstrationDetail, DemonstrationSummary
from app.service import MAX_NAME_LENGTH, Upload
from app.service.catalogue import declare_task
from planner.demonstration import (
    GEOMETRY_FILE,
    JOINT_ANGLES_FILE,
    OBJECT_POSES_FILE,
    TASK_FILE,
    task_json_from_geometry,
)
from planner.errors import DemonstrationFormatError, InvalidInputError
from planner.tasks import TaskKind

router = APIRouter(prefix="/demonstrations", tags=["demonstrations"])

TASK_KINDS = frozenset(k.value for k in TaskKind)


def _demo_links(pointer: str) -> dict[str, dict[str, object]]:
    """OpenAPI links from a demonstration (its id at JSON pointer ``pointer`` of a response)
    to the operations that take its id: clients and the stateful API tests follow them."""
    demo_id = f"$response.body#{pointer}"
    return {
        "GetDemonstration": {
            "operationId": "get_demonstration_api_demonstrations__demo_id__get",
            "parameters": {"demo_id": demo_id},
        },
        "DeleteDemonstration": {
            "operationId": "delete_demonstration_api_demonstrations__demo_id__delete",
            "parameters": {"demo_id": demo_id},
        },
        "PlanWithDemonstration": {
            "operationId": "create_plan_api_plans_post",
            "requestBody": {
                "demonstration_id": demo_id,
                "primary": {"preset": "tomato_soup_can"},
                "passive": {"preset": "bowl"},
                "passive_pose": {"x": 0.84, "y": 0.3, "yaw": 0.0},
            },
        },
    }


@router.get(
    "",
    response_model=list[DemonstrationSummary],
    summary="List demonstrations",
    responses={200: {"links": _demo_links("/0/id")}},  # built-in ones come first
)
def list_demonstrations(service: ServiceDep) -> list[DemonstrationSummary]:
    # The task kind and tool of each without preparing it (no replay, no C-frames).
    return [demonstration_summary(r, i) for r, i in service.catalogue.listing()]


async def _read_text(upload: UploadFile, filename: str, limit: int) -> str:
    if upload.size is not None and upload.size > limit:
        raise PayloadTooLarge(f"{filename} ({upload.size} bytes)", limit)
    data = await upload.read(limit + 1)
    if len(data) > limit:
        raise PayloadTooLarge(filename, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DemonstrationFormatError(filename, f"not UTF-8 text ({exc.reason})") from None


@router.post(
    "",
    status_code=201,
    response_model=DemonstrationDetail,
    summary="Upload a demonstration",
    description=(
        "Multipart form with the recorder's files: `joint_angles` (joint_angles.csv), "
        "`object_poses` (object_poses.csv), optional `task` (task.json, as a file or as a "
        "JSON text field; or just `pour` or `scoop`, which declares the task kind like "
        "task.json's `task` key) or `geometry` (the lab's geometry.txt: `source` and "
        "`destination` a, b, n, height, converted to the primary and passive), optional "
        "`task_kind` (`pour` or `scoop`, beside a task.json or geometry.txt) and a unique "
        "`name`. Without a declared kind the task is recognised from the recording "
        "(`task`, `recognition`); a scoop's tool is task.json's `tool`, else estimated. A "
        "malformed file is a 422 naming the file and line."
    ),
    dependencies=[Depends(require_multipart)],
    responses={
        201: {"links": _demo_links("/id")},
        **ERRORS(400, 401, 403, 409, 413, 415, 422, 503),
    },
)
async def upload_demonstration(
    service: ServiceDep,
    settings: SettingsDep,
    joint_angles: Annotated[UploadFile, File(description="joint_angles.csv")],
    object_poses: Annotated[UploadFile, File(description="object_poses.csv")],
    name: Annotated[str, Form(min_length=1, max_length=MAX_NAME_LENGTH)],
    task: Annotated[
        UploadFile | str | None, File(description="task.json (file or JSON text)")
    ] = None,
    geometry: Annotated[
        UploadFile | None, File(description="geometry.txt of the lab's browser tool")
    ] = None,
    task_kind: Annotated[
        Literal["pour", "scoop"] | None,
        Form(description="declare the task kind (as task.json's `task` key)"),
    ] = None,
) -> DemonstrationDetail:
    limit = settings.max_upload_bytes
    joints_text = await _read_text(joint_angles, JOINT_ANGLES_FILE, limit)
    poses_text = await _read_text(object_poses, OBJECT_POSES_FILE, limit)
    if task is None or isinstance(task, str):
        task_text = task
        if task_text is not None and len(task_text.encode("utf-8")) > limit:
            raise PayloadTooLarge(TASK_FILE, limit)
    else:
        task_text = await _read_text(task, TASK_FILE, limit)
    if task_text is not None and not task_text.strip():
        task_text = None
    declared: str | None = task_kind
    if task_text is not None and task_text.strip() in TASK_KINDS:
        word = task_text.strip()
        if declared is not None and declared != word:
            raise InvalidInputError(f"task says {word!r} but task_kind says {declared!r}")
        declared, task_text = word, None
    if geometry is not None:
        if task_text is not None:
            raise InvalidInputError(f"give {TASK_FILE} or {GEOMETRY_FILE}, not both")
        task_text = task_json_from_geometry(await _read_text(geometry, GEOMETRY_FILE, limit))
    if declared is not None:
        task_text = declare_task(task_text, declared)

    record = await service.catalogue.add_async(Upload(joints_text, poses_text, task_text, name))
    return await run_in_threadpool(
        demonstration_detail,
        record,
        service.prepared(record.id),
        service.catalogue.quality(record.id),
    )


@router.get(
    "/{demo_id:int}",
    response_model=DemonstrationDetail,
    summary="A demonstration with its guiding poses and C-frames",
    responses=ERRORS(404, 422),
)
def get_demonstration(demo_id: IdPath, service: ServiceDep) -> DemonstrationDetail:
    record = service.get_demonstration(demo_id)
    quality = service.catalogue.quality(demo_id)
    return demonstration_detail(record, service.prepared(demo_id), quality)


@router.delete(
    "/{demo_id:int}",
    response_model=DeletedOut,
    summary="Delete an uploaded demonstration",
    description=(
        "Built-in demonstrations cannot be deleted (409). A demonstration with plans is "
        "refused (409) unless `cascade=true`, which deletes its plans too."
    ),
    responses=ERRORS(401, 403, 404, 409, 422),
)
def delete_demonstration(
    demo_id: IdPath,
    service: ServiceDep,
    cascade: Annotated[bool, Query(description="also delete its plans")] = False,
) -> DeletedOut:
    plans = service.delete_demonstration(demo_id, cascade=cascade)
    return DeletedOut(id=demo_id, plans_deleted=plans)
