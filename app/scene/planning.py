"""The scene's plans: made in the service's worker pool, kept unsaved until **Save**.

:func:`plan_unsaved` goes through the same bounded pool as ``POST /api/plans``
(:meth:`~app.service.PlanningService.submit_plans`: a full pool answers "busy" here too, a
plan past the deadline is stopped, and planning never holds the scene threads' GIL in process
mode) and returns the plan documents without storing them; :func:`save` stores them like an
API plan, marked ``source: scene``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

from app.options import PlanningOptions
from app.service import PlanningService, PlanRecord
from app.worker import PlanDocument
from planner.transfer import Method, TaskInstance

__all__ = ["SCENE_SOURCE", "document_of", "plan_unsaved", "save"]

SCENE_SOURCE = "scene"  # the ``source`` of a plan saved from the scene


def plan_unsaved(
    service: PlanningService,
    demo_id: int,
    instance: TaskInstance,
    methods: Sequence[str],
    options: PlanningOptions,
) -> list[PlanDocument]:
    """Plan ``instance`` with each method in the pool (blocking; call from a worker thread).

    Raises:
        Overloaded: The pool and its queue are full, or a worker stopped unexpectedly.
        PlanTimeout: Not done within ``settings.plan_timeout_s``.
        ResourceLimitExceeded: The worker passed its memory ceiling.
        NotFound, InvalidInputError: As :meth:`PlanningService.plan`.
    """
    parsed = tuple(Method.parse(m) for m in methods)
    return service.submit_plans(demo_id, instance, parsed, options).result()


def save(
    service: PlanningService,
    demo_id: int,
    instance: TaskInstance,
    options: PlanningOptions,
    documents: Sequence[PlanDocument],
) -> list[PlanRecord]:
    """Store plans made by :func:`plan_unsaved` (one transaction), as the API stores its own."""
    return service.store_documents(demo_id, instance, options, documents, source=SCENE_SOURCE)


def document_of(plan: PlanDocument) -> dict[str, object]:
    """The decoded plan document."""
    doc: dict[str, object] = json.loads(plan.result_json)
    return doc
