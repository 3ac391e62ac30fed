"""The worker-process side of a library evaluation: its entry points, run by the pool's
processes (:mod:`app.worker`'s cached preparations and arm), one unit (region, index) at a
time (:mod:`app.service.evaluations` submits them)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from app import worker
from planner.library import DemonstrationLibrary
from planner.library.config import EvaluationConfig
from planner.library.evaluate import LibraryWorker
from planner.library.results import InstanceRow
from planner.transfer import PreparedDemonstration

__all__ = ["check_kinds", "kinds_in_process", "units_in_process"]


def check_kinds(library: Sequence[PreparedDemonstration]) -> None:
    """Raise ``MixedTaskKindsError`` for a library of mixed task kinds."""
    DemonstrationLibrary.of(library)  # MixedTaskKindsError names the kinds


def kinds_in_process(demo_ids: tuple[int, ...]) -> None:
    """Worker-process entry point: raise ``MixedTaskKindsError`` for a library of mixed
    task kinds (the preparations stay cached for the units)."""
    check_kinds([worker._load_prepared(i) for i in demo_ids])


# One LibraryWorker per evaluation config in each worker process (the last few).
_workers: dict[str, LibraryWorker] = {}
_MAX_CACHED_WORKERS = 2


def _library_worker(
    config: EvaluationConfig, library: Callable[[], DemonstrationLibrary], arm: Any
) -> LibraryWorker:
    key = config.digest()
    cached = _workers.get(key)
    if cached is None:
        while len(_workers) >= _MAX_CACHED_WORKERS:
            _workers.pop(next(iter(_workers)))
        cached = _workers[key] = LibraryWorker(config, {}, library(), arm)
    return cached


def units_in_process(
    config: EvaluationConfig, demo_ids: tuple[int, ...], keys: list[tuple[int, int]]
) -> list[InstanceRow]:
    """Worker-process entry point: the rows of units ``keys`` (region, index)."""
    lib = lambda: DemonstrationLibrary.of(worker._load_prepared(i) for i in demo_ids)  # noqa: E731
    runner = _library_worker(config, lib, worker._arm)
    return [runner.run(k) for k in keys]
