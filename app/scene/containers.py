"""The containers' controls (preset picker, a, b, n, h sliders) and their drawing."""

from __future__ import annotations

import math
from collections.abc import Mapping

import viser

from app.scene.handles import assign
from planner.containers import Container
from planner.defaults import WALL_M
from planner.presets import Preset

__all__ = [
    "CUSTOM_CHOICE",
    "DEMO_CHOICE",
    "ContainerControls",
    "container_slider_bounds_cm",
    "draw_container",
]

DEMO_CHOICE = "Demonstration's"
CUSTOM_CHOICE = "Custom"

HINTS = {
    "a": "half-width along the container's x axis",
    "b": "half-width along the container's y axis",
    "n": "super-ellipse exponent: 2 ellipse, large box-like, below 1 star-like",
    "h": "height of the rim above the base",
}


def container_slider_bounds_cm(
    presets: Mapping[str, Preset], role: str
) -> dict[str, tuple[float, float]]:
    """Slider ranges [cm] (n unitless) that hold every preset usable in ``role``.

    From half the smallest to 1.25× the largest preset value, on a 0.5 cm grid.
    """
    fitting = [p.container for p in presets.values() if p.role in (role, "either")]
    bounds: dict[str, tuple[float, float]] = {}
    for key in ("a", "b", "h"):
        values = [getattr(c, key) * 100.0 for c in fitting]
        lo = max(1.0, math.floor(min(values) * 0.5 * 2.0) / 2.0)
        hi = math.ceil(max(values) * 1.25 * 2.0) / 2.0
        bounds[key] = (lo, hi)
    bounds["n"] = (0.5, max(10.0, *(c.n for c in fitting)))
    return bounds


class ContainerControls:
    """Preset picker and a, b, n, h sliders of one container."""

    def __init__(
        self,
        gui: viser.GuiApi,
        title: str,
        role: str,
        presets: Mapping[str, Preset],
    ) -> None:
        self.title = title
        self.presets = {p.display_name: p.container for p in presets.values()}
        bounds = container_slider_bounds_cm(presets, role)
        self.preset = gui.add_dropdown(
            f"{title} preset",
            options=(DEMO_CHOICE, *sorted(self.presets), CUSTOM_CHOICE),
            initial_value=DEMO_CHOICE,
        )
        self.sliders: dict[str, viser.GuiSliderHandle[float]] = {}
        for key in ("a", "b", "n", "h"):
            lo, hi = bounds[key]
            label = f"{title} n" if key == "n" else f"{title} {key} [cm]"
            self.sliders[key] = gui.add_slider(
                label, min=lo, max=hi, step=0.05, initial_value=lo, hint=HINTS[key]
            )
        self.wall_m = WALL_M

    def read(self) -> Container:
        """The container the sliders describe [m] (raises ``ContainerError``)."""
        v = {k: float(s.value) for k, s in self.sliders.items()}
        return Container(
            a=v["a"] / 100.0, b=v["b"] / 100.0, n=v["n"], h=v["h"] / 100.0, wall_m=self.wall_m
        )

    def show(self, container: Container, demo: Container) -> None:
        """Set the sliders (and the picker) to ``container`` without triggering edits."""
        values = {
            "a": container.a * 100,
            "b": container.b * 100,
            "n": container.n,
            "h": container.h * 100,
        }
        for key, value in values.items():
            slider = self.sliders[key]
            # A plan made through the API may hold a container beyond the presets' range.
            if value < slider.min:
                slider.min = math.floor(value * 10.0) / 10.0
            if value > slider.max:
                slider.max = math.ceil(value * 10.0) / 10.0
            assign(slider, round(value, 2))
        self.wall_m = container.wall_m
        assign(self.preset, self.choice_for(container, demo))

    def choice_for(self, container: Container, demo: Container) -> str:
        if container == demo:
            return DEMO_CHOICE
        for name, preset in self.presets.items():
            if preset == container:
                return name
        return CUSTOM_CHOICE


def draw_container(
    scene: viser.SceneApi,
    name: str,
    container: Container,
    rgb: tuple[int, int, int],
    opacity: float | None = None,
) -> viser.MeshHandle:
    """The container's cup mesh (the very mesh the collision check uses) at node ``name``."""
    mesh = container.cup_mesh()
    return scene.add_mesh_simple(
        name, mesh.vertices, mesh.faces, color=rgb, opacity=opacity, side="double"
    )
