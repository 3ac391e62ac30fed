"""Many transfer plans of one demonstration at once, on a pool of worker processes.

The study, the feasibility map and benchmarks plan hundreds of instances of the same prepared
demonstration. :class:`BatchPlanner` starts its processes once (each loads the arm model and
receives the prepared demonstration once), then plans instances in chunks and returns the
reports in input order. Each plan is exactly what :func:`planner.transfer.plan_transfer`
returns in this process; only the wall time differs.
"""

from __future__ import annotations

import importlib
import multiprocessing as mp
import os
from collections.abc import Sequence
from types import TracebackType
from typing import Any

from planner import cavity
from planner.errors import InvalidInputError, PlannerError
from planner.resolved_rate import warm_up
from planner.robot import load_left_arm
from planner.transfer import (
    Method,
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
)

__all__ = ["BatchPlanner", "plan_reports"]

# Instances sent to a worker at a time: large enough that the pickling round trip (~0.1 ms)
# is small against the plans (~1–10 ms each), small enough to balance the workers.
_CHUNK = 8

_STATE: tuple[PreparedDemonstration, TransferOptions] | None = None


def _init(prepared: PreparedDemonstration, options: TransferOptions) -> None:
    global _STATE
    _STATE = (prepared, options)
    load_left_arm()
    # What the first plans would otherwise load, at pool start: the resolved-rate kernels and
    # the cavity kernel (numba loads them on first call; a container's first FCL query
    # builds its cavity), and scipy.optimize, imported by the rim radius of a squarish
    # container (~0.5 s, most of a 300-plan batch's first chunk).
    warm_up()
    cavity.warm_up()
    importlib.import_module("scipy.optimize")


def _plan_chunk(jobs: list[tuple[TaskInstance, Method]]) -> list[PlanReport | PlannerError]:
    if _STATE is None:
        raise RuntimeError("batch worker not initialised")
    prepared, options = _STATE
    return [_plan_one(prepared, options, instance, method) for instance, method in jobs]


def _plan_one(
    prepared: PreparedDemonstration,
    options: TransferOptions,
    instance: TaskInstance,
    method: Method,
) -> PlanReport | PlannerError:
    try:
        return plan_transfer(prepared, instance, method, options).report
    except PlannerError as exc:  # a refused instance is a result, not a crash of the batch
        return exc


class BatchPlanner:
    """A pool of ``workers`` processes planning instances of one prepared demonstration.

    Use as a context manager; ``workers == 1`` plans in this process (no pool).

    Args:
        prepared: The demonstration, prepared once by the caller.
        options: Transfer options of every plan.
        workers: Processes (default: the CPUs of this machine).
    """

    def __init__(
        self,
        prepared: PreparedDemonstration,
        options: TransferOptions | None = None,
        workers: int | None = None,
    ) -> None:
        self.prepared = prepared
        self.options = options or TransferOptions()
        self.workers = workers or os.cpu_count() or 1
        if self.workers < 1:
            raise InvalidInputError(f"workers must be ≥ 1, got {self.workers}")
        self._pool: Any = None

    def __enter__(self) -> BatchPlanner:
        if self.workers > 1:
            # spawn: no inherited threads or locks (the server and tqdm run threads).
            context = mp.get_context("spawn")
            self._pool = context.Pool(
                self.workers, initializer=_init, initargs=(self.prepared, self.options)
            )
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._pool is not None:
            self._pool.terminate() if exc_type is not None else self._pool.close()
            self._pool.join()
            self._pool = None

    def plan(
        self, instances: Sequence[TaskInstance], method: Method | str = Method.CFRAME
    ) -> list[PlanReport | PlannerError]:
        """The report of each instance's plan (input order), or the planner error it raised."""
        m = Method.parse(method)
        jobs = [(instance, m) for instance in instances]
        if self._pool is None:
            return [_plan_one(self.prepared, self.options, i, mm) for i, mm in jobs]
        chunks = [jobs[i : i + _CHUNK] for i in range(0, len(jobs), _CHUNK)]
        return [r for chunk in self._pool.map(_plan_chunk, chunks) for r in chunk]


def plan_reports(
    prepared: PreparedDemonstration,
    instances: Sequence[TaskInstance],
    method: Method | str = Method.CFRAME,
    options: TransferOptions | None = None,
    workers: int | None = None,
) -> list[PlanReport | PlannerError]:
    """One-shot :meth:`BatchPlanner.plan` (the pool is started and stopped here)."""
    with BatchPlanner(prepared, options, workers) as planner:
        return planner.plan(instances, method)
