"""The verdict folder: the verdict table and the tilt plot of the shown plans, with the plot's
playhead at the replayed row; a click on the plot seeks the replay there."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from app.scene.panel import VerdictFolder
from app.scene.plan_view import PlanView
from app.scene.plot import TiltPlot, plot_caption, tilt_plot
from app.scene.tab import Tab
from app.scene.verdict import verdict_markdown
from app.scene.viser_private import run_javascript

__all__ = ["SEEK_SCRIPT", "VerdictController", "bind"]

# A click on the tilt plot seeks the replay: the script finds the fraction of the plot's width
# clicked and types the matching step into the "Replay step" box, as a user would.
SEEK_SCRIPT = """
(() => {
  if (window.__motionTransferSeek) return;
  window.__motionTransferSeek = true;
  document.addEventListener("click", (e) => {
    const over = e.target.closest && e.target.closest(".u-over");
    if (!over) return;
    const label = [...document.querySelectorAll("label")]
      .find((l) => l.textContent.trim() === "Replay step");
    const row = label && label.closest(".mantine-Flex-root");
    const input = row && row.querySelector("input.mantine-NumberInput-input");
    const thumb = row && row.querySelector("[role=slider]");
    if (!input || !thumb || input.disabled) return;
    const r = over.getBoundingClientRect();
    const f = Math.min(1, Math.max(0, (e.clientX - r.left) / r.width));
    const max = Number(thumb.getAttribute("aria-valuemax") || 0);
    const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
    set.call(input, String(Math.round(f * max)));
    input.dispatchEvent(new Event("input", { bubbles: true }));
    input.dispatchEvent(new KeyboardEvent("keydown", { key: "Enter", bubbles: true }));
  }, true);
})();
"""


class VerdictController:
    def __init__(self, folder: VerdictFolder, tab: Tab) -> None:
        self._folder = folder
        self._tab = tab
        self._plot = tilt_plot({})
        self._playhead: int | None = None

    def enable_click_to_seek(self) -> None:
        run_javascript(self._tab.client, SEEK_SCRIPT)

    def show(self, views: Mapping[str, PlanView]) -> None:
        """Table and plot of ``views`` (empty: none), the playhead at their start."""
        self.show_table(list(views.values()))
        self._plot = tilt_plot(views)
        self._playhead = 0 if views else None
        with self._tab.client.atomic():
            # Series, scales and data in one update: the chart is rebuilt with its new y
            # range (see app.scene.plot).
            plot = self._folder.plot
            plot.series = self._plot.series
            plot.scales = self._plot.scales
            plot.data = self._plot.with_playhead(0.0 if views else None)
            self._folder.plot_note.content = plot_caption(views)

    def show_table(self, views: Sequence[PlanView]) -> None:
        self._folder.verdict.content = verdict_markdown(views)

    def move_playhead(self, progress: float) -> None:
        """The playhead at ``progress`` ∈ [0, 1] of the path (sent only if it moves)."""
        sample = TiltPlot.playhead_sample(progress)
        if sample != self._playhead:
            self._playhead = sample
            self._folder.plot.data = self._plot.with_playhead(progress)


def bind(folder: VerdictFolder, tab: Tab) -> VerdictController:
    return VerdictController(folder, tab)
