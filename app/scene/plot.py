"""The tilt plot: the primary's tilt over path progress, one line per shown plan."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from viser import uplot

from app.scene.plan_view import METHOD_TITLES, PlanView
from app.scene.style import METHOD_RGB, THRESHOLD_RGB, rgb_css
from planner.defaults import TILT_THRESHOLD_DEG

__all__ = ["PLOT_SAMPLES", "tilt_plot"]

PLOT_SAMPLES = 301  # points along path progress 0–100 %


def tilt_plot(
    views: Mapping[str, PlanView],
) -> tuple[tuple[uplot.Series, ...], tuple[np.ndarray, ...]]:
    """Series and data of the plot: tilt [°] over path progress [%] per method, and the
    pouring threshold."""
    x = np.linspace(0.0, 100.0, PLOT_SAMPLES)
    series: list[uplot.Series] = [uplot.Series(label="path")]
    data: list[np.ndarray] = [x]
    threshold = TILT_THRESHOLD_DEG
    for method in ("cframe", "baseline"):
        view = views.get(method)
        if view is not None:
            progress = np.linspace(0.0, 100.0, view.steps)
            data.append(np.interp(x, progress, view.tilt_deg))
            threshold = float(view.report["tilt_threshold_deg"])
        else:
            data.append(np.zeros_like(x))
        series.append(
            uplot.Series(
                label=f"{METHOD_TITLES[method]} tilt [°]",
                stroke=rgb_css(METHOD_RGB[method]),
                width=2,
                show=view is not None,
            )
        )
    series.append(
        uplot.Series(
            label="pour threshold", stroke=rgb_css(THRESHOLD_RGB), width=1, dash=(4.0, 4.0)
        )
    )
    data.append(np.full_like(x, threshold))
    return tuple(series), tuple(data)
