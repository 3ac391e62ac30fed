"""The view folder: camera presets (or following the held container), what is drawn (guiding
poses, C-frames, tool paths), and the legend."""

from __future__ import annotations

import numpy as np

from app.scene.camera import PRESETS, follow, frame
from app.scene.held import held_centre
from app.scene.panel import ViewFolder
from app.scene.paths import DEMO_GUIDING
from app.scene.style import legend_markdown
from app.scene.tab import Tab

__all__ = ["ViewController", "bind"]


class ViewController:
    def __init__(self, folder: ViewFolder, tab: Tab) -> None:
        self._folder = folder
        self._tab = tab
        self._following = False

    @property
    def paths_visible(self) -> bool:
        return bool(self._folder.show_path.value)

    def guiding_visible(self, name: str) -> bool:
        """Whether the guiding poses drawn at node ``name`` are shown."""
        # The recorded poses stand where the demonstration's passive stood: once the passive
        # moves they are a second, stale cluster, so they are off unless asked for.
        if name == DEMO_GUIDING:
            return bool(self._folder.show_demo_guiding.value)
        return bool(self._folder.show_guiding.value)

    def apply_visibility(self) -> None:
        drawing = self._tab.drawing
        show_frames = bool(self._folder.show_frames.value)
        drawing.primary_cframe.visible = show_frames
        drawing.passive_cframe.visible = show_frames
        drawing.paths.show(self.paths_visible)

    def show_legend(self, methods: tuple[str, ...], map_shown: bool) -> None:
        self._folder.legend.content = legend_markdown(methods, map_shown)

    def follow(self, point: np.ndarray) -> None:
        """Look at ``point`` (3,) [m] if the camera follows the held container."""
        if self._following:
            follow(self._tab.client.camera, point)

    def _on_camera(self, choice: str) -> None:
        tab = self._tab
        with tab.lock:
            self._following = choice == "Follow"
            if self._following:
                state = tab.state
                centre = held_centre(tab.T_world_primary(state.q_shown), state.held)
                follow(tab.client.camera, centre)
                self._folder.follow_note.content = "Following the held container."
            else:
                frame(tab.client.camera, PRESETS[choice])
                self._folder.follow_note.content = ""


def bind(folder: ViewFolder, tab: Tab) -> ViewController:
    controller = ViewController(folder, tab)
    folder.camera.on_click(lambda e: tab.guarded(lambda: controller._on_camera(e.target.value)))
    boxes = (folder.show_guiding, folder.show_demo_guiding, folder.show_frames, folder.show_path)
    for box in boxes:
        tab.on(box, controller.apply_visibility)
    return controller
