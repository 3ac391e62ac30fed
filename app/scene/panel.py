"""The control panel of one tab: every widget, in the order the panel shows them.

:class:`Panel` only builds the widgets; :class:`~app.scene.session.SceneSession` connects
them to what they do. Each attribute is named after the control's label.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import viser
from viser import uplot

from app.scene.containers import ContainerControls
from app.scene.plot import tilt_plot
from app.scene.state import LIP_CHOICES, METHOD_CHOICES
from app.scene.verdict import verdict_markdown
from planner.presets import Preset
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M

__all__ = ["Panel"]


class Panel:
    """The widgets of one tab's panel.

    Args:
        gui: The tab's GUI.
        demo_names: Demonstration picker's choices (the first is selected).
        presets: Container presets for the pickers.
    """

    def __init__(
        self, gui: viser.GuiApi, demo_names: Sequence[str], presets: Mapping[str, Preset]
    ) -> None:
        with gui.add_folder("Task"):
            self.demo = gui.add_dropdown(
                "Demonstration", options=tuple(demo_names), initial_value=demo_names[0]
            )
            self.method = gui.add_dropdown(
                "Method", options=tuple(METHOD_CHOICES), initial_value="C-frame"
            )
            self.lip = gui.add_dropdown(
                "Lip rule",
                options=tuple(LIP_CHOICES),
                initial_value=next(iter(LIP_CHOICES)),
                hint="where the new primary pours from: placed like the demonstrated lip "
                "(least turn of the grasp), or the paper's rule (the rim point towards the "
                "passive)",
            )
            self.plan = gui.add_button("Plan", color="green", hint="transfer and plan")
            self.auto = gui.add_checkbox("Auto-replan", initial_value=False)
            self.status = gui.add_markdown("")
        with gui.add_folder("Verdict"):
            self.verdict = gui.add_markdown(verdict_markdown([]))
            series, data = tilt_plot({})
            self.plot = gui.add_uplot(
                data,
                series,
                aspect=1.6,
                title="Tilt of the primary over the path",
                scales={"x": uplot.Scale(time=False)},
                axes=(uplot.Axis(label="path [%]"), uplot.Axis(label="tilt [°]")),
                legend=uplot.Legend(show=True, live=False),
            )
        with gui.add_folder("Replay"):
            self.replay = gui.add_button_group("Replay", ("Play", "Pause", "Restart"))
            self.step = gui.add_slider(
                "Replay step", min=0, max=1, step=1, initial_value=0, disabled=True
            )
            self.speed = gui.add_slider(
                "Speed [×]", min=0.25, max=4.0, step=0.25, initial_value=1.0
            )
            self.csv = gui.add_button("Download plan CSV", disabled=True)
            self.csv_note = gui.add_markdown("")
        with gui.add_folder("Passive container (on the table)"):
            self.passive = ContainerControls(gui, "Passive", "passive", presets)
            (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
            self.x = gui.add_slider("Passive x [m]", min=x0, max=x1, step=0.005, initial_value=x0)
            self.y = gui.add_slider("Passive y [m]", min=y0, max=y1, step=0.005, initial_value=y0)
            self.yaw = gui.add_slider(
                "Passive yaw [°]", min=-180.0, max=180.0, step=1.0, initial_value=0.0
            )
        with gui.add_folder("Primary container (held)"):
            self.primary = ContainerControls(gui, "Primary", "primary", presets)
            self.reset_start = gui.add_button(
                "Reset start pose", hint="back to the demonstration's first configuration"
            )
        with gui.add_folder("Open a plan", expand_by_default=False):
            self.plan_id = gui.add_text("Plan id", initial_value="")
            self.open = gui.add_button("Open plan")
        with gui.add_folder("Show", expand_by_default=False):
            self.show_guiding = gui.add_checkbox("Guiding poses", initial_value=True)
            self.show_frames = gui.add_checkbox("C-frames", initial_value=True)
            self.show_path = gui.add_checkbox("Tool path", initial_value=True)
