"""The feasibility map on the service's worker pool: one job per map, cancellable, with
progress, for the scene's map toggle and ``POST /api/feasibility``.

A job is refused at once when the pool is full (:class:`~app.errors.Overloaded`, a 503, like
a plan); it then submits its cells in chunks as the pool's background work of its ``owner``
(the client; each chunk has the plan deadline): chunks never take a plan's place in the queue
and start only when no plan waits, so plans submitted meanwhile wait for the chunks already
running at most (≤ :data:`MAX_CHUNK_CELLS` cells each); one owner's maps together have at most
``settings.workers`` chunks admitted, and a chunk refused for that waits its turn. A cancelled
job (its client went away) stops within :data:`~app.service.pooled.RETRY_WHEN_BUSY_S`; its
queued chunks are dropped and the running ones finish. Cells are
planned by :func:`planner.feasibility.plan_cell`, in worker processes
(:func:`cells_in_process`) or threads, exactly as :func:`planner.feasibility.feasibility_map`
would plan them in one loop. Nothing is stored.
"""

from __future__ import annotations

import concurrent.futures
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app import worker
from app.errors import Overloaded
from app.options import PlanningOptions
from app.service import DEFAULT_OPTIONS, PlanningService, check_request, thread_arm
from app.service.pooled import run_units
from planner.containers import Container
from planner.errors import InvalidInputError, PlannerError
from planner.feasibility import DEFAULT_GRID, Cell, grid_positions, plan_cell
from planner.tasks import TaskKind
from planner.tasks.rules import rules_for
from planner.tools import Tool
from planner.transfer import Method, TaskInstance

__all__ = ["FeasibilityJob", "FeasibilityRequest", "cells_in_process", "start_feasibility"]

MAX_CHUNK_CELLS = 10


@dataclass(frozen=True)
class FeasibilityRequest:
    """What a map is computed for.

    Attributes:
        demonstration_id: Demonstration transferred from.
        primary: Held container.
        passive: Receiving container, moved over the grid.
        yaw: Passive yaw in every cell [rad].
        method: ``"cframe"`` or ``"baseline"``.
        grid: Cells along x and y over the passive's workspace.
        options: Planning options of every cell.
        q_start: Start configuration (7,) [rad]; ``None``: the demonstration's.
        task: The task kind the request declares (``None``: the demonstration's own).
        tool: A scoop's tool in every cell (``None``: the demonstration's).
    """

    demonstration_id: int
    primary: Container
    passive: Container
    yaw: float
    method: str
    grid: tuple[int, int] = DEFAULT_GRID
    options: PlanningOptions = DEFAULT_OPTIONS
    q_start: np.ndarray | None = None
    task: TaskKind | None = None
    tool: Tool | None = None


def _plan_cells(
    prepared: object, request: FeasibilityRequest, positions: np.ndarray, arm: object
) -> list[Cell]:
    transfer = request.options.transfer_options()
    return [
        plan_cell(
            prepared,  # type: ignore[arg-type]
            request.primary,
            request.passive,
            float(x),
            float(y),
            request.yaw,
            request.method,
            transfer,
            arm,  # type: ignore[arg-type]
            request.q_start,
            request.tool,
        )
        for x, y in positions
    ]


def cells_in_process(request: FeasibilityRequest, positions: np.ndarray) -> list[Cell]:
    """Worker-process entry point: plan the cells at ``positions`` (N, 2) [m]."""
    # The worker process's own cache of prepared demonstrations and its arm model.
    prepared = worker._load_prepared(request.demonstration_id, request.task)
    return _plan_cells(prepared, request, positions, worker._arm)


