"""The tilt plot: the held object's tilt over path progress, one line per shown plan, the
stretches where it collides shaded, and a playhead at the replayed row.

A pour plots the primary's axis against the pouring threshold; a scoop the tool bowl's axis
against the level tolerance of its carry (:func:`plot_caption` says which).

The y range is set explicitly with every new set of plans: viser's chart keeps its scales
across data pushes (``resetScales=false``), so an auto-ranged axis would keep the range of
the plot before (a 106° pour drawn in the 0–40° frame of the empty plot).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from viser import uplot

from app.scene.plan_view import METHOD_TITLES, PlanView
from app.scene.style import COLLISION_RGB, METHOD_RGB, THRESHOLD_RGB, rgb_css
from planner.defaults import TILT_THRESHOLD_DEG

__all__ = ["PLOT_SAMPLES", "TiltPlot", "plot_caption", "tilt_plot"]

PLOT_SAMPLES = 301  # points along path progress 0–100 %
METHODS = ("cframe", "baseline")
PLAYHEAD_RGB = (30, 41, 59)
# Both methods often tilt alike: the baseline is drawn thin and dashed over a wide C-frame
# line, so equal curves still show both colours.
LINE_WIDTH = {"cframe": 4.0, "baseline": 1.75}
BASELINE_DASH = (7.0, 4.0)


def _rgba_css(rgb: tuple[int, int, int], alpha: float) -> str:
    return f"rgba({rgb[0]}, {rgb[1]}, {rgb[2]}, {alpha})"


@dataclass(frozen=True)
class TiltPlot:
    """What the chart shows: its series, its data without the playhead, the y range.

    Attributes:
        series: x, one tilt line per method, one shaded band of collisions per method, the
            pouring threshold, the playhead.
        data: One array (PLOT_SAMPLES,) per series; the playhead's is zero.
        y_max_deg: Top of the y axis [deg].
    """

    series: tuple[uplot.Series, ...]
    data: tuple[np.ndarray, ...]
    y_max_deg: float

    @property
    def scales(self) -> dict[str, uplot.Scale]:
        return {
            "x": uplot.Scale(time=False, auto=False, range=(0.0, 100.0)),
            "y": uplot.Scale(auto=False, range=(0.0, self.y_max_deg)),
        }

    def with_playhead(self, progress: float | None) -> tuple[np.ndarray, ...]:
        """The data with the playhead at ``progress`` ∈ [0, 1] of the path (``None``: none)."""
        head = np.zeros(PLOT_SAMPLES, dtype=np.float32)
        if progress is not None:
            head[self.playhead_sample(progress)] = self.y_max_deg
        return (*self.data[:-1], head)

    @staticmethod
    def playhead_sample(progress: float) -> int:
        """Sample of the plot nearest to ``progress`` ∈ [0, 1] of the path."""
        return round(float(np.clip(progress, 0.0, 1.0)) * (PLOT_SAMPLES - 1))


def _scoop(views: Mapping[str, PlanView]) -> bool:
    return any(v.task == "scoop" for v in views.values())


def plot_caption(views: Mapping[str, PlanView]) -> str:
    """What the plot shows, for people (the plot's own title is fixed when it is made)."""
    if not _scoop(views):
        return (
            "Plotted: the held container's tilt from vertical; it pours past the dashed threshold."
        )
    parts = []
    for view in views.values():
        r = view.report
        parts.append(
            f"{view.title}: largest tilt while carried {r.max_carry_tilt_deg:.1f}° "
            f"(level within {r.level_tolerance_deg:.0f}°)"
        )
    return (
        "Plotted: the tool bowl's tilt from vertical; from leaving the contents to the end it "
        "must stay under the dashed level tolerance. " + "; ".join(parts) + "."
    )


def tilt_plot(views: Mapping[str, PlanView]) -> TiltPlot:
    """The plot of ``views`` (by method); empty lines for methods not shown."""
    x = np.linspace(0.0, 100.0, PLOT_SAMPLES)
    scoop = _scoop(views)
    threshold = TILT_THRESHOLD_DEG
    tilts: dict[str, np.ndarray] = {}
    hits: dict[str, np.ndarray] = {}
    for method in METHODS:
        view = views.get(method)
        if view is None:
            tilts[method] = np.zeros_like(x)
            hits[method] = np.zeros_like(x, dtype=bool)
            continue
        progress = np.linspace(0.0, 100.0, view.steps)
        tilts[method] = np.interp(x, progress, view.tilt_deg)
        rows = np.clip(np.round(x / 100.0 * (view.steps - 1)).astype(int), 0, view.steps - 1)
        bad = np.zeros(view.steps, dtype=bool)
        bad[list(view.colliding_steps) + list(view.table_steps)] = True
        hits[method] = bad[rows]
        r = view.report
        threshold = r.level_tolerance_deg if scoop else r.tilt_threshold_deg
    top = max([threshold, *(float(t.max()) for t in tilts.values())])
    y_max = float(math.ceil(top * 1.1 / 10.0) * 10.0)
    series: list[uplot.Series] = [uplot.Series(label="path [%]")]
    data: list[np.ndarray] = [x]
    for method in METHODS:
        line = uplot.Series(
            label=f"{METHOD_TITLES[method]} {'bowl ' if scoop else ''}tilt [°]",
            stroke=rgb_css(METHOD_RGB[method]),
            width=LINE_WIDTH[method],
            show=method in views,
        )
        if method == "baseline":
            line["dash"] = BASELINE_DASH
        series.append(line)
        data.append(tilts[method])
    for method in METHODS:
        series.append(
            uplot.Series(
                label=f"{METHOD_TITLES[method]} colliding",
                stroke=_rgba_css(COLLISION_RGB, 0.0),
                fill=_rgba_css(COLLISION_RGB, 0.22 if method == "cframe" else 0.14),
                width=0,
                points={"show": False},
                show=bool(hits[method].any()),
            )
        )
        data.append(np.where(hits[method], y_max, 0.0))
    series.append(
        uplot.Series(
            label="level tolerance" if scoop else "pour threshold",
            stroke=rgb_css(THRESHOLD_RGB),
            width=1,
            dash=(4.0, 4.0),
        )
    )
    data.append(np.full_like(x, threshold))
    series.append(
        uplot.Series(
            label="replay",
            stroke=rgb_css(PLAYHEAD_RGB),
            width=1.5,
            points={"show": False},
            show=bool(views),
        )
    )
    data.append(np.zeros_like(x))
    # float32: the chart is redrawn from the whole data at every playhead move (half the bytes).
    return TiltPlot(tuple(series), tuple(d.astype(np.float32) for d in data), y_max)
