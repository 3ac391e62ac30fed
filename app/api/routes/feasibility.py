"""The feasibility map: where on the table a transfer works (``POST /api/feasibility``)."""

from __future__ import annotations

import asyncio
import dataclasses
import math
import time
from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, Depends, Request, Response
from pydantic import ConfigDict, Field

from app.api.convert import container_from_spec, planning_options, tool_from_spec
from app.api.deps import ERRORS, ServiceDep, require_json
from app.api.schemas import (
    ContainerSpec,
    JsonInt,
    MethodName,
    PassiveYaw,
    PlanOptions,
    PlanReportOut,
    TaskName,
    ToolIn,
    _Request,
    _Response,
)
from app.errors import PlanTimeout
from app.feasibility import FeasibilityRequest, start_feasibility
from planner.explain import failure_reasons
from planner.export import export_refusal
from planner.feasibility import DEFAULT_GRID, MAX_GRID_SIDE, Cell, Outcome
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
from planner.tasks import TaskKind

router = APIRouter(prefix="/feasibility", tags=["feasibility"])

# A request waits for its whole map: at most 20 × 20 = 400 plans (the scene's map goes to
# MAX_GRID_SIDE, cell colours arriving as they are planned).
MAX_API_GRID_SIDE = min(20, MAX_GRID_SIDE)
# How much longer than one plan a whole map may take before the answer is a 503.
MAP_TIMEOUT_FACTOR = 4.0
# The status logged for a map whose client went away before it was done (nginx's 499).
CLIENT_CLOSED_REQUEST = 499


class GridIn(_Request):
    """Cells along x and y over the passive's workspace (x ∈ [0.706, 1.080] m, y ∈
    [−0.237, 0.783] m); each cell is planned with the passive at its centre."""

    # Bounds on the field, not in a nested Annotated: pydantic then drops them from the JSON
    # schema of a JsonInt (they would read "ge"/"le" instead of minimum/maximum).
    nx: JsonInt = Field(default=DEFAULT_GRID[0], ge=1, le=MAX_API_GRID_SIDE)
    ny: JsonInt = Field(default=DEFAULT_GRID[1], ge=1, le=MAX_API_GRID_SIDE)


class FeasibilityIn(_Request):
    """A map: the same containers, yaw and method planned with the passive in every cell."""

    # Shown by /docs and sent by a test (expects 200): demonstration 1's own containers on a
    # small grid.
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "demonstration_id": 1,
                    "primary": {"preset": "tomato_soup_can"},
                    "passive": {"preset": "bowl"},
                    "yaw": 0.0,
                    "method": "cframe",
                    "grid": {"nx": 4, "ny": 3},
                }
            ]
        }
    )

    demonstration_id: JsonInt = Field(ge=1, le=2**62)
    primary: ContainerSpec = Field(description="held container: a preset or a, b, n, h")
    passive: ContainerSpec = Field(description="receiving container: a preset or a, b, n, h")
    yaw: PassiveYaw = 0.0
    method: MethodName = "cframe"
    grid: GridIn = Field(default_factory=GridIn)
    options: PlanOptions = Field(default_factory=PlanOptions)
    q_start: list[Annotated[float, Field(ge=-math.pi, le=math.pi)]] | None = Field(
        default=None, min_length=7, max_length=7, description="start joints (7,) [rad]"
    )
    task: TaskName | None = Field(
        default=None,
        description="declare the demonstration's task (default: its own); a recording that "
        "does not show it is refused with 422",
    )
    tool: ToolIn | None = Field(
        default=None, description="scoops: the tool in every cell (default: the demonstration's)"
    )


class CellOut(_Response):
    x: float = Field(description="passive base x [m]")
    y: float = Field(description="passive base y [m]")
    outcome: Literal["passes", "fails_checks", "unreachable"] = Field(
        description="passes: every check passes (green); fails_checks: reaches every guiding "
        "pose but collides or spills (amber); unreachable: the arm cannot (red)"
    )
    reasons: list[str] = Field(description="why it does not pass, for people (empty: passes)")
    report: PlanReportOut


class GridOut(_Response):
    nx: int
    ny: int
    x_range_m: tuple[float, float]
    y_range_m: tuple[float, float]