class FeasibilityJob:
    """A map being computed; see :func:`start_feasibility`.

    Attributes:
        request: What it computes.
        owner: Who asked (one owner's maps share one part of the pool).
        total: Cells of the grid.
    """

    def __init__(
        self,
        service: PlanningService,
        request: FeasibilityRequest,
        on_cell: Callable[[Cell], None] | None = None,
        owner: str = "local",
    ) -> None:
        self.request = request
        self.owner = owner
        self._service = service
        self._positions = grid_positions(*request.grid)
        self.total = len(self._positions)
        self._on_cell = on_cell
        self._lock = threading.Lock()
        self._cells: list[Cell] = []
        self._cancelled = threading.Event()
        self._done = threading.Event()
        # Resolved (with None) when the job ends, for event-loop waiters.
        self.finished: concurrent.futures.Future[None] = concurrent.futures.Future()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="feasibility", daemon=True)

    @property
    def cells(self) -> list[Cell]:
        """The cells done so far, in the order they finished."""
        with self._lock:
            return list(self._cells)

    @property
    def done(self) -> bool:
        return self._done.is_set()

    @property
    def cancelled(self) -> bool:
        return self._cancelled.is_set()

    def cancel(self) -> None:
        """Stop: queued chunks are dropped, running ones finish and are discarded."""
        self._cancelled.set()

    def wait_done(self, timeout_s: float | None = None) -> bool:
        """Whether it ended (done, cancelled or failed) within ``timeout_s`` [s] (``None``:
        until it does); cheaper than :meth:`wait`, which sorts the cells."""
        return self._done.wait(timeout_s)

    def wait(self, timeout_s: float | None = None) -> list[Cell]:
        """The cells in grid order, once done (raises what the computation raised).

        Raises:
            TimeoutError: Not done within ``timeout_s``.
        """
        if not self._done.wait(timeout_s):
            raise TimeoutError(f"the feasibility map was not done within {timeout_s} s")
        if self._error is not None:
            raise self._error
        index = {(float(x), float(y)): i for i, (x, y) in enumerate(self._positions)}
        return sorted(self.cells, key=lambda c: index[(c.x, c.y)])

    def _submit(self, positions: np.ndarray) -> concurrent.futures.Future[list[Cell]]:
        """A chunk in the pool (raises :class:`Overloaded` when the pool is full)."""
        svc = self._service
        if svc.settings.executor == "process":
            return svc.pool.submit(cells_in_process, self.request, positions, background=self.owner)
        return svc.pool.submit(
            lambda: _plan_cells(
                svc.catalogue.prepared(self.request.demonstration_id, self.request.task),
                self.request,
                positions,
                thread_arm(),
            ),
            background=self.owner,
        )

    def _run(self) -> None:
        svc = self._service
        size = max(1, min(MAX_CHUNK_CELLS, self.total // (4 * svc.settings.workers)))
        chunks = [self._positions[i : i + size] for i in range(0, self.total, size)]

        def take(cells: list[Cell]) -> None:
            for cell in cells:
                with self._lock:
                    self._cells.append(cell)
                if self._on_cell is not None and not self._cancelled.is_set():
                    self._on_cell(cell)

        try:
            run_units(chunks, self._submit, take, svc.pool, self._cancelled, svc.settings.workers)
        except (RuntimeError, PlannerError) as exc:  # RuntimeError: the pool shut down
            self._error = (
                exc
                if isinstance(exc, PlannerError)
                else Overloaded("the server is shutting down", svc.settings.retry_after_s)
            )
        except BaseException as exc:  # a bug: handed to the waiter, who logs it
            self._error = exc
        finally:
            self._done.set()
            self.finished.set_result(None)


def _check(service: PlanningService, request: FeasibilityRequest) -> None:
    service.catalogue.require(request.demonstration_id)  # NotFound
    Method.parse(request.method)
    if not math.isfinite(request.yaw):
        raise InvalidInputError(f"yaw must be a finite number of radians, got {request.yaw!r}")
    first = grid_positions(*request.grid)[0]  # raises on a bad grid
    # The request checks of a plan (threshold, on the table), on the grid's first cell.
    instance = TaskInstance.on_table(
        request.primary, request.passive, float(first[0]), float(first[1]), request.yaw
    )
    check_request(instance, request.options)
    prepared = service.catalogue.prepared(request.demonstration_id, request.task)
    if prepared.warnings and not request.options.allow_non_pour:
        raise rules_for(prepared.kind).refusal_error(prepared)


def start_feasibility(
    service: PlanningService,
    request: FeasibilityRequest,
    on_cell: Callable[[Cell], None] | None = None,
    owner: str = "local",
) -> FeasibilityJob:
    """Check the request, take a pool slot and start computing the map in the background.

    ``on_cell`` is called (from a background thread) with each cell as it is done; ``owner``
    names the client (e.g. its address), whose maps share one part of the pool.

    Raises:
        NotFound: Unknown demonstration.
        InvalidInputError: Bad method, yaw, grid or threshold.
        WrongTaskError: The demonstration is not its task (a pour, a scoop), or does not say
            which (unless ``allow_non_pour``).
        Overloaded: The pool and its queue are full.
    """
    _check(service, request)
    service.pool.check_room()
    job = FeasibilityJob(service, request, on_cell, owner)
    job._thread.start()
    return job
