"""Evaluate a library over the workspace: every region's instances planned from the library
with every check, on the study's backends (a local process pool or Ray), resumable.

Each unit is one instance (region, index): the library plan
(:func:`~planner.library.plan.plan_from_library`) and every recording on its own, so the
coverage of any sub-library follows from the rows (:mod:`planner.library.selection`).
A recording's library attempt is reused as its own result when its candidate search ran in
full; the others are planned here. Rows go to ``OUT/rows.jsonl`` as they finish
(:class:`~planner.library.results.RowStore`): Ctrl-C or ``kill`` keeps the finished ones and
the same command resumes; the progress bar, the pool and the Ray actors are the study's
(:mod:`planner.study.drive`).
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from planner.demonstration import Demonstration, read_demonstration
from planner.errors import PlannerError
from planner.library.config import EvaluationConfig
from planner.library.errors import LibraryError, NoLibraryPlanError
from planner.library.library import DemonstrationLibrary
from planner.library.outcomes import AttemptOutcome, FailureKind, failure_kind
from planner.library.plan import LibraryPlan, plan_from_library
from planner.library.ranking import rank_demonstrations
from planner.library.results import InstanceRow, RecordingResult, RowStore
from planner.library.sampling import RegionInstance
from planner.robot import BaxterLeftArm, load_left_arm
from planner.study.drive import Backend, check_backend_args, drive, make_backend, open_session
from planner.transfer import PlanReport, TransferOptions, plan_transfer, prepare_demonstration

__all__ = ["ROWS_FILE", "EvaluationRun", "LibraryWorker", "run_evaluation"]

ROWS_FILE = "rows.jsonl"


def _dims(c: object) -> tuple[float, float, float, float]:
    return (c.a, c.b, c.n, c.h)  # type: ignore[attr-defined]


class LibraryWorker:
    """Plans instances of one evaluation; the same code in this process, a pool or Ray.

    Args:
        config: The evaluation.
        demonstrations: Name → demonstration (read once by the driver); each is prepared
            the first time this worker needs it.
        library: The library already prepared (e.g. from a server worker's cache; its names
            must be ``config.names``); ``demonstrations`` is then not used.
        arm: The arm model of the calling thread (default: the process's).
    """

    def __init__(
        self,
        config: EvaluationConfig,
        demonstrations: Mapping[str, Demonstration],
        library: DemonstrationLibrary | None = None,
        arm: BaxterLeftArm | None = None,
    ):
        self.config = config
        self.demonstrations = dict(demonstrations)
        self.arm = arm or load_left_arm()
        self.options = TransferOptions()
        if library is not None and library.names != config.names:
            raise LibraryError(
                f"the prepared library {library.names} is not the evaluation's {config.names}"
            )
        self._library = library

    @property
    def library(self) -> DemonstrationLibrary:
        if self._library is None:
            self._library = DemonstrationLibrary.of(
                prepare_demonstration(self.demonstrations[name], self.options, self.arm)
                for name in self.config.names
            )
        return self._library

    def _alone(self, name: str, s: RegionInstance) -> PlanReport | None:
        """The report of recording ``name`` on its own (``None`` when the planner refuses)."""
        try:
            return plan_transfer(
                self.library.get(name), s.task(), self.config.method, self.options, self.arm
            ).report
        except PlannerError:
            return None

    def run(self, key: tuple[int, int]) -> InstanceRow:
        """The row of instance ``key`` = (region, index)."""
        region, index = key
        started = time.perf_counter()
        c = self.config
        s = c.distribution.sample(c.seed, c.grid.region(region), index)
        try:
            task = s.task()
            lp: LibraryPlan | None = plan_from_library(
                self.library, task, c.method, self.options, c.budget, arm=self.arm
            )
        except NoLibraryPlanError:
            lp = None
        except Exception as exc:
            raise RuntimeError(
                f"library evaluation, region {region}, instance {index} (seed {c.seed}) "
                f"crashed:\n{traceback.format_exc()}"
            ) from exc
        ranks = {r.name: r.rank for r in rank_demonstrations(self.library, task)}
        full = self.options.max_candidates
        plans = lp.plans_computed if lp is not None else 0
        recordings = []
        for name in c.names:
            attempt = (
                next((a for a in lp.attempts if a.demonstration == name), None) if lp else None
            )
            if attempt is not None and attempt.outcome is AttemptOutcome.ERROR:
                report = None
            elif (
                attempt is not None
                and attempt.report is not None
                and attempt.max_candidates == full
            ):
                report = attempt.report  # its candidate search ran in full: the same plan
            else:
                report = self._alone(name, s)
                plans += report.candidates_tried if report is not None else 0
            kind = failure_kind(report)
            candidates = report.candidates_tried if report is not None else 0
            recordings.append(
                RecordingResult(name, ranks[name], kind is FailureKind.NONE, kind.value, candidates)
            )
        return InstanceRow(
            region=region,
            index=index,
            x_m=s.x_m,
            y_m=s.y_m,
            yaw_rad=s.yaw_rad,
            primary=_dims(s.primary),
            passive=_dims(s.passive),
            library_demonstration=lp.demonstration if lp else "",
            library_passed=bool(lp and lp.passed),
            library_failure=failure_kind(lp.plan.report if lp else None).value,
            library_tried=tuple(a.demonstration for a in lp.tried) if lp else (),
            library_plans=lp.plans_computed if lp else 0,
            recordings=tuple(recordings),
            plans_computed=plans,
            time_s=time.perf_counter() - started,
        )


@dataclass(frozen=True)
class EvaluationRun:
    """What one call of :func:`run_evaluation` did.

    Attributes:
        rows_path: The rows file.
        total: Instances of the evaluation.
        already_done: Found complete before this run.
        written: Written by this run.
        wall_s: Wall time of this run [s].
        total_wall_s: Wall time of every session of the rows file [s].
        workers: Processes or actors used.
        backend: ``"local"`` or ``"ray"``.
        interrupted: Stopped by Ctrl-C / SIGTERM before finishing.
    """

    rows_path: Path
    total: int
    already_done: int
    written: int
    wall_s: float
    total_wall_s: float
    workers: int
    backend: str
    interrupted: bool

    @property
    def complete(self) -> bool:
        return self.already_done + self.written == self.total


def run_evaluation(
    config: EvaluationConfig,
    out_dir: str | Path,
    workers: int | None = None,
    resume: bool = True,
    progress: bool = True,
    backend: str = "local",
    address: str | None = None,
    stop_after: int | None = None,
) -> EvaluationRun:
    """Plan every instance of ``config`` not yet in ``OUT/rows.jsonl`` (module docstring).

    Raises:
        LibraryError: A recording of mixed task kind, or a bad ``stop_after``.
        DemonstrationFormatError: A recording that cannot be read.
        ResultsConfigMismatchError: ``resume`` and the rows were made with another config.
        BackendError: Unknown backend, or Ray missing or unreachable.
    """
    check_backend_args(backend, workers, address)
    if stop_after is not None and stop_after < 0:
        raise LibraryError(f"stop_after must be ≥ 0, got {stop_after}")
    path = Path(out_dir) / ROWS_FILE
    session = open_session(backend, address)
    started = time.perf_counter()
    try:
        store = RowStore(path, config, resume, {"backend": backend, "workers": workers or 0})
        already = len(store.done)
        todo = [k for k in config.keys if k not in store.done]
        if stop_after is not None:
            todo = todo[:stop_after]

        def start() -> Backend:
            demos = {d.name: read_demonstration(d.folder) for d in config.demonstrations}
            runner = make_backend(
                backend, config, demos, workers, session, len(todo), LibraryWorker
            )
            store.session["workers"] = runner.workers
            return runner

        state = "crashed"
        try:
            if todo:  # bad recordings (unreadable, of mixed kinds) fail here, not in a worker
                DemonstrationLibrary.read([d.folder for d in config.demonstrations])
            state = drive(
                start,
                todo,
                store.append,
                total=len(config.keys),
                initial=already,
                desc=config.name,
                progress=progress,
                postfix=lambda t: {"plans_per_s": f"{store.session['plans'] / t:.1f}"},
            )
        finally:
            store.close(state)
    finally:
        if session is not None:
            session.close()
    return EvaluationRun(
        rows_path=path,
        total=len(config.keys),
        already_done=already,
        written=int(store.session["instances"]),
        wall_s=time.perf_counter() - started,
        total_wall_s=store.wall_s,
        workers=int(store.session["workers"]),
        backend=backend,
        interrupted=state == "interrupted",
    )
