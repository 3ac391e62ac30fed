"""The library's coverage on the table of one tab: its regions coloured by the lower
confidence bound of their success, a click shows a region's figures.

The coverage is the content of ``coverage.json`` (:func:`planner.library.coverage_to_dict`:
per region ``x_range``, ``y_range``, ``instances``, ``passed``, ``p_hat``, ``p_lower``,
``confidence``, ``demonstrations``; at the top ``next_demonstration``), read here into
:class:`CoverageView` (bad input names the key that is wrong). Its regions are drawn with the
feasibility map's cells (:class:`~app.scene.feasibility_map.CellGrid`) under ``/coverage``,
just above the map, each in :func:`coverage_rgb` of its ``p_lower`` (grey while an evaluation
has planned no instance of it yet).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from app.scene.feasibility_map import CellGrid
from app.scene.style import MAP_PENDING_RGB, MAP_RGB, swatch
from planner.errors import InvalidInputError

__all__ = [
    "CoverageDrawing",
    "CoverageView",
    "RegionView",
    "coverage_legend",
    "coverage_rgb",
    "region_markdown",
]

# p_lower → colour: red at 0, amber at 0.5, green at 1 (the feasibility map's three colours).
_RAMP = (
    (0.0, MAP_RGB["unreachable"]),
    (0.5, MAP_RGB["fails_checks"]),
    (1.0, MAP_RGB["passes"]),
)
LIFT_M = 0.003  # above the feasibility map's cells, so both can be shown


def coverage_rgb(p_lower: float) -> tuple[int, int, int]:
    """The colour of a region whose success is at least ``p_lower`` ∈ [0, 1] (clipped)."""
    p = float(np.clip(p_lower, 0.0, 1.0)) if math.isfinite(p_lower) else 0.0
    for (p0, c0), (p1, c1) in itertools.pairwise(_RAMP):
        if p <= p1:
            f = (p - p0) / (p1 - p0)
            r, g, b = (round(a + f * (b_ - a)) for a, b_ in zip(c0, c1, strict=True))
            return (r, g, b)
    return _RAMP[-1][1]


def coverage_legend() -> str:
    """The colour scale, for the folder."""
    stops = " · ".join(swatch(coverage_rgb(p), f"p_lower {p:.2f}") for p in (0.0, 0.5, 1.0))
    return f"Region colour: the lower confidence bound of its success. {stops}"


@dataclass(frozen=True)
class RegionView:
    """One region of the coverage, as the scene shows it.

    Attributes:
        label: Its name (``"x1 y2"``).
        x_range, y_range: Its extent on the table [m].
        instances: Instances planned in it.
        passed: Of them, plans that passed every check.
        p_hat: Success estimate (``None`` without instances).
        p_lower: One-sided lower confidence bound of the success.
        confidence: Of the bound.
        bound: Its method (``clopper-pearson`` or ``hoeffding``).
        best_demonstration: The recording that passes most there (``None``: none).
        dominant_failure: The most common failure there (``None``: none failed).
        demonstrations: Per covering recording: name, passed, used.
    """

    label: str
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    instances: int
    passed: int
    p_hat: float | None
    p_lower: float
    confidence: float
    bound: str
    best_demonstration: str | None
    dominant_failure: str | None
    demonstrations: tuple[tuple[str, int, int], ...]

    @property
    def centre(self) -> tuple[float, float]:
        return (sum(self.x_range) / 2.0, sum(self.y_range) / 2.0)

    @property
    def size_m(self) -> tuple[float, float]:
        return (self.x_range[1] - self.x_range[0], self.y_range[1] - self.y_range[0])


def _region(doc: Mapping[str, Any], i: int) -> RegionView:
    try:
        x0, x1 = (float(v) for v in doc["x_range"])
        y0, y1 = (float(v) for v in doc["y_range"])
        covering = tuple(
            (str(d["name"]), int(d["passed"]), int(d.get("used", 0)))
            for d in doc.get("demonstrations", [])
        )
        p_hat = doc.get("p_hat")
        return RegionView(
            label=str(doc.get("label", f"region {i}")),
            x_range=(x0, x1),
            y_range=(y0, y1),
            instances=int(doc["instances"]),
            passed=int(doc["passed"]),
            p_hat=None if p_hat is None else float(p_hat),
            p_lower=float(doc["p_lower"]),
            confidence=float(doc["confidence"]),
            bound=str(doc.get("bound", "")),
            best_demonstration=doc.get("best_demonstration"),
            dominant_failure=doc.get("dominant_failure"),
            demonstrations=covering,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInputError(f"coverage region {i} is not readable: {exc!r}") from None


@dataclass(frozen=True)
class CoverageView:
    """A library's coverage (``coverage.json``).

    Attributes:
        regions: Its regions, in the file's order.
        library: The recordings evaluated.
        next_where: Where to record the next demonstration, for people (``""``: not said).
        name: The library's name, if the file gives one.
        instances_done: Instances planned so far (an evaluation still running), or ``None``
            (a finished evaluation's file).
        instances_total: Instances it plans in all, or ``None``.
    """

    regions: tuple[RegionView, ...]
    library: tuple[str, ...] = ()
    next_where: str = ""
    name: str = ""
    instances_done: int | None = None
    instances_total: int | None = None

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> CoverageView:
        """The view of :func:`planner.library.coverage_to_dict`'s content.

        Raises:
            InvalidInputError: Not a coverage (no regions, or a region without its figures).
        """
        if not isinstance(doc, Mapping) or not isinstance(doc.get("regions"), list):
            raise InvalidInputError("not a library coverage: it has no 'regions' list")
        regions = tuple(_region(r, i) for i, r in enumerate(doc["regions"]))
        if not regions:
            raise InvalidInputError("the library coverage has no regions")
        nxt = doc.get("next_demonstration") or {}
        where = ""
        if nxt:
            pose = nxt.get("bowl_pose", {})
            label = nxt.get("region", {}).get("label", "")
            x, y = float(pose.get("x", math.nan)), float(pose.get("y", math.nan))
            yaw_deg = math.degrees(float(pose.get("yaw", 0.0)))
            where = (
                f"Record the next demonstration in region {label}, bowl at x = {x:.3f}, "
                f"y = {y:.3f} m, yaw {yaw_deg:.0f}°."
            )
        done, total = doc.get("instances_done"), doc.get("instances_total")
        return cls(
            regions=regions,
            library=tuple(str(n) for n in doc.get("library", [])),
            next_where=where,
            name=str(doc.get("name", "")),
            instances_done=None if done is None else int(done),
            instances_total=None if total is None else int(total),
        )

    @classmethod
    def from_json(cls, text: str | bytes) -> CoverageView:
        """The view of a ``coverage.json`` file's text.

        Raises:
            InvalidInputError: Not JSON, or not a coverage.
        """
        try:
            doc = json.loads(text)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InvalidInputError(f"coverage.json is not JSON: {exc}") from None
        return cls.from_dict(doc)

    @property
    def colors(self) -> np.ndarray:
        """Each region's colour (N, 3), from its ``p_lower`` (grey: no instance yet)."""
        return np.array(
            [coverage_rgb(r.p_lower) if r.instances else MAP_PENDING_RGB for r in self.regions],
            dtype=np.uint8,
        )

    def summary(self) -> str:
        """One paragraph for the folder: the library, its weakest region, the next one."""
        weakest = min(self.regions, key=lambda r: r.p_lower)
        head = f"**{self.name or 'Library'}**: {len(self.library)} recording(s), "
        head += f"{len(self.regions)} regions; lowest p_lower {weakest.p_lower:.2f} "
        head += f"({weakest.label})."
        if self.instances_done is not None and self.instances_done != self.instances_total:
            return (
                head + f"  \nEvaluating: {self.instances_done} of {self.instances_total} instances…"
            )
        return head + (f"  \n{self.next_where}" if self.next_where else "")


def region_markdown(region: RegionView) -> str:
    """The figures of one region, for the folder (after a click on it)."""
    p_hat = "—" if region.p_hat is None else f"{region.p_hat:.2f}"
    lines = [
        f"**Region {region.label}**: x {region.x_range[0]:.3f}–{region.x_range[1]:.3f} m, "
        f"y {region.y_range[0]:.3f}–{region.y_range[1]:.3f} m",
        f"{region.passed} of {region.instances} instances passed · p_hat {p_hat} · "
        f"p_lower {region.p_lower:.2f} ({region.bound}, {region.confidence:.0%} confidence)",
        f"Best recording: {region.best_demonstration or '—'} · dominant failure: "
        f"{region.dominant_failure or '—'}",
    ]
    if region.demonstrations:
        lines.append(
            "Recordings: "
            + ", ".join(
                f"{n} {p}/{region.instances} (used {u})" for n, p, u in region.demonstrations
            )
        )
    return "  \n".join(lines)


class CoverageDrawing:
    """The coverage map of one tab (drawn under ``/coverage``).

    Args:
        scene: The tab's scene.
        on_pick: Called with the region a user clicks.
    """

    def __init__(self, scene: viser.SceneApi, on_pick: Callable[[RegionView], None]) -> None:
        self._on_pick = on_pick
        self._grid = CellGrid(scene, "/coverage", self._clicked, lift_m=LIFT_M)
        self.coverage: CoverageView | None = None

    @property
    def shown(self) -> bool:
        return self._grid.shown

    @property
    def colors(self) -> np.ndarray:
        """The regions' colours as sent (N, 3)."""
        return self._grid.colors

    @property
    def centres(self) -> np.ndarray:
        """The regions' centres (N, 2) [m]."""
        return self._grid.centres.copy()

    def show(self, coverage: CoverageView) -> None:
        """Draw ``coverage``'s regions, coloured by ``p_lower``.

        Regions of different sizes are drawn at the size of the first (the evaluation's
        regions are one grid)."""
        centres = np.array([r.centre for r in coverage.regions])
        same = self.coverage is not None and np.array_equal(centres, self._grid.centres)
        self.coverage = coverage
        if same and self._grid.shown:  # an evaluation filling in: only the colours change
            self._grid.paint(coverage.colors)
        else:
            self._grid.lay_out(centres, coverage.regions[0].size_m, coverage.colors)

    def remove(self) -> None:
        self._grid.remove()
        self.coverage = None

    def pick(self, i: int) -> RegionView:
        """Region ``i`` as if a user clicked it."""
        assert self.coverage is not None
        region = self.coverage.regions[i]
        self._on_pick(region)
        return region

    def _clicked(self, i: int) -> None:
        self.pick(i)
