"""The task folder: the demonstration, method and lip-rule pickers; **Plan** (in the service's
pool, unsaved), **Save**, **Auto-replan**; the status line.

The picker says the demonstration's task kind (pour or scoop, declared or detected, with the
evidence) and offers "any recording": plans from every stored recording of the same kind
(:func:`app.scene.planning.library_job`); such a plan says which recording it used.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import replace

from app.options import PlanningOptions
from app.scene.controllers.feasibility_map import MapController
from app.scene.controllers.verdict import VerdictController
from app.scene.handles import assign
from app.scene.panel import ANY_RECORDING, TaskFolder
from app.scene.plan_view import PlanView
from app.scene.planning import (
    document_of,
    library_ids,
    library_job,
    plan_job,
    plan_unsaved,
    save,
)
from app.scene.state import LIP_CHOICES, METHOD_CHOICES
from app.scene.tab import Tab
from app.scene.verdict import failure_words, library_words
from app.service import DemonstrationRecord, PlanJob, ServiceError
from app.worker import EncodedPlan
from planner.cframes import LipRule
from planner.errors import PlannerError
from planner.quality import RecordingQuality

__all__ = ["AUTO_REPLAN_DELAY_S", "TaskController", "bind", "kind_markdown", "quality_markdown"]

AUTO_REPLAN_DELAY_S = 0.6


def kind_markdown(kind: str, recognition: str, library: Mapping[str, int] | None = None) -> str:
    """The picker's line on the task: the kind, how it was decided and on what evidence
    (``recognition``: :meth:`~planner.tasks.recognise.TaskRecognition.describe`); with
    ``library`` (name → id), the recordings "any recording" plans from."""
    text = f"Task: **{kind}**"
    if recognition:
        head, _, rest = recognition.partition(" ")
        text += f" {rest}" if head == kind else f" — {recognition}"
    if library is not None:
        names = ", ".join(library)
        text += (
            f"  \nAny recording: plans from the {len(library)} stored {kind} recording(s) "
            f"({names}), nearest recorded passive first, and takes the first that passes."
        )
    return text


def quality_markdown(quality: RecordingQuality | None) -> str:
    """The picker's line on the recording's quality grade and its first reason
    (:mod:`planner.quality`); ``None``: still being probed."""
    if quality is None:
        return "  \nQuality: being graded (a probe of transfers; pick it again to see it)"
    head = f"  \nQuality: **{quality.grade.value}**"
    if quality.probes:
        head += f" ({quality.passed} of {quality.probes} probe transfers pass)"
    return head + (f" — {quality.reasons[0]}" if quality.reasons else "")


class TaskController:
    def __init__(
        self,
        folder: TaskFolder,
        tab: Tab,
        verdict: VerdictController,
        feasibility_map: MapController,
        demos: list[DemonstrationRecord],
    ) -> None:
        self._folder = folder
        self._tab = tab
        self._verdict = verdict
        self._map = feasibility_map
        self._demo_ids = {r.name: r.id for r in demos}
        self._documents: list[EncodedPlan] = []  # of the shown plans, until saved
        self._job: PlanJob | None = None  # that made them
        self._planning = False
        self._replan_pending = False
        self._replan_timer: threading.Timer | None = None
        self._status_generation = -1  # of the plans the status last spoke of
        feasibility_map.finished = self.map_finished

    def options(self) -> PlanningOptions:
        return PlanningOptions(lip_rule=LipRule(LIP_CHOICES[self._folder.lip.value]))

    def plan(self) -> None:
        """Plan the current instance with the selected method(s) in the pool (blocking)."""
        tab, folder = self._tab, self._folder
        with tab.lock:
            if self._planning:
                self._replan_pending = True
                return
            self._planning = True
            self._replan_pending = False
            generation = tab.generation
            state = tab.state
            folder.plan.disabled = True
            tab.set_status("Planning…")
        try:
            try:
                instance = state.instance()
                options = self.options()
                if state.library:
                    ids = library_ids(tab.service, state.task)
                    job = library_job(list(ids.values()), instance, state.methods, options)
                else:
                    job = plan_job(state.demonstration_id, instance, state.methods, options)
                documents = plan_unsaved(tab.service, job)
            except (PlannerError, ServiceError) as exc:
                with tab.lock:
                    tab.set_status(f"⚠ {exc}")
                return
            with tab.lock:
                if tab.gone():  # the tab closed while planning: draw nothing
                    return
                if generation != tab.generation:
                    tab.set_status("The task was edited while planning: press **Plan** again.")
                    return
                # A library plan belongs to the recording it used.
                views = {
                    d.method: PlanView.from_document(
                        document_of(d), d.demonstration_id or job.demonstration_id, tab.arm
                    )
                    for d in documents
                }
                self._documents = documents
                self._job = job
                # One window of messages: the page applies (and draws) the plan once.
                with tab.client.atomic():
                    tab.show_plans(views)
                    tab.set_status(self._planned_message(views))
        finally:
            with tab.lock:
                self._planning = False
                folder.plan.disabled = False
                again = self._replan_pending and not tab.closed.is_set()
            if again:
                self.schedule_replan()

    def save(self) -> list[int]:
        """Store the shown plans (once); returns their ids."""
        tab = self._tab
        with tab.lock:
            state = tab.state
            if not state.plans:
                return []
            if all(v.plan_id is not None for v in state.plans.values()):
                return [v.plan_id for v in state.plans.values() if v.plan_id is not None]
            assert self._job is not None, "unsaved plans keep the job that made them"
            records = save(tab.service, self._job, self._documents)
            ids = {r.method: r.stored_id for r in records}
            plans = {m: replace(v, plan_id=ids[m]) for m, v in state.plans.items()}
            tab.state = replace(state, plans=plans)
            self._documents = []
            self._job = None
            self._folder.save.disabled = True
            self._verdict.show_table(list(plans.values()))
            tab.set_status(
                "Saved "
                + ", ".join(f"{v.title} as plan {v.plan_id}" for v in plans.values())
                + " (also at `/api/plans/<id>`)."
            )
            return list(ids.values())

    def plans_shown(self, views: Mapping[str, PlanView]) -> None:
        """``views`` replaced the shown plans: **Save** stores what is unsaved of them."""
        if not views:
            self._documents = []
            self._job = None
        self._folder.save.disabled = not (
            bool(views) and any(v.plan_id is None for v in views.values())
        )

    def refresh_demonstrations(self, current: DemonstrationRecord) -> None:
        """List every stored demonstration in the picker, ``current`` selected."""
        demos = self._tab.service.list_demonstrations()
        self._demo_ids = {r.name: r.id for r in demos}
        self._folder.demo.options = (*self._demo_ids, ANY_RECORDING)
        assign(self._folder.demo, ANY_RECORDING if self._tab.state.library else current.name)

    def show_demonstration(self, record: DemonstrationRecord) -> None:
        """The picker on ``record`` (or on "any recording"), and the task it shows."""
        tab = self._tab
        state = tab.state
        assign(self._folder.demo, ANY_RECORDING if state.library else record.name)
        recognition = tab.service.prepared(record.id).recognition
        words = recognition.describe() if recognition is not None else ""
        library = library_ids(tab.service, state.task) if state.library else None
        quality = (
            ""
            if library is not None
            else quality_markdown(tab.service.catalogue.quality(record.id))
        )
        self._folder.kind.content = kind_markdown(state.task, words, library) + quality

    def use_library(self) -> None:
        """Plan from any recording of the shown task's kind (the task stays as shown)."""
        tab = self._tab
        if tab.state.library:
            return
        tab.invalidate()
        tab.state = replace(tab.state, library=True)
        self.show_demonstration(tab.demo_record)
        tab.set_status(
            "Any recording: **Plan** tries the stored recordings of this task, ranked for it."
        )
        self.replan_if_auto()

    def _on_demo(self) -> None:
        choice = self._folder.demo.value
        if choice == ANY_RECORDING:
            self.use_library()
        else:
            self._tab.select_demo(self._demo_ids[choice])

    def show_method(self, method: str) -> None:
        """Pick the method picker's entry that plans ``method`` alone."""
        assign(
            self._folder.method,
            next(label for label, ms in METHOD_CHOICES.items() if ms == (method,)),
        )

    def show_status(self, markdown: str) -> None:
        self._folder.status.content = markdown

    def replan_if_auto(self) -> None:
        if self._folder.auto.value:
            self.schedule_replan()

    def schedule_replan(self) -> None:
        tab = self._tab
        with tab.lock:
            if self._replan_timer is not None:
                self._replan_timer.cancel()
            if tab.closed.is_set():
                return
            self._replan_timer = threading.Timer(
                AUTO_REPLAN_DELAY_S, lambda: tab.guarded(self.plan)
            )
            self._replan_timer.daemon = True
            self._replan_timer.start()

    def close(self) -> None:
        """Cancel a pending replan (call under the lock)."""
        if self._replan_timer is not None:
            self._replan_timer.cancel()

    def _planned_message(self, views: Mapping[str, PlanView]) -> str:
        """The status after a plan: "Planned." only when every shown plan passed; a plan
        that failed leads with what failed, and is not offered as if it could leave."""
        self._status_generation = self._tab.generation
        passed, failed = [], []
        for view in views.values():
            title = view.title
            if view.library is not None:
                title += f" from {library_words(view)}"
            if view.passed:
                passed.append(f"{title} passes every check")
            else:
                failed.append(f"{title} does not pass: {failure_words(view)}")
        if not failed:
            return (
                "Planned. "
                + ". ".join(passed)
                + ". Press **Play**, drag **Replay step** or **Save**."
            )
        text = "⚠ " + ". ".join([*failed, *passed]) + "."
        text += " Press **Play** or drag **Replay step** to see where; " + (
            "only a plan that passes leaves as a robot CSV." if passed else "no robot CSV."
        )
        hint = self._map.point_to_nearest()
        return text + " " + (hint or self._map.no_hint_reason())

    def map_finished(self) -> None:
        """The feasibility map is complete: a failed plan's status names the nearest cell
        that passes (or why there is none)."""
        tab = self._tab
        views = tab.state.plans
        if (
            views
            and self._status_generation == tab.generation
            and not all(v.passed for v in views.values())
        ):
            tab.set_status(self._planned_message(views))

    def _on_method(self) -> None:
        tab = self._tab
        methods = METHOD_CHOICES[self._folder.method.value]
        method = "both" if len(methods) == 2 else methods[0]
        if method == tab.state.method:
            return
        tab.state = replace(tab.state, method=method)
        tab.edited()


def bind(
    folder: TaskFolder,
    tab: Tab,
    verdict: VerdictController,
    feasibility_map: MapController,
    demos: list[DemonstrationRecord],
) -> TaskController:
    controller = TaskController(folder, tab, verdict, feasibility_map, demos)
    tab.on(folder.demo, controller._on_demo)
    tab.on(folder.method, controller._on_method)
    folder.plan.on_click(lambda _: tab.guarded(controller.plan))

    def save() -> None:
        controller.save()

    folder.save.on_click(lambda _: tab.guarded(save))
    return controller
