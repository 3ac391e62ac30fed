"""The scene's plans: made in the service's worker pool, kept unsaved until **Save**.

:func:`plan_unsaved` takes the same admission slot and pool as ``POST /api/plans`` (so a full
pool answers "busy" here too, and planning never holds the scene's threads' GIL in process
mode) and returns the plan documents without storing them; :func:`save` stores them like an
API plan. Uses the service's pooled path (``_check_request``, ``_admit``, ``_submit``,
``_release``, ``_store``); once the service offers ``plan(..., store=False)`` and
``save_plan``, these two functions are where to switch.
"""

from __future__ import annotations

import concurrent.futures
import json
from collections.abc import Sequence

from app.errors import Overloaded, PlanTimeout
from app.options import PlanningOptions
from app.service import PlanningService, PlanRecord
from app.worker import PlanDocument
from planner.transfer import Method, TaskInstance

__all__ = ["document_of", "plan_unsaved", "save"]


def plan_unsaved(
    service: PlanningService,
    demo_id: int,
    instance: TaskInstance,
    methods: Sequence[str],
    options: PlanningOptions,
) -> list[PlanDocument]:
    """Plan ``instance`` with each method in the pool (blocking; call from a worker thread).

    Raises:
        Overloaded: The pool and its queue are full.
        PlanTimeout: Not done within ``settings.plan_timeout_s``.
        NotFound, InvalidInputError: As :meth:`PlanningService.plan`.
    """
    service._check_request(instance, options)
    service.get_demonstration(demo_id)  # NotFound before taking a slot
    service._admit()
    try:
        future = service._submit(
            demo_id, instance, tuple(Method.parse(m) for m in methods), options
        )
    except (RuntimeError, concurrent.futures.BrokenExecutor):
        service._release()
        raise Overloaded(
            "the planning pool is restarting; retry", service.settings.retry_after_s
        ) from None
    future.add_done_callback(service._release)
    try:
        return future.result(timeout=service.settings.plan_timeout_s)
    except concurrent.futures.TimeoutError:
        raise PlanTimeout(
            f"planning took longer than {service.settings.plan_timeout_s:g} s; try again",
            service.settings.retry_after_s,
        ) from None
    except concurrent.futures.BrokenExecutor:
        raise Overloaded(
            "a planning worker stopped unexpectedly; retry", service.settings.retry_after_s
        ) from None


def save(
    service: PlanningService,
    demo_id: int,
    instance: TaskInstance,
    options: PlanningOptions,
    documents: Sequence[PlanDocument],
) -> list[PlanRecord]:
    """Store plans made by :func:`plan_unsaved` (one transaction), as the API stores its own."""
    return service._store(demo_id, instance, options, list(documents), request=None)


def document_of(plan: PlanDocument) -> dict[str, object]:
    """The decoded plan document."""
    doc: dict[str, object] = json.loads(plan.result_json)
    return doc
