"""The instances of a library evaluation: a pure function of the seed, region and index.

Distribution (stated in every report): the bowl (passive) stands uniformly in the region,
turned by a yaw uniform in ``yaw_range_deg``; the primary and the passive are the given
containers with each of a, b and h scaled by its own factor uniform in
``[1 − size_spread, 1 + size_spread]`` (n kept), so the evaluation covers containers near,
not only exactly, the ones asked for.

As in the study (:mod:`planner.study.sampling`), instance ``i`` of region ``r`` draws from
``np.random.SeedSequence([seed, r, i])`` with the study's :class:`~planner.study.config.Interval`:
results do not depend on the worker count, the backend, the order of completion or
resuming, and every recording is tried on the same instances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.containers import MAX_SIZE_M, MIN_SIZE_M, Container
from planner.library.errors import LibraryError
from planner.library.regions import Region
from planner.study.config import Interval
from planner.transfer import TaskInstance

__all__ = ["DEFAULT_SIZE_SPREAD", "DEFAULT_YAW_RANGE_DEG", "InstanceDistribution", "RegionInstance"]

DEFAULT_SIZE_SPREAD = 0.15
DEFAULT_YAW_RANGE_DEG = (-15.0, 15.0)
_MAX_SPREAD = 0.5


@dataclass(frozen=True)
class RegionInstance:
    """One drawn instance of a region.

    Attributes:
        region: Region index.
        index: Instance index within the region.
        primary: Held container.
        passive: Receiving container.
        x_m: Passive base x [m].
        y_m: Passive base y [m].
        yaw_rad: Passive yaw about world z [rad].
    """

    region: int
    index: int
    primary: Container
    passive: Container
    x_m: float
    y_m: float
    yaw_rad: float

    def task(self) -> TaskInstance:
        return TaskInstance.on_table(self.primary, self.passive, self.x_m, self.y_m, self.yaw_rad)


def _scaled(c: Container, rng: np.random.Generator, spread: float) -> Container:
    factor = Interval(1.0 - spread, 1.0 + spread) if spread > 0 else None

    def draw(v: float) -> float:
        s = factor.sample(rng) if factor is not None else 1.0
        return min(max(v * s, MIN_SIZE_M), MAX_SIZE_M)

    a, b, h = draw(c.a), draw(c.b), draw(c.h)
    return Container(a, b, c.n, h, wall_m=min(c.wall_m, 0.5 * min(a, b)))


@dataclass(frozen=True)
class InstanceDistribution:
    """Where and with what the instances of a region are drawn (module docstring).

    Attributes:
        primary: Nominal held container.
        passive: Nominal receiving container.
        size_spread: Relative spread of a, b, h, in [0, 0.5] (0: exactly the given ones).
        yaw_range_deg: [low, high] of the passive's yaw [deg].

    Raises:
        LibraryError: A spread or yaw range out of bounds.
    """

    primary: Container
    passive: Container
    size_spread: float = DEFAULT_SIZE_SPREAD
    yaw_range_deg: tuple[float, float] = DEFAULT_YAW_RANGE_DEG

    def __post_init__(self) -> None:
        s = self.size_spread
        if not (isinstance(s, int | float) and math.isfinite(s) and 0.0 <= s <= _MAX_SPREAD):
            raise LibraryError(f"size spread must be in [0, {_MAX_SPREAD}], got {s!r}")
        lo, hi = self.yaw_range_deg
        if not (math.isfinite(lo) and math.isfinite(hi) and -180.0 <= lo <= hi <= 180.0):
            raise LibraryError(
                f"yaw range must be low ≤ high within [-180, 180] deg, got {self.yaw_range_deg}"
            )
        object.__setattr__(self, "yaw_range_deg", (float(lo), float(hi)))

    def describe(self) -> str:
        """The distribution in one sentence, for reports."""
        p, q = self.primary, self.passive
        lo, hi = self.yaw_range_deg
        return (
            f"primary (a, b, n, h) = ({p.a * 100:.2f}, {p.b * 100:.2f}, {p.n:g}, "
            f"{p.h * 100:.2f}) cm and passive ({q.a * 100:.2f}, {q.b * 100:.2f}, {q.n:g}, "
            f"{q.h * 100:.2f}) cm, a, b and h each scaled by U[{1 - self.size_spread:.2f}, "
            f"{1 + self.size_spread:.2f}]; passive uniform in the region, yaw U[{lo:g}°, {hi:g}°]"
        )

    def sample(self, seed: int, region: Region, index: int) -> RegionInstance:
        """Instance ``index`` of ``region``; a pure function of its arguments."""
        rng = np.random.default_rng(np.random.SeedSequence([seed, region.index, index]))
        primary = _scaled(self.primary, rng, self.size_spread)
        passive = _scaled(self.passive, rng, self.size_spread)
        x = Interval(*region.x_range).sample(rng)
        y = Interval(*region.y_range).sample(rng)
        lo, hi = self.yaw_range_deg
        yaw = math.radians(Interval(lo, hi).sample(rng)) if hi > lo else math.radians(lo)
        return RegionInstance(region.index, index, primary, passive, x, y, yaw)
