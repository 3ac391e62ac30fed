"""The control panel of one tab: every widget, folder by folder, in the order shown.

Each folder is one class that only builds its widgets (attributes named after the controls'
labels); the controller of the same name in :mod:`app.scene.controllers` binds them to what
they do. Folders that are not needed to plan start closed, so the panel stays short and off
the work area.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import viser
from viser import uplot

from app.scene.camera import PRESETS
from app.scene.containers import ContainerControls
from app.scene.coverage import coverage_legend
from app.scene.plot import plot_caption, tilt_plot
from app.scene.state import LIP_CHOICES, METHOD_CHOICES
from app.scene.style import legend_markdown
from app.scene.upload import DETECT_TASK, PAPER_PASSIVE, PAPER_PRIMARY, TASK_CHOICES
from app.scene.verdict import verdict_markdown
from app.service.evaluations import MAX_INSTANCES_PER_REGION, MAX_REGION_SIDE
from planner.feasibility import DEFAULT_GRID, MAX_GRID_SIDE
from planner.presets import Preset
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M

__all__ = [
    "ANY_RECORDING",
    "MAP_METHODS",
    "CoverageFolder",
    "MapFolder",
    "OpenPlanFolder",
    "Panel",
    "PassiveFolder",
    "PrimaryFolder",
    "ReplayFolder",
    "TaskFolder",
    "UploadFolder",
    "VerdictFolder",
    "ViewFolder",
]

# The demonstration picker's entry that plans from every stored recording of the task's kind.
ANY_RECORDING = "Any recording (library)"
# Feasibility-map method picker label → method.
MAP_METHODS: Mapping[str, str] = {"C-frame": "cframe", "Baseline": "baseline"}


def _names(presets: Mapping[str, Preset], role: str) -> list[str]:
    """Display names of the presets usable as ``role``, sorted."""
    return sorted(p.display_name for p in presets.values() if p.role in (role, "either"))


class TaskFolder:
    """What to transfer and how; **Plan**, **Save**, the status line."""

    def __init__(self, gui: viser.GuiApi, demo_names: Sequence[str]) -> None:
        with gui.add_folder("Task"):
            self.demo = gui.add_dropdown(
                "Demonstration",
                options=(*demo_names, ANY_RECORDING),
                initial_value=demo_names[0],
                hint="a stored recording, or any recording of the same task kind: the "
                "library ranks them for the task and plans with the first that passes",
            )
            self.kind = gui.add_markdown("")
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
            self.save = gui.add_button(
                "Save", disabled=True, hint="store the shown plan(s) like an API plan"
            )
            self.auto = gui.add_checkbox("Auto-replan", initial_value=False)
            self.status = gui.add_markdown("")


class VerdictFolder:
    """The verdict table and the tilt plot of the shown plans."""

    def __init__(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("Verdict"):
            self.verdict = gui.add_markdown(verdict_markdown([]))
            plot = tilt_plot({})
            self.plot = gui.add_uplot(
                plot.data,
                plot.series,
                aspect=1.7,
                title="Tilt of the held object over the path",
                scales=plot.scales,
                axes=(uplot.Axis(label="path [%]"), uplot.Axis(label="tilt [°]")),
                legend=uplot.Legend(show=True, live=False),
            )
            self.plot_note = gui.add_markdown(plot_caption({}))


class ReplayFolder:
    """Replay buttons, the step slider with the collision badge under it (in view while the
    slider is dragged), the speed and the CSV download."""

    def __init__(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("Replay"):
            self.replay = gui.add_button_group("Replay", ("Play", "Pause", "Restart"))
            self.step = gui.add_slider(
                "Replay step", min=0, max=1, step=1, initial_value=0, disabled=True
            )
            self.badge = gui.add_markdown("")
            self.speed = gui.add_slider(
                "Speed [×]", min=0.25, max=4.0, step=0.25, initial_value=1.0
            )
            self.csv = gui.add_button("Download plan CSV", disabled=True)
            self.csv_note = gui.add_markdown("")


class MapFolder:
    """The feasibility map's switch, method, grid and progress."""

    def __init__(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("Feasibility map", expand_by_default=False):
            self.show = gui.add_checkbox(
                "Show feasibility map",
                initial_value=False,
                hint="plan every cell of a grid of passive positions; click a cell to move the "
                "passive there",
            )
            self.method = gui.add_dropdown(
                "Map method", options=tuple(MAP_METHODS), initial_value="C-frame"
            )
            self.nx = gui.add_slider(
                "Map cells x", min=2, max=MAX_GRID_SIDE, step=1, initial_value=DEFAULT_GRID[0]
            )
            self.ny = gui.add_slider(
                "Map cells y", min=2, max=MAX_GRID_SIDE, step=1, initial_value=DEFAULT_GRID[1]
            )
            self.cancel = gui.add_button("Cancel map", disabled=True)
            self.progress = gui.add_markdown("")


class CoverageFolder:
    """The library's coverage map: evaluate the stored recordings of the task's kind (a job
    of the service), or open a ``coverage.json`` (or the shipped library's); the figures of a
    clicked region."""

    def __init__(self, gui: viser.GuiApi, shipped_available: bool) -> None:
        with gui.add_folder("Library coverage", expand_by_default=False):
            self.evaluate = gui.add_button(
                "Evaluate the library",
                hint="plan seeded instances in every region with the stored recordings of "
                "this task's kind and the containers shown; each region's lower confidence "
                "bound of success colours it",
            )
            self.side = gui.add_slider(
                "Regions per side", min=1, max=MAX_REGION_SIDE, step=1, initial_value=4
            )
            self.instances = gui.add_slider(
                "Instances per region",
                min=1,
                max=MAX_INSTANCES_PER_REGION,
                step=1,
                initial_value=2,
            )
            self.cancel = gui.add_button("Cancel evaluation", disabled=True)
            self.open = gui.add_upload_button(
                "Open coverage.json",
                hint="the coverage.json of `motion-transfer library evaluate`: where on the "
                "table the library works, with a lower confidence bound per region",
            )
            self.shipped = gui.add_button(
                "Shipped library's coverage",
                disabled=not shipped_available,
                hint="the committed evaluation of the shipped demonstrations",
            )
            self.hide = gui.add_button("Hide coverage", disabled=True)
            self.summary = gui.add_markdown("")
            self.region = gui.add_markdown("")
            self.legend = gui.add_markdown(coverage_legend())


class PassiveFolder:
    """The passive container's shape and its pose on the table."""

    def __init__(self, gui: viser.GuiApi, presets: Mapping[str, Preset]) -> None:
        with gui.add_folder("Passive container (on the table)"):
            self.container = ContainerControls(gui, "Passive", "passive", presets)
            (x0, x1), (y0, y1) = PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
            self.x = gui.add_slider("Passive x [m]", min=x0, max=x1, step=0.005, initial_value=x0)
            self.y = gui.add_slider("Passive y [m]", min=y0, max=y1, step=0.005, initial_value=y0)
            self.yaw = gui.add_slider(
                "Passive yaw [°]", min=-180.0, max=180.0, step=1.0, initial_value=0.0
            )


class PrimaryFolder:
    """The held container's shape and the start pose."""

    def __init__(self, gui: viser.GuiApi, presets: Mapping[str, Preset]) -> None:
        with gui.add_folder("Primary container (held)"):
            self.held_note = gui.add_markdown("")
            self.container = ContainerControls(gui, "Primary", "primary", presets)
            self.reset_start = gui.add_button(
                "Reset start pose", hint="back to the demonstration's first configuration"
            )


class ViewFolder:
    """Camera presets, what is drawn, the legend."""

    def __init__(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("View", expand_by_default=False):
            self.camera = gui.add_button_group("Camera", (*PRESETS, "Follow"))
            self.follow_note = gui.add_markdown("")
            self.show_guiding = gui.add_checkbox("Guiding poses", initial_value=True)
            self.show_demo_guiding = gui.add_checkbox(
                "Demonstration's poses",
                initial_value=False,
                hint="the recorded guiding poses, where the demonstration's passive stood",
            )
            self.show_frames = gui.add_checkbox("C-frames", initial_value=True)
            self.show_path = gui.add_checkbox("Tool path", initial_value=True)
            self.legend = gui.add_markdown(legend_markdown(("cframe",), False))


class UploadFolder:
    """A demonstration folder uploaded file by file."""

    def __init__(self, gui: viser.GuiApi, presets: Mapping[str, Preset]) -> None:
        with gui.add_folder("Upload a demonstration", expand_by_default=False):
            self.upload = gui.add_upload_button(
                "Add a file",
                hint="joint_angles.csv, object_poses.csv and, optionally, task.json or the "
                "lab's geometry.txt; one file at a time",
            )
            self.files = gui.add_markdown("")
            self.name = gui.add_text("Name", initial_value="")
            self.task = gui.add_dropdown(
                "Task",
                options=tuple(TASK_CHOICES),
                initial_value=DETECT_TASK,
                hint="pour or scoop; detected from the recording (what the held object does at "
                "the passive) unless declared here or in task.json",
            )
            # Shown while no task.json or geometry.txt is in hand: the sizes to assume.
            self.assumed = gui.add_markdown("", visible=False)
            self.assumed_primary = gui.add_dropdown(
                "Held object",
                options=(PAPER_PRIMARY, *_names(presets, "primary")),
                initial_value=PAPER_PRIMARY,
                visible=False,
            )
            self.assumed_passive = gui.add_dropdown(
                "Passive object",
                options=(PAPER_PASSIVE, *_names(presets, "passive")),
                initial_value=PAPER_PASSIVE,
                visible=False,
            )
            self.add = gui.add_button("Add demonstration", disabled=True)


class OpenPlanFolder:
    """Open a stored plan by id."""

    def __init__(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("Open a plan", expand_by_default=False):
            self.plan_id = gui.add_text("Plan id", initial_value="")
            self.open = gui.add_button("Open plan")


class Panel:
    """The folders of one tab's panel, built in the order shown.

    Args:
        gui: The tab's GUI.
        demo_names: Demonstration picker's choices (the first is selected).
        presets: Container presets for the pickers.
        shipped_coverage: The shipped library's ``coverage.json`` is there to open.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        demo_names: Sequence[str],
        presets: Mapping[str, Preset],
        shipped_coverage: bool = True,
    ) -> None:
        self.task = TaskFolder(gui, demo_names)
        self.verdict = VerdictFolder(gui)
        self.replay = ReplayFolder(gui)
        self.map = MapFolder(gui)
        self.coverage = CoverageFolder(gui, shipped_coverage)
        self.passive = PassiveFolder(gui, presets)
        self.primary = PrimaryFolder(gui, presets)
        self.view = ViewFolder(gui)
        self.upload = UploadFolder(gui, presets)
        self.open_plan = OpenPlanFolder(gui)
