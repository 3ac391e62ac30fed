"""The workspace split into regions: an nx × ny grid of rectangles of passive positions.

The default is the lab's follow-up system (REFERENCE §4): 4 × 4 regions over the passive's
workspace (:data:`planner.robot.PASSIVE_WORKSPACE_X_M` × ``PASSIVE_WORKSPACE_Y_M``, the lab's
x 0.7056–1.0796 m, y −0.2367–0.7833 m to the millimetre). Regions are numbered x fastest,
like the cells of :func:`planner.feasibility.grid_positions`, whose centres they share.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from planner.feasibility import MAX_GRID_SIDE, grid_positions
from planner.library.errors import LibraryError
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M

__all__ = ["DEFAULT_REGIONS", "Region", "RegionGrid"]

DEFAULT_REGIONS = (4, 4)  # along x, along y


@dataclass(frozen=True)
class Region:
    """One rectangle of the workspace.

    Attributes:
        index: ``iy · nx + ix``.
        ix: Column along x (0 nearest the robot).
        iy: Row along y (0 at the lowest y, the robot's right).
        x_range: [low, high) of the passive's x [m].
        y_range: [low, high) of the passive's y [m].
    """

    index: int
    ix: int
    iy: int
    x_range: tuple[float, float]
    y_range: tuple[float, float]

    @property
    def centre(self) -> tuple[float, float]:
        return (sum(self.x_range) / 2, sum(self.y_range) / 2)

    @property
    def label(self) -> str:
        """``"x2 y0"``: column and row, for people."""
        return f"x{self.ix} y{self.iy}"

    def contains(self, x: float, y: float) -> bool:
        return self.x_range[0] <= x < self.x_range[1] and self.y_range[0] <= y < self.y_range[1]


@dataclass(frozen=True)
class RegionGrid:
    """An ``nx × ny`` grid of regions over ``x_range × y_range`` [m].

    Raises:
        LibraryError: A side outside [1, :data:`~planner.feasibility.MAX_GRID_SIDE`] or an
            empty range.
    """

    nx: int = DEFAULT_REGIONS[0]
    ny: int = DEFAULT_REGIONS[1]
    x_range: tuple[float, float] = PASSIVE_WORKSPACE_X_M
    y_range: tuple[float, float] = PASSIVE_WORKSPACE_Y_M

    def __post_init__(self) -> None:
        try:  # the feasibility grid's own checks of the sides and ranges
            grid_positions(self.nx, self.ny, self.x_range, self.y_range)
        except ValueError as exc:
            raise LibraryError(f"regions: {exc}") from None

    @classmethod
    def parse(cls, text: str) -> RegionGrid:
        """``"4x4"`` (along x, along y) over the default workspace.

        Raises:
            LibraryError: Not ``NxM`` with whole numbers in range.
        """
        match = re.fullmatch(r"\s*(\d+)\s*[x×]\s*(\d+)\s*", str(text))
        if match is None:
            raise LibraryError(
                f"regions must be NXxNY with whole numbers in [1, {MAX_GRID_SIDE}], "
                f"e.g. 4x4, got {text!r}"
            )
        return cls(int(match.group(1)), int(match.group(2)))

    @property
    def label(self) -> str:
        return f"{self.nx}x{self.ny}"

    @property
    def regions(self) -> tuple[Region, ...]:
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        dx, dy = (x1 - x0) / self.nx, (y1 - y0) / self.ny
        return tuple(
            Region(
                iy * self.nx + ix,
                ix,
                iy,
                (x0 + ix * dx, x0 + (ix + 1) * dx),
                (y0 + iy * dy, y0 + (iy + 1) * dy),
            )
            for iy in range(self.ny)
            for ix in range(self.nx)
        )

    def __len__(self) -> int:
        return self.nx * self.ny

    def region(self, index: int) -> Region:
        if not 0 <= index < len(self):
            raise LibraryError(f"region index must be in 0..{len(self) - 1}, got {index}")
        return self.regions[index]

    def region_of(self, x: float, y: float) -> Region | None:
        """The region holding (x, y) [m] (the upper edges belong to the last region), or
        ``None`` outside the grid."""
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return None
        ix = min(int((x - x0) / (x1 - x0) * self.nx), self.nx - 1)
        iy = min(int((y - y0) / (y1 - y0) * self.ny), self.ny - 1)
        return self.regions[iy * self.nx + ix]
