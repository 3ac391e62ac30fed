"""What the two container folders share: a preset picker and a, b, n, h sliders bound to one
container of the task (``"primary"`` or ``"passive"``)."""

from __future__ import annotations

import functools
from dataclasses import replace

from app.scene.containers import CUSTOM_CHOICE, DEMO_CHOICE, ContainerControls
from app.scene.handles import assign
from app.scene.tab import Tab
from planner.containers import Container

__all__ = ["bind_container"]


def bind_container(controls: ContainerControls, role: str, tab: Tab) -> None:
    """Edit the task's ``role`` container from ``controls``."""
    tab.on(controls.preset, functools.partial(_on_preset, controls, role, tab))
    for slider in controls.sliders.values():
        tab.on(slider, functools.partial(_on_sliders, controls, role, tab))


def _demo_container(role: str, tab: Tab) -> Container:
    task = tab.demo_record.demonstration.task
    return task.primary if role == "primary" else task.passive


def _on_preset(controls: ContainerControls, role: str, tab: Tab) -> None:
    choice = controls.preset.value
    demo_container = _demo_container(role, tab)
    if choice == CUSTOM_CHOICE:
        return
    container = demo_container if choice == DEMO_CHOICE else controls.presets[choice]
    controls.show(container, demo_container)
    _set_container(role, container, tab)


def _on_sliders(controls: ContainerControls, role: str, tab: Tab) -> None:
    container = controls.read()
    assign(controls.preset, controls.choice_for(container, _demo_container(role, tab)))
    _set_container(role, container, tab)


def _set_container(role: str, container: Container, tab: Tab) -> None:
    if getattr(tab.state, role) == container:
        return
    if role == "primary":
        tab.state = replace(tab.state, primary=container)
    else:
        tab.state = replace(tab.state, passive=container)
    # A scoop holds its tool whatever the primary container is.
    body = tab.state.held if role == "primary" else container
    tab.drawing.draw_container(role, body, tab.state.body_rgb)
    tab.edited(move_start_gizmo=True)
