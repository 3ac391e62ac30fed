"""A background job's units through the worker pool's admission, a few at a time: what the
feasibility map (:mod:`app.feasibility`) and the library evaluations
(:mod:`app.service.evaluations`) share.

A unit refused by a full pool (:class:`~app.errors.Overloaded`) waits its turn instead of
failing the job, so plans submitted meanwhile are admitted; the job stops submitting as soon
as it is cancelled, and units still pending then are cancelled.
"""

from __future__ import annotations

import concurrent.futures
import threading
from collections.abc import Callable, Sequence
from typing import TypeVar

from app.errors import Overloaded
from app.pool import WorkerPool

__all__ = ["RETRY_WHEN_BUSY_S", "run_units"]

U = TypeVar("U")
R = TypeVar("R")

RETRY_WHEN_BUSY_S = 0.2  # a unit refused by a full pool is submitted again after this [s]
_POLL_S = 0.2  # how often a job waiting on its units looks at its cancel flag [s]


def run_units(
    units: Sequence[U],
    submit: Callable[[U], concurrent.futures.Future[R] | None],
    on_result: Callable[[R], None],
    pool: WorkerPool,
    cancelled: threading.Event,
    max_pending: int | None = None,
) -> None:
    """Submit ``units`` in order and hand each result to ``on_result`` as it finishes.

    Args:
        units: What to compute, one pool task each.
        submit: Puts a unit in the pool; ``None`` when the job has no room for it now (it is
            tried again once a pending unit finishes). May raise :class:`Overloaded`.
        on_result: Called in this thread with each finished unit's result.
        pool: The pool (a refusal once it is closed ends the job with the error).
        cancelled: Set to stop; the call then returns without submitting more.
        max_pending: Units in flight at once, at most (``None``: as ``submit`` allows).

    Raises:
        Whatever a unit raised, and :class:`Overloaded` once the pool is closed.
    """
    todo = list(units)
    pending: set[concurrent.futures.Future[R]] = set()
    try:
        while (todo or pending) and not cancelled.is_set():
            while todo and (max_pending is None or len(pending) < max_pending):
                try:
                    future = submit(todo[0])
                except Overloaded:
                    if pool.closed:
                        raise
                    break  # the pool is busy with other requests: this unit waits
                if future is None:
                    break
                pending.add(future)
                todo.pop(0)
            if not pending:
                cancelled.wait(RETRY_WHEN_BUSY_S)
                continue
            finished, pending = concurrent.futures.wait(
                pending, timeout=_POLL_S, return_when=concurrent.futures.FIRST_COMPLETED
            )
            for future in finished:
                on_result(future.result())
    finally:
        for future in pending:
            future.cancel()
