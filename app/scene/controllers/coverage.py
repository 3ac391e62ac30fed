"""The library-coverage folder: evaluate the library of the task's kind (a job of the
service's :mod:`~app.service.evaluations`, drawn as it fills in), or open a ``coverage.json``
(uploaded, or the shipped library's); the regions on the table coloured by their lower bound,
a clicked region's figures."""

from __future__ import annotations

import contextlib
import threading
from dataclasses import replace
from pathlib import Path

from app.scene.coverage import CoverageDrawing, CoverageView, RegionView, region_markdown
from app.scene.feasibility_map import watch
from app.scene.panel import CoverageFolder
from app.scene.planning import library_ids
from app.scene.tab import Tab
from app.service import EvaluationJob, EvaluationRequest
from app.service.evaluations import MAX_LIBRARY, EvaluationStatus
from planner.data import ASSETS_DIR
from planner.errors import InvalidInputError

__all__ = ["SHIPPED_COVERAGE", "CoverageController", "bind"]

SHIPPED_COVERAGE = ASSETS_DIR / "libraries" / "shipped" / "coverage.json"


def _ended(job: EvaluationJob, timeout_s: float) -> None:
    """Return once ``job`` has finished or after ``timeout_s`` [s] (the watcher's last update
    then follows the end at once, not a redraw period later)."""
    with contextlib.suppress(TimeoutError):  # not finished yet: the next tick comes
        job.wait(timeout_s)


class CoverageController:
    def __init__(self, folder: CoverageFolder, tab: Tab) -> None:
        self._folder = folder
        self._tab = tab
        self.drawing = CoverageDrawing(tab.client.scene, self._on_pick)
        self.job: EvaluationJob | None = None
        self._watcher: threading.Thread | None = None

    def show(self, coverage: CoverageView, source: str) -> None:
        """Draw ``coverage`` (read from ``source``, for the status line)."""
        tab, folder = self._tab, self._folder
        with tab.lock:
            self.drawing.show(coverage)
            folder.summary.content = coverage.summary()
            folder.region.content = "Click a region for its figures."
            folder.hide.disabled = False
            tab.state = replace(tab.state, coverage_shown=True)
            tab.set_status(f"Library coverage of {source} on the table.")

    def open_text(self, text: str | bytes, source: str) -> CoverageView:
        """Show the coverage of a ``coverage.json``'s text (a running evaluation stops).

        Raises:
            InvalidInputError: Not a coverage (the status line says why).
        """
        coverage = CoverageView.from_json(text)
        self.cancel()
        self.show(coverage, source)
        return coverage

    def open_file(self, path: Path = SHIPPED_COVERAGE) -> CoverageView:
        return self.open_text(path.read_text(encoding="utf-8"), path.name)

    def evaluate(self) -> EvaluationJob:
        """Start an evaluation of every stored recording of the task's kind (at most
        :data:`~app.service.evaluations.MAX_LIBRARY`) with the containers shown; the map
        fills in as its instances are planned.

        Raises:
            Overloaded: The pool is full or too many evaluations run.
            InvalidInputError, MixedTaskKindsError: As the service says.
        """
        tab, folder = self._tab, self._folder
        with tab.lock:
            state = tab.state
            side = int(folder.side.value)
            per_region = int(folder.instances.value)
        ids = list(library_ids(tab.service, state.task).values())
        if not ids:
            raise InvalidInputError(f"no stored {state.task} recording to evaluate")
        request = EvaluationRequest(
            demonstration_ids=tuple(ids[:MAX_LIBRARY]),
            primary=state.primary,
            passive=state.passive,
            regions=(side, side),
            instances_per_region=per_region,
        )
        job = tab.service.evaluations.start(request)
        with tab.lock:
            self.cancel()
            self.job = job
            folder.cancel.disabled = False
            left_out = len(ids) - len(request.demonstration_ids)
            note = f" (the first {MAX_LIBRARY}; {left_out} left out)" if left_out > 0 else ""
            tab.set_status(
                f"Evaluating the library of {len(request.demonstration_ids)} {state.task} "
                f"recording(s){note}: {job.total} instances."
            )
        self._watcher = watch(
            lambda: job.done,
            lambda: self._progress(job),
            tab.closed,
            "scene-coverage",
            lambda t: _ended(job, t),
        )
        return job

    def cancel(self) -> None:
        """Stop a running evaluation (what it planned stays drawn)."""
        if self.job is not None:
            self.job.cancel()
        self._folder.cancel.disabled = True

    def hide(self) -> None:
        tab, folder = self._tab, self._folder
        with tab.lock:
            self.cancel()
            self.job = None
            self.drawing.remove()
            folder.summary.content = ""
            folder.region.content = ""
            folder.hide.disabled = True
            tab.state = replace(tab.state, coverage_shown=False)

    def _progress(self, job: EvaluationJob) -> None:
        """Redraw the evaluation's coverage so far (from the watcher thread)."""
        tab, folder = self._tab, self._folder
        coverage = CoverageView.from_dict(job.coverage_dict())
        with tab.lock:
            if tab.closed.is_set() or self.job is not job:
                return
            done, total = job.progress
            if done == 0 and not job.done:
                folder.summary.content = f"Evaluating: 0 of {total} instances…"
                return
            self.drawing.show(coverage)
            folder.summary.content = coverage.summary()
            folder.hide.disabled = False
            tab.state = replace(tab.state, coverage_shown=True)
            if not job.done:
                return
            folder.cancel.disabled = True
            status = job.status
            if status is EvaluationStatus.FAILED:
                folder.summary.content = f"⚠ evaluation stopped: {job.error}"
            elif status is EvaluationStatus.CANCELLED:
                folder.summary.content = (
                    f"Evaluation cancelled after {done} of {total} instances.  \n"
                    + coverage.summary()
                )
            folder.region.content = "Click a region for its figures."

    def _on_pick(self, region: RegionView) -> None:
        tab = self._tab

        def pick() -> None:
            with tab.lock:
                self._folder.region.content = region_markdown(region)

        tab.guarded(pick)

    def _on_upload(self) -> None:
        upload = self._folder.open.value
        self.open_text(upload.content, upload.name)

    def _open_shipped(self) -> None:
        self.open_file(SHIPPED_COVERAGE)

    def _evaluate(self) -> None:
        self.evaluate()


def bind(folder: CoverageFolder, tab: Tab) -> CoverageController:
    controller = CoverageController(folder, tab)
    folder.evaluate.on_click(lambda _: tab.guarded(controller._evaluate))
    folder.cancel.on_click(lambda _: tab.guarded(controller.cancel))
    folder.open.on_upload(lambda _: tab.guarded(controller._on_upload))
    folder.shipped.on_click(lambda _: tab.guarded(controller._open_shipped))
    folder.hide.on_click(lambda _: tab.guarded(controller.hide))
    return controller
