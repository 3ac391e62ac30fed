"""Run (or continue) a study: the protocol's resampling loop on a backend, into the store.

Every configured method plans every instance. When any method fails kinematically (does
not reach every guiding pose within the joint limits) the instance is *resampled* — same
group, index and n, a new draw — up to ``max_attempts`` times. The rows of every attempt are
kept (``attempt`` column); only the attempt where all methods reached the goal has
``counted = true``. An instance whose attempts are all exhausted has no counted row. Each
demonstration × variant runs this protocol on its own.

Backends: ``"local"`` (this machine's processes, :mod:`planner.study.pool`) and ``"ray"``
(:mod:`planner.study.ray_backend`). Both run the same worker code on the same units, so a
config gives the same rows with either; resuming, Ctrl-C and the progress bar are the
runner's and behave the same.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from planner.demonstration import read_demonstration
from planner.errors import InvalidInputError
from planner.study.config import Study
from planner.study.drive import (
    BACKENDS,
    Backend,
    check_backend_args,
    drive,
    make_backend,
    open_session,
)
from planner.study.results import ResultsStore

if TYPE_CHECKING:  # Ray is optional: imported only for --backend ray
    from planner.study.ray_backend import RaySession

__all__ = ["BACKENDS", "RunSummary", "run_experiment"]


@dataclass(frozen=True)
class RunSummary:
    """What one call of :func:`run_experiment` did.

    Attributes:
        results_path: The results CSV.
        total_instances: Units (demonstration × variant × instance) in the config.
        already_done: Units found complete in the file before this run.
        written: Units this run wrote.
        plans: Rows this run wrote (one per plan).
        wall_s: Wall time of this run, worker start-up included [s].
        workers: Processes or actors used.
        backend: ``"local"`` or ``"ray"``.
        interrupted: Stopped by Ctrl-C / SIGTERM before finishing.
        dropped_rows: Rows of a torn last instance removed on resume.
    """

    results_path: Path
    total_instances: int
    already_done: int
    written: int
    plans: int
    wall_s: float
    workers: int
    backend: str
    interrupted: bool
    dropped_rows: int

    @property
    def complete(self) -> bool:
        return self.already_done + self.written == self.total_instances

    @property
    def plans_per_s(self) -> float:
        return self.plans / self.wall_s if self.wall_s > 0 else float("nan")


def run_experiment(
    study: Study,
    results_path: str | Path,
    workers: int | None = None,
    resume: bool = True,
    progress: bool = True,
    stop_after: int | None = None,
    backend: str = "local",
    address: str | None = None,
) -> RunSummary:
    """Run (or continue) the study, writing rows to ``results_path`` as instances finish.

    Args:
        study: The study (:func:`~planner.study.config.load_study`).
        results_path: CSV to write; its metadata goes beside it.
        workers: Processes or actors (default: every CPU of this machine or the cluster);
            1 with the local backend plans in this process.
        resume: Continue an existing file made with the same config (skipping complete
            instances); ``False`` overwrites it.
        progress: Show a tqdm bar with ETA on stderr.
        stop_after: Stop after this many new instances (smoke runs and tests).
        backend: ``"local"`` (process pool) or ``"ray"``.
        address: Ray cluster to join (``ray`` only; default: start a local one).

    Returns:
        What was done; ``interrupted`` is true after Ctrl-C / SIGTERM (the file is kept and a
        later call resumes it).

    Raises:
        ResultsConfigMismatchError: ``resume`` and the file was made with another config.
        ResultsFileError: ``resume`` and the file is damaged or lacks metadata.
        BackendError: Unknown backend, or Ray missing or unreachable.
    """
    path = Path(results_path)
    check_backend_args(backend, workers, address)
    if stop_after is not None and stop_after < 0:
        raise InvalidInputError(f"stop_after must be ≥ 0, got {stop_after}")
    session = open_session(backend, address)  # joined before any file is written
    try:
        return _run(study, path, workers, resume, progress, stop_after, backend, address, session)
    finally:
        if session is not None:
            session.close()


def _run(
    study: Study,
    path: Path,
    workers: int | None,
    resume: bool,
    progress: bool,
    stop_after: int | None,
    backend: str,
    address: str | None,
    session: RaySession | None,
) -> RunSummary:
    all_keys = study.instance_keys()
    started = time.perf_counter()
    store = ResultsStore(path, study, resume, {"backend": backend, "workers": workers or 0})
    already = len(store.done)
    todo = [key for key in all_keys if key not in store.done]
    if stop_after is not None:
        todo = todo[:stop_after]

    def start() -> Backend:
        needed = {key.demonstration for key in todo}
        demos = {
            d.name: read_demonstration(d.folder) for d in study.demonstrations if d.name in needed
        }
        runner = make_backend(backend, study.config, demos, workers, session, len(todo))
        store.session["workers"] = runner.workers
        return runner

    state = "crashed"
    try:
        state = drive(
            start,
            todo,
            store.append,
            total=len(all_keys),
            initial=already,
            desc=study.name,
            progress=progress,
            postfix=lambda elapsed: {"plans_per_s": f"{store.session['plans'] / elapsed:.1f}"},
        )
    finally:
        store.close(state)
    interrupted = state == "interrupted"
    summary = RunSummary(
        results_path=path,
        total_instances=len(all_keys),
        already_done=already,
        written=int(store.session["instances"]),
        plans=int(store.session["plans"]),
        wall_s=time.perf_counter() - started,
        workers=int(store.session["workers"]),
        backend=backend,
        interrupted=interrupted,
        dropped_rows=store.dropped_rows,
    )
    if interrupted:
        where = f" {study.source}" if study.source else " CONFIG"
        flags = " --backend ray" + (f" --address {address}" if address else "")
        print(
            f"\nInterrupted: {already + summary.written} of {len(all_keys)} instances are saved "
            f"in {path}. Resume with:\n  motion-transfer experiment run{where} --out {path}"
            + (flags if backend == "ray" else ""),
            file=sys.stderr,
        )
    return summary
