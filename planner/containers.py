"""Super-ellipse containers: rim ``|x/a|^n + |y/b|^n = 1`` at height ``h`` above the base.

The base frame sits at the bottom centre, z along the container's axis. All lengths [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.errors import ContainerError

__all__ = ["Container"]

# Physical bounds accepted for a container [m]; n is unitless.
MIN_SIZE_M = 0.005
MAX_SIZE_M = 0.6
MIN_EXPONENT = 0.2
MAX_EXPONENT = 50.0


@dataclass(frozen=True)
class Container:
    """A super-ellipse prism open at the top.

    Attributes:
        a: Half-width along the base x axis [m].
        b: Half-width along the base y axis [m].
        n: Super-ellipse exponent (2 = ellipse, large = box-like, < 1 = star-like).
        h: Height of the rim above the base [m].
        wall_m: Wall (and bottom) thickness of the cup mesh [m].
    """

    a: float
    b: float
    n: float
    h: float
    wall_m: float = 0.003

    def __post_init__(self) -> None:
        for name in ("a", "b", "h"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ContainerError(f"container {name} must be a finite number, got {value!r}")
            if not MIN_SIZE_M <= value <= MAX_SIZE_M:
                raise ContainerError(
                    f"container {name} = {value} m is outside [{MIN_SIZE_M}, {MAX_SIZE_M}] m"
                )
        if not isinstance(self.n, int | float) or not math.isfinite(self.n):
            raise ContainerError(f"container n must be a finite number, got {self.n!r}")
        if not MIN_EXPONENT <= self.n <= MAX_EXPONENT:
            raise ContainerError(f"container n = {self.n} is outside [{MIN_EXPONENT}, {MAX_EXPONENT}]")
        if not math.isfinite(self.wall_m) or not 0.0005 <= self.wall_m <= 0.5 * min(self.a, self.b):
            raise ContainerError(
                f"wall thickness {self.wall_m} m must be in [0.0005, min(a, b)/2] m"
            )
