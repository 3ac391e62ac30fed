"""Library evaluations: where on the table a library of demonstrations works, as a background
job (``POST /api/library/evaluations`` → 202, ``GET`` its progress and coverage, ``DELETE``
cancels). Computed in the planning pool by :mod:`app.service.evaluations`; nothing stored."""

from __future__ import annotations

import asyncio
import contextlib
from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Path, Response
from pydantic import ConfigDict, Field, field_validator

from app.api.convert import budget_of, container_from_spec
from app.api.deps import ERRORS, ServiceDep, require_json
from app.api.schemas import BudgetIn, ContainerSpec, DemoId, MethodName, _Request, _Response
from app.service import EvaluationJob, EvaluationRequest
from app.service.evaluations import MAX_INSTANCES_PER_REGION, MAX_LIBRARY, MAX_REGION_SIDE
from planner.library.bounds import BoundMethod
from planner.library.sampling import DEFAULT_SIZE_SPREAD, DEFAULT_YAW_RANGE_DEG

router = APIRouter(prefix="/library", tags=["library"])

MAX_JOB_ID = 2**31
JobIdPath = Annotated[int, Path(ge=1, le=MAX_JOB_ID, description="evaluation id")]
RegionSide = Annotated[int, Field(ge=1, le=MAX_REGION_SIDE)]


class RegionsIn(_Request):
    """Regions along x and y over the passive's workspace (x ∈ [0.706, 1.080] m, y ∈
    [−0.237, 0.783] m)."""

    nx: RegionSide = 4
    ny: RegionSide = 4


class EvaluationIn(_Request):
    """A library evaluation: every region's instances planned from the library (and by each
    recording on its own) with every check."""

    # Shown by /docs and sent by a test (expects 202): two shipped demonstrations, tiny.
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "demonstration_ids": [1, 3],
                    "primary": {"preset": "tomato_soup_can"},
                    "passive": {"preset": "bowl"},
                    "regions": {"nx": 2, "ny": 2},
                    "instances_per_region": 1,
                }
            ]
        }
    )

    demonstration_ids: list[DemoId] = Field(
        min_length=1,
        max_length=MAX_LIBRARY,
        description="the library: stored demonstrations of one task kind",
    )
    primary: ContainerSpec = Field(description="nominal held container")
    passive: ContainerSpec = Field(description="nominal receiving container")
    regions: RegionsIn = Field(default_factory=RegionsIn)
    instances_per_region: int = Field(default=2, ge=1, le=MAX_INSTANCES_PER_REGION)
    seed: int = Field(default=0, ge=0, le=2**31)
    confidence: float = Field(default=0.95, gt=0.0, lt=1.0, description="of the lower bounds")
    bound: Literal["clopper-pearson", "hoeffding"] = Field(
        default=BoundMethod.CLOPPER_PEARSON.value, description="one-sided lower bound method"
    )
    method: MethodName = "cframe"
    budget: BudgetIn | None = Field(default=None, description="of each library plan")
    size_spread: float = Field(
        default=DEFAULT_SIZE_SPREAD,
        ge=0.0,
        le=0.5,
        description="a, b, h of both containers each scaled by U[1 − s, 1 + s]",
    )
    yaw_range_deg: tuple[
        Annotated[float, Field(ge=-180.0, le=180.0)], Annotated[float, Field(ge=-180.0, le=180.0)]
    ] = Field(default=DEFAULT_YAW_RANGE_DEG, description="passive yaw [low, high] [deg]")

    @field_validator("demonstration_ids")
    @classmethod
    def _unique(cls, ids: list[int]) -> list[int]:
        if len(set(ids)) != len(ids):
            raise ValueError(f"demonstration_ids name a demonstration twice: {ids}")
        return ids

    @field_validator("yaw_range_deg")
    @classmethod
    def _ordered(cls, r: tuple[float, float]) -> tuple[float, float]:
        if r[0] > r[1]:
            raise ValueError(f"yaw_range_deg must be [low, high], got {list(r)}")
        return r


class ProgressOut(_Response):
    done: int = Field(description="instances planned")
    total: int = Field(description="instances in all")


class EvaluationOut(_Response):
    id: int
    status: Literal["running", "done", "cancelled", "failed"]
    progress: ProgressOut
    started_at: datetime
    elapsed_s: float = Field(description="wall time so far, or until it finished [s]")
    error: str | None = Field(description="why it failed (status failed), else null")
    request: dict[str, Any] = Field(description="what it evaluates")
    coverage: dict[str, Any] | None = Field(
        description="when done: coverage.json's content (per region x_range, y_range, "
        "instances, passed, p_hat, p_lower, confidence, demonstrations; "
        "next_demonstration with the region and a bowl pose {x, y, yaw})"
    )


