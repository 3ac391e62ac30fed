"""The scene's colours, one place for the drawing, the plot, the legend and the verdict.

Each method has one colour used for its arm, its held container, its tool path, its guiding
poses, its tilt curve and its verdict column, so a reader matches them at a glance.
"""

from __future__ import annotations

from collections.abc import Mapping

__all__ = [
    "COLLISION_RGB",
    "DEMO_RGB",
    "MAP_PENDING_RGB",
    "MAP_RGB",
    "METHOD_RGB",
    "PASSIVE_RGB",
    "PRIMARY_RGB",
    "SECOND_ARM_OPACITY",
    "THRESHOLD_RGB",
    "legend_markdown",
    "rgb_css",
    "swatch",
]

RGB = tuple[int, int, int]

PRIMARY_RGB: RGB = (242, 169, 59)
PASSIVE_RGB: RGB = (96, 165, 250)
METHOD_RGB: Mapping[str, RGB] = {
    "cframe": (37, 99, 235),
    "baseline": (234, 88, 12),
}
DEMO_RGB: RGB = (120, 120, 120)
COLLISION_RGB: RGB = (220, 38, 38)
THRESHOLD_RGB: RGB = (120, 120, 120)


def rgb_css(rgb: RGB) -> str:
    return f"rgb({rgb[0]}, {rgb[1]}, {rgb[2]})"


# The second arm of "Both side by side" (the baseline's): its colour, translucent.
SECOND_ARM_OPACITY = 0.35
# Feasibility map cells, by planner.feasibility.Outcome value.
MAP_RGB: Mapping[str, RGB] = {
    "passes": (34, 197, 94),
    "fails_checks": (245, 158, 11),
    "unreachable": (239, 68, 68),
}
MAP_PENDING_RGB: RGB = (203, 213, 225)


def swatch(rgb: RGB, text: str) -> str:
    """A coloured square and its label, for the legend (markdown with inline HTML)."""
    return f'<span style="color:{rgb_css(rgb)}">■</span> {text}'


def legend_markdown(methods: tuple[str, ...], map_shown: bool) -> str:
    """The legend of what the scene draws now."""
    titles = {"cframe": "C-frame", "baseline": "Baseline"}
    parts = [swatch(PRIMARY_RGB, "held primary"), swatch(PASSIVE_RGB, "passive")]
    for method in methods:
        arm = " (translucent arm)" if method == "baseline" and len(methods) == 2 else ""
        parts.append(swatch(METHOD_RGB[method], f"{titles[method]} path, poses, tilt{arm}"))
    parts.append(swatch(DEMO_RGB, "demonstration's poses"))
    parts.append(swatch(COLLISION_RGB, "colliding"))
    if map_shown:
        parts += [
            swatch(MAP_RGB["passes"], "passes"),
            swatch(MAP_RGB["fails_checks"], "collides or spills"),
            swatch(MAP_RGB["unreachable"], "unreachable"),
        ]
    return " · ".join(parts)
