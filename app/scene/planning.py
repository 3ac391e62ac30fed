"""The scene's plans: made in the service's worker pool, kept unsaved until **Save**.

A plan of the scene is a :class:`~app.service.PlanJob`: of one demonstration
(:func:`plan_job`), or of "any recording" — every stored recording of the task's kind as one
library (:func:`library_job`, :func:`planner.library.plan_from_library`: ranked, tried within
a budget), whose documents name the recording each plan used. :func:`plan_unsaved` goes
through the same bounded pool as ``POST /api/plans`` (:meth:`~app.service.PlanningService.
submit`: a full pool answers "busy" here too, a plan past the deadline is stopped, and
planning never holds the scene threads' GIL in process mode) and returns the plan documents
without storing them; :func:`save` stores them like an API plan (a library plan under the
recording it used), marked ``source: scene``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

from app.options import PlanningOptions
from app.service import PlanJob, PlanningService, PlanRecord
from app.worker import PlanDocument
from planner.transfer import Method, TaskInstance

__all__ = [
    "SCENE_SOURCE",
    "document_of",
    "library_ids",
    "library_job",
    "plan_job",
    "plan_unsaved",
    "save",
]

SCENE_SOURCE = "scene"  # the ``source`` of a plan saved from the scene


def plan_job(
    demo_id: int, instance: TaskInstance, methods: Sequence[str], options: PlanningOptions
) -> PlanJob:
    """The job of one demonstration, one plan per method."""
    return PlanJob(demo_id, instance, tuple(Method.parse(m) for m in methods), options)


def library_ids(service: PlanningService, task: str) -> dict[str, int]:
    """Every stored recording of task kind ``task``, name → id (each one prepared)."""
    return {
        r.name: r.id
        for r in service.list_demonstrations()
        if service.prepared(r.id).kind.value == task
    }


def library_job(
    ids: Sequence[int], instance: TaskInstance, methods: Sequence[str], options: PlanningOptions
) -> PlanJob:
    """The job of the library of recordings ``ids`` (one task kind), one plan per method.

    Raises:
        InvalidInputError: No ids.
    """
    return PlanJob.of_library(ids, instance, tuple(Method.parse(m) for m in methods), options)


def plan_unsaved(service: PlanningService, job: PlanJob) -> list[PlanDocument]:
    """The plan documents of ``job`` from the pool (blocking; call from a worker thread).

    Raises:
        Overloaded: The pool and its queue are full, or a worker stopped unexpectedly.
        PlanTimeout: Not done within ``settings.plan_timeout_s``.
        ResourceLimitExceeded: The worker passed its memory ceiling.
        NotFound, InvalidInputError: As :meth:`PlanningService.plan`; a library whose every
            recording the planner refused, or of mixed kinds, as the planner says.
    """
    return service.submit(job).result()


def save(
    service: PlanningService, job: PlanJob, documents: Sequence[PlanDocument]
) -> list[PlanRecord]:
    """Store plans made by :func:`plan_unsaved` (one transaction), as the API stores its own."""
    return service.store_job(job, documents, source=SCENE_SOURCE)


def document_of(plan: PlanDocument) -> dict[str, object]:
    """The decoded plan document."""
    doc: dict[str, object] = json.loads(plan.result_json)
    return doc
