"""The scene's colours, one place for the drawing, the plot, the legend and the verdict.

Each method has one colour used for its arm, its held container, its tool path, its guiding
poses, its tilt curve and its verdict column, so a reader matches them at a glance.
"""

from __future__ import annotations

from collections.abc import Mapping

__all__ = [
    "COLLISION_RGB",
    "DEMO_RGB",
    "METHOD_RGB",
    "PASSIVE_RGB",
    "PRIMARY_RGB",
    "THRESHOLD_RGB",
    "rgb_css",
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