def _evaluation_out(job: EvaluationJob) -> EvaluationOut:
    done, total = job.progress
    status = job.status
    end = job.finished_at if job.done else None
    end_s = end if end is not None else datetime.now(UTC).timestamp()
    return EvaluationOut(
        id=job.id,
        status=status.value,  # type: ignore[arg-type]  # an EvaluationStatus value
        progress=ProgressOut(done=done, total=total),
        started_at=datetime.fromtimestamp(job.started_at, UTC),
        elapsed_s=max(0.0, end_s - job.started_at),
        error=job.error,
        request=job.request.to_json(),
        coverage=job.coverage_dict() if status.value == "done" else None,
    )


def _links() -> dict[str, dict[str, object]]:
    job_id = {"evaluation_id": "$response.body#/id"}
    return {
        "GetEvaluation": {
            "operationId": "get_evaluation_api_library_evaluations__evaluation_id__get",
            "parameters": job_id,
        },
        "CancelEvaluation": {
            "operationId": "cancel_evaluation_api_library_evaluations__evaluation_id__delete",
            "parameters": job_id,
        },
    }


@router.post(
    "/evaluations",
    status_code=202,
    response_model=EvaluationOut,
    summary="Start evaluating a library of demonstrations over the workspace",
    description=(
        "For each region of the grid, `instances_per_region` seeded instances (containers "
        "near the given ones, the passive uniform in the region) are planned from the "
        "library and by each recording alone, with every check; when done, `coverage` holds "
        "per region the passes, the estimate and a one-sided lower confidence bound, the "
        "recordings that cover it, and where to record the next demonstration. Runs in the "
        "planning pool in the background (one worker is left for plans); follow `Location`. "
        f"At most {MAX_REGION_SIDE} × {MAX_REGION_SIDE} regions, {MAX_INSTANCES_PER_REGION} "
        f"instances per region, {MAX_LIBRARY} demonstrations, EVALUATION_MAX_INSTANCES in "
        "all (1024 by default; 422 beyond); 503 when the pool is full or "
        "`MAX_EVALUATIONS` evaluations are running; a library of mixed task kinds is a 422. "
        "Nothing is stored: evaluations are gone after a restart."
    ),
    dependencies=[Depends(require_json)],
    responses={202: {"links": _links()}, **ERRORS(400, 401, 403, 404, 413, 415, 422, 503)},
)
async def start_evaluation(
    body: EvaluationIn, service: ServiceDep, response: Response
) -> EvaluationOut:
    request = EvaluationRequest(
        demonstration_ids=tuple(body.demonstration_ids),
        primary=container_from_spec(body.primary),
        passive=container_from_spec(body.passive),
        regions=(body.regions.nx, body.regions.ny),
        instances_per_region=body.instances_per_region,
        seed=body.seed,
        confidence=body.confidence,
        bound=body.bound,
        budget=budget_of(body.budget),
        method=body.method,
        size_spread=body.size_spread,
        yaw_range_deg=(float(body.yaw_range_deg[0]), float(body.yaw_range_deg[1])),
    )
    job = await asyncio.to_thread(service.evaluations.start, request)
    response.headers["Location"] = f"/api/library/evaluations/{job.id}"
    return _evaluation_out(job)


@router.get(
    "/evaluations/{evaluation_id:int}",
    response_model=EvaluationOut,
    summary="A library evaluation: status, progress, and its coverage when done",
    responses=ERRORS(404, 422),
)
def get_evaluation(evaluation_id: JobIdPath, service: ServiceDep) -> EvaluationOut:
    job = service.evaluations.get(evaluation_id)
    return _evaluation_out(job)


@router.delete(
    "/evaluations/{evaluation_id:int}",
    response_model=EvaluationOut,
    summary="Cancel a library evaluation and forget it",
    description=(
        "A running evaluation stops (instances being planned finish and are discarded); the "
        "answer is its last state (`cancelled`, or how it had finished, with its coverage); "
        "afterwards it is gone (404)."
    ),
    responses=ERRORS(401, 403, 404, 422),
)
def cancel_evaluation(evaluation_id: JobIdPath, service: ServiceDep) -> EvaluationOut:
    job = service.evaluations.remove(evaluation_id)
    with contextlib.suppress(TimeoutError):  # its thread stops within a poll (0.2 s)
        job.wait(timeout_s=5.0)
    return _evaluation_out(job)
