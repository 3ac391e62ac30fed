"""The open-a-plan folder: show a stored plan by id (made here or through the API), with its
demonstration, task, path and verdict."""

from __future__ import annotations

from dataclasses import replace

from app.scene.controllers.task import TaskController
from app.scene.panel import OpenPlanFolder
from app.scene.plan_view import PlanView
from app.scene.state import task_and_tool
from app.scene.tab import Tab
from planner.se3 import yaw_of

__all__ = ["OpenPlanController", "bind"]


class OpenPlanController:
    def __init__(self, folder: OpenPlanFolder, tab: Tab, task: TaskController) -> None:
        self._folder = folder
        self._tab = tab
        self._task = task

    def open(self, plan_id: int | str) -> None:
        """Show a stored plan (e.g. made through the API): its task, path and verdict."""
        tab = self._tab
        try:
            pid = int(str(plan_id).strip())
        except ValueError:
            with tab.lock:
                tab.set_status(f"⚠ plan id must be a whole number, got {plan_id!r}")
            return
        record = tab.service.get_plan(pid)
        with tab.lock:
            view = PlanView.from_record(record, tab.arm)
            demo = tab.service.get_demonstration(view.demonstration_id)
            task, tool = task_and_tool(tab.service.prepared(demo.id))
            tab.refresh_demonstrations(demo)
            T = view.T_world_passive
            tab.invalidate()
            tab.demo_record = demo
            tab.state = replace(
                tab.state,
                demonstration_id=demo.id,
                method=view.method,
                primary=view.primary,
                passive=view.passive,
                passive_xy_yaw=(float(T[0, 3]), float(T[1, 3]), yaw_of(T)),
                q_start=view.q[0].copy(),
                task=task,
                tool=tool,
                library=False,
            )
            self._task.show_method(view.method)
            tab.show_instance(demo)
            tab.show_plans({view.method: view})
            tab.set_status(f"Opened plan {pid} ({view.title}).")


def bind(folder: OpenPlanFolder, tab: Tab, task: TaskController) -> OpenPlanController:
    controller = OpenPlanController(folder, tab, task)
    folder.open.on_click(lambda _: tab.guarded(lambda: controller.open(folder.plan_id.value)))
    return controller
