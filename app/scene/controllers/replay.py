"""The replay folder: **Play**, **Pause**, **Restart**, the step slider, the speed, and the
plan CSV download; the robot(s) and held container(s) shown at the replayed row."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from app.scene.controllers.verdict import VerdictController
from app.scene.controllers.view import ViewController
from app.scene.drawing import SECOND
from app.scene.handles import assign
from app.scene.panel import ReplayFolder
from app.scene.plan_view import PlanView
from app.scene.replay import Replay
from app.scene.tab import Tab
from app.scene.verdict import failure_words

__all__ = ["PREPARING_CSV", "ReplayController", "bind"]

PREPARING_CSV = "Preparing the CSV…"


class ReplayController:
    def __init__(
        self, folder: ReplayFolder, tab: Tab, verdict: VerdictController, view: ViewController
    ) -> None:
        self._folder = folder
        self._tab = tab
        self._verdict = verdict
        self._view = view
        self._clock_s = 0.0
        self._replay = Replay(
            tab.lock,
            tab.closed,
            f"scene-replay-{tab.client.client_id}",
            tick=self._tick,
            ended=lambda: setattr(tab, "state", replace(tab.state, playing=False)),
        )

    @property
    def running(self) -> bool:
        return self._replay.running

    def join(self) -> None:
        self._replay.join()

    def scrub(self, step: int, from_user: bool = False) -> None:
        """Show row ``step`` of the driving plan (a user's move pauses the replay)."""
        tab = self._tab
        with tab.lock:
            view = tab.state.driving_plan
            if view is None:
                return
            if from_user and tab.state.playing:
                tab.state = replace(tab.state, playing=False)
            bounded = int(np.clip(step, 0, view.steps - 1))
            self._clock_s = float(view.time_s[bounded])
            # A step typed past the last (or below 0) is put back in the box as the one shown.
            self.show_step(bounded, echo_slider=not from_user)
            if bounded != step:
                assign(self._folder.step, bounded)

    def play(self) -> None:
        tab = self._tab
        with tab.lock:
            view = tab.state.driving_plan
            if view is None or tab.closed.is_set():
                return
            if tab.state.replay_step >= view.steps - 1:
                self._clock_s = 0.0
            tab.state = replace(tab.state, playing=True)
            self._replay.start()

    def pause(self) -> None:
        with self._tab.lock:
            self._tab.state = replace(self._tab.state, playing=False)

    def show(self, main: PlanView | None, views: list[PlanView]) -> None:
        """The slider over the driving plan ``main`` and the CSV button of ``views``."""
        folder = self._folder
        folder.step.max = max(1, main.steps - 1) if main is not None else 1
        folder.step.disabled = main is None
        assign(folder.step, 0)
        # The verdict's words for people (planner.explain), not the refusal's status codes.
        refused = {v.title: failure_words(v) for v in views if not v.passed}
        folder.csv.disabled = len(refused) == len(views)
        folder.csv_note.content = "\n\n".join(
            f"⚠ No CSV for {title}: {reason}." for title, reason in refused.items()
        )
        self._clock_s = 0.0

    def show_badge(self, markdown: str) -> None:
        """The "● colliding" line under the step slider (empty: nothing collides)."""
        self._folder.badge.content = markdown

    def show_step(self, step: int, force: bool = False, echo_slider: bool = True) -> None:
        """Robot(s), held container(s), colours and playhead at row ``step`` of the driving
        plan; nothing is sent when the row is the one shown (unless ``force``)."""
        tab = self._tab
        state = tab.state
        view = state.driving_plan
        if view is None or (step == state.replay_step and not force):
            return
        drawing = tab.drawing
        colliding = list(view.colliding_at(step))
        q_second = None
        with tab.client.atomic():
            drawing.robot.show(view.q[step])
            drawing.held.place(view.T_world_primary(step))
            second = state.plans.get(SECOND)
            if second is not None and second is not view:
                j = second.step_at(float(view.time_s[step]))
                q_second = second.q[j].copy()
                recording = tab.demo_record.demonstration.recording
                drawing.second_arm_drawing(recording).show(q_second)
                drawing.ghost.place(second.T_world_primary(j))
                colliding += [f"second_{c}" for c in second.colliding_at(j)]
            if echo_slider:
                assign(self._folder.step, step)
            drawing.start_gizmo.visible = step == 0  # it marks the start, not the replayed pose
            self._verdict.move_playhead(step / max(1, view.steps - 1))
            tab.paint_bodies(tuple(colliding))
            self._view.follow(view.T_world_primary(step)[:3, 3])
        tab.state = replace(
            tab.state, replay_step=step, q_shown=view.q[step].copy(), q_second=q_second
        )

    def _tick(self, dt_s: float) -> bool:
        """Advance the replay clock by ``dt_s`` [s] × speed; False when the replay is over."""
        tab = self._tab
        view = tab.state.driving_plan
        if tab.gone():
            return False
        if not tab.state.playing or view is None:
            return False
        self._clock_s += dt_s * float(self._folder.speed.value)
        step = view.step_at(self._clock_s)
        self.show_step(step)
        return step < view.steps - 1

    def _on_button(self, action: str) -> None:
        if action == "Play":
            self.play()
        elif action == "Pause":
            self.pause()
        else:
            self.pause()
            self.scrub(0)

    def _download_csv(self) -> None:
        tab, note = self._tab, self._folder.csv_note
        with tab.lock:
            before = note.content
            # The click's answer at once: storing the plan and timing its rows come first.
            preparing = "\n\n".join(p for p in (PREPARING_CSV, before) if p)
            note.content = preparing
        sent: list[str] = []
        try:
            if any(v.plan_id is None for v in tab.state.plans.values()):
                tab.save()  # a CSV that leaves for the robot belongs to a stored plan
            for view in tab.state.plans.values():
                if view.export_refusal is not None or view.plan_id is None:
                    continue  # only plans that passed their checks leave for the robot
                csv = tab.service.plan_csv(view.plan_id)
                name = f"plan-{view.plan_id}-{view.method}.csv"
                tab.client.send_file_download(name, csv.encode(), save_immediately=True)
                sent.append(name)
        finally:
            with tab.lock:
                if note.content == preparing:  # not replaced by a new plan's note meanwhile
                    done = f"CSV sent: {', '.join(sent)}." if sent else ""
                    note.content = "\n\n".join(p for p in (done, before) if p)


def bind(
    folder: ReplayFolder, tab: Tab, verdict: VerdictController, view: ViewController
) -> ReplayController:
    controller = ReplayController(folder, tab, verdict, view)
    folder.replay.on_click(lambda e: tab.guarded(lambda: controller._on_button(e.target.value)))
    tab.on(folder.step, lambda: controller.scrub(int(folder.step.value), from_user=True))
    folder.csv.on_click(lambda _: tab.guarded(controller._download_csv))
    return controller
