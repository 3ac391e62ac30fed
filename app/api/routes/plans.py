"""Plans: create (one method or both), list, get, delete, export as Baxter playback CSV."""

from __future__ import annotations

import asyncio
import concurrent.futures
from collections.abc import Callable
from typing import Annotated

from fastapi import APIRouter, Depends, Query, Response
from pydantic import BaseModel

from app.api.convert import plan_job, plan_out, plan_summary
from app.api.deps import ERRORS, MAX_ID, IdPath, ServiceDep, require_json
from app.api.schemas import (
    CompareRequest,
    ComparisonOut,
    DeletedOut,
    PlanOut,
    PlanRequest,
    PlanSummary,
)
from planner.timing import MIN_SPEED_FRACTION
from planner.transfer import Method

router = APIRouter(prefix="/plans", tags=["plans"])


def _plan_links(pointer: str) -> dict[str, dict[str, object]]:
    """OpenAPI links from a created plan (at JSON pointer ``pointer``) to what uses its id:
    clients and stateful API tests follow them."""
    plan_id = {"plan_id": f"$response.body#{pointer}/id"}
    return {
        f"Get{pointer.title().replace('/', '')}Plan": {
            "operationId": "get_plan_api_plans__plan_id__get",
            "parameters": plan_id,
        },
        f"Csv{pointer.title().replace('/', '')}Plan": {
            "operationId": "plan_csv_api_plans__plan_id__csv_get",
            "parameters": plan_id,
        },
        f"Delete{pointer.title().replace('/', '')}Plan": {
            "operationId": "delete_plan_api_plans__plan_id__delete",
            "parameters": plan_id,
        },
    }


@router.post(
    "",
    status_code=201,
    response_model=PlanOut,
    summary="Transfer a demonstration (or the best of a library) to a new instance and plan it",
    description=(
        "A plan that fails kinematically is a normal result (201) with "
        "`report.reached_goal = false` and the reason in `report.message`. With "
        "`demonstration_ids` instead of `demonstration_id` the recordings (one task kind; a "
        "mix is a 422 naming the kinds) are ranked for the instance and tried within "
        "`budget` until one passes every check; the plan is stored under the one it used "
        "(`demonstration_id`, `demonstration`) and `library.attempts` says why each other "
        "one was not taken. A demonstration whose recording is not the task it is planned "
        "as (`task`, or its own), or does not say which task it is, is a 422."
    ),
    dependencies=[Depends(require_json)],
    responses={201: {"links": _plan_links("")}, **ERRORS(400, 401, 403, 404, 413, 415, 422, 503)},
)
async def create_plan(body: PlanRequest, service: ServiceDep) -> Response:
    job = plan_job(body, (Method.parse(body.method),))
    request = body.model_dump(mode="json", exclude_none=True)
    (record,) = await service.plans.run_async(job, request)
    return await _json_off_loop(lambda: plan_out(record, service.scene_url(record.stored_id)))


@router.post(
    "/compare",
    status_code=201,
    response_model=ComparisonOut,
    summary="Plan one instance with both methods (C-frames and baseline)",
    dependencies=[Depends(require_json)],
    responses={
        201: {"links": {**_plan_links("/cframe"), **_plan_links("/baseline")}},
        **ERRORS(400, 401, 403, 404, 413, 415, 422, 503),
    },
)
async def compare_plans(body: CompareRequest, service: ServiceDep) -> Response:
    job = plan_job(body, (Method.CFRAME, Method.BASELINE))
    request = body.model_dump(mode="json", exclude_none=True)
    records = await service.plans.run_async(job, request)
    return await _json_off_loop(
        lambda: ComparisonOut(
            **{r.method: plan_out(r, service.scene_url(r.stored_id)) for r in records}
        )
    )


# Threads that validate and encode plan responses: few, so that 64 clients' responses do not
# take every thread of the request thread pool (which sync routes, cheap reads among them,
# wait for) nor contend for the GIL with the event loop forty at a time.
ENCODING_THREADS = 2
_encoders = concurrent.futures.ThreadPoolExecutor(ENCODING_THREADS, thread_name_prefix="encode")


async def _json_off_loop(build: Callable[[], BaseModel], status_code: int = 201) -> Response:
    """Validate and encode a large response in an encoding thread, not on the event loop
    (a plan document with its path is tens of kB; the loop must stay free for health)."""
    loop = asyncio.get_running_loop()
    body = await loop.run_in_executor(_encoders, lambda: build().model_dump_json().encode())
    return Response(content=body, status_code=status_code, media_type="application/json")


@router.get(
    "",
    response_model=list[PlanSummary],
    summary="Stored plans, newest first",
    responses=ERRORS(422),
)
def list_plans(
    service: ServiceDep,
    demonstration_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0,
) -> list[PlanSummary]:
    records = service.list_plans(demonstration_id, limit=limit, offset=offset)
    return [plan_summary(r, service.scene_url(r.stored_id)) for r in records]


@router.get(
    "/{plan_id:int}",
    response_model=PlanOut,
    summary="A stored plan (with its joint path unless include_path=false)",
    responses=ERRORS(404, 422),
)
def get_plan(
    plan_id: IdPath,
    service: ServiceDep,
    include_path: Annotated[bool, Query()] = True,
) -> PlanOut:
    record = service.get_plan(plan_id, include_path=include_path)
    return plan_out(record, service.scene_url(plan_id))


@router.delete(
    "/{plan_id:int}",
    response_model=DeletedOut,
    summary="Delete a plan",
    responses=ERRORS(401, 403, 404, 422),
)
def delete_plan(plan_id: IdPath, service: ServiceDep) -> DeletedOut:
    service.delete_plan(plan_id)
    return DeletedOut(id=plan_id)


@router.get(
    "/{plan_id:int}/csv",
    response_class=Response,
    summary="The plan as a Baxter playback CSV (joint_recorder layout, 100 Hz)",
    description=(
        "Only for a plan that passed its checks (`report.export_refusal` is null): any other "
        "answers 409 with the reason, unless `force=true`, which sends it with the reason in "
        "the `X-Motion-Transfer-Unchecked` header and an `.UNCHECKED.csv` file name."
    ),
    responses={
        200: {"content": {"text/csv": {"schema": {"type": "string"}}}, "description": "CSV"},
        **ERRORS(404, 409, 422),
    },
)
def plan_csv(
    plan_id: IdPath,
    service: ServiceDep,
    force: Annotated[bool, Query(description="export a plan that failed its checks")] = False,
    speed_fraction: Annotated[
        float | None,
        Query(
            ge=MIN_SPEED_FRACTION,
            le=1.0,
            description="of the joint velocity and acceleration limits (default 0.3, the "
            "clock of the plan's path.time_s)",
        ),
    ] = None,
) -> Response:
    if speed_fraction is None:
        text = service.plan_csv(plan_id, force=force)
    else:
        text = service.plan_csv(plan_id, force=force, speed_fraction=speed_fraction)
    refusal = service.export_refusal(plan_id) if force else None
    name = f"plan_{plan_id}.UNCHECKED.csv" if refusal else f"plan_{plan_id}.csv"
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    if refusal:
        headers["X-Motion-Transfer-Unchecked"] = refusal.encode("ascii", "replace").decode()
    return Response(content=text, media_type="text/csv", headers=headers)