class FeasibilityOut(_Response):
    demonstration_id: int
    method: MethodName
    yaw: float
    grid: GridOut
    counts: dict[str, int] = Field(description="cells per outcome")
    elapsed_s: float = Field(description="wall time of the whole map [s]")
    cells: list[CellOut] = Field(description="x fastest, then y")


async def _client_gone(request: Request) -> None:
    """Return once the client has disconnected (the body was read in full already)."""
    while (await request.receive())["type"] != "http.disconnect":
        pass


def cell_out(cell: Cell) -> CellOut:
    r = cell.report
    report = {
        **dataclasses.asdict(r),
        "colliding_steps": list(r.colliding_steps),
        "export_refusal": export_refusal(r),
    }
    reasons = failure_reasons(r, cell.q_last, cell.goal_index, cell.goal_count)
    return CellOut(
        x=cell.x,
        y=cell.y,
        outcome=cell.outcome.value,
        reasons=list(reasons),
        report=PlanReportOut.model_validate(report),
    )


@router.post(
    "",
    response_model=FeasibilityOut,
    summary="Plan the transfer with the passive on a grid of table positions",
    description=(
        "Each cell is one plan with the passive at the cell's centre (same containers, yaw, "
        "method and options), classified as `passes` (every check), `fails_checks` (reached "
        "but collides or spills) or `unreachable`. Computed in the planning pool (503 when it "
        "is full, or when the map takes longer than 4 × the plan timeout); nothing is stored. "
        "A 20 × 20 grid takes about 6–15 s (README)."
    ),
    dependencies=[Depends(require_json)],
    responses=ERRORS(400, 404, 413, 415, 422, 503),
)
async def feasibility(
    body: FeasibilityIn, service: ServiceDep, http_request: Request
) -> FeasibilityOut | Response:
    request = FeasibilityRequest(
        demonstration_id=body.demonstration_id,
        primary=container_from_spec(body.primary),
        passive=container_from_spec(body.passive),
        yaw=body.yaw,
        method=body.method,
        grid=(body.grid.nx, body.grid.ny),
        options=planning_options(body.options),
        q_start=None if body.q_start is None else np.asarray(body.q_start, dtype=float),
        task=None if body.task is None else TaskKind(body.task),
        tool=tool_from_spec(body.tool),
    )
    started = time.perf_counter()
    owner = "api " + (http_request.client.host if http_request.client else "unknown")
    job = await asyncio.to_thread(start_feasibility, service, request, None, owner)
    timeout_s = MAP_TIMEOUT_FACTOR * service.settings.plan_timeout_s
    gone = asyncio.ensure_future(_client_gone(http_request))
    try:
        # No thread waits for the map: a map may take minutes, the thread pool is small.
        await asyncio.wait(
            [asyncio.wrap_future(job.finished), gone],
            timeout=timeout_s,
            return_when=asyncio.FIRST_COMPLETED,
        )
        if gone.done():  # nobody waits for this map any more: stop planning it
            job.cancel()
            return Response(status_code=CLIENT_CLOSED_REQUEST)
        cells = job.wait(0)
    except (TimeoutError, PlanTimeout):  # the whole map, or one chunk of cells in the pool
        raise PlanTimeout(
            f"the map did not finish in time (at most {timeout_s:g} s for the map and "
            f"{service.settings.plan_timeout_s:g} s for each chunk of its cells); try a "
            "smaller grid",
            service.settings.retry_after_s,
        ) from None
    finally:
        job.cancel()  # done, timed out, or the client went away: plan no more cells
        gone.cancel()
    counts = {o.value: sum(c.outcome is o for c in cells) for o in Outcome}
    return FeasibilityOut(
        demonstration_id=body.demonstration_id,
        method=body.method,
        yaw=body.yaw,
        grid=GridOut(
            nx=body.grid.nx,
            ny=body.grid.ny,
            x_range_m=PASSIVE_WORKSPACE_X_M,
            y_range_m=PASSIVE_WORKSPACE_Y_M,
        ),
        counts=counts,
        elapsed_s=time.perf_counter() - started,
        cells=[cell_out(c) for c in cells],
    )
