"""Plans out of the process as a Baxter playback CSV (the JSON document is
:mod:`planner.document`).

The CSV is the recorder layout of REFERENCE §4 (what Rethink's
``joint_trajectory_file_playback.py`` plays): the planned left-arm path, time-parametrised
within the joint velocity and acceleration limits × a speed fraction and sampled at 100 Hz
(:mod:`planner.timing`), the right arm and both grippers held at the demonstration's first
recorded values.

Only a plan that passed its checks leaves as a playback file (:func:`export_refusal`):
:func:`plan_to_csv` raises :class:`~planner.errors.NotExportableError` for any other unless
forced. The CSV itself cannot carry a mark (a comment line would break Rethink's reader), so
whoever forces an export marks it beside the file (the CLI writes ``<name>.UNCHECKED.txt``,
the API answers with an ``X-Motion-Transfer-Unchecked`` header).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planner.defaults import PLAYBACK_SPEED_FRACTION
from planner.demonstration import JointRecording, format_joint_angles
from planner.errors import NotExportableError
from planner.tasks.rules import rules_for
from planner.transfer import Plan, PlanReport

if TYPE_CHECKING:  # planner.timing imports toppra when it times a path: only when timing
    from planner.timing import Timing

__all__ = [
    "check_exportable",
    "export_refusal",
    "path_recording",
    "path_to_csv",
    "plan_recording",
    "plan_to_csv",
    "recording_from_timing",
]


def export_refusal(report: PlanReport) -> str | None:
    """Why a plan must not be played on the robot, in one line; ``None`` when it may, which
    is exactly when every check of its task kind passed (:attr:`PlanReport.passed`).

    A pour may leave only if it reached every guiding pose, the held container never
    touches the passive nor goes into the table, and it pours into the passive; a scoop if
    it reached, the tool never touches the passive's wall or bottom nor the table, its tip
    reaches the contents through the opening and the bowl is carried level
    (:mod:`planner.tasks.scoop`).
    """
    reasons = []
    if not report.reached_goal:
        reasons.append(f"it did not reach the goal ({report.status}: {report.message})")
    reasons += rules_for(report.task).refusal(report)
    return "; ".join(reasons) or None


def check_exportable(report: PlanReport) -> None:
    """Raises: NotExportableError: :func:`export_refusal` gives a reason."""
    reason = export_refusal(report)
    if reason is not None:
        raise NotExportableError(reason)


def recording_from_timing(timing: Timing, template: JointRecording) -> JointRecording:
    """The timed rows as a 100 Hz recording whose right arm and grippers come from
    ``template``'s first row."""
    n = len(timing.time_s)
    return JointRecording(
        time_s=timing.time_s,
        q_left=timing.q,
        q_right=np.repeat(np.asarray(template.q_right[:1]), n, axis=0),
        gripper_left=np.full(n, float(template.gripper_left[0])),
        gripper_right=np.full(n, float(template.gripper_right[0])),
    )


def path_recording(
    q: np.ndarray, template: JointRecording, speed_fraction: float = PLAYBACK_SPEED_FRACTION
) -> JointRecording:
    """A joint path (M, 7) [rad] as a recording whose right arm and grippers come from
    ``template``'s first row (not checked: see :func:`path_to_csv`)."""
    from planner.timing import time_parametrize

    return recording_from_timing(time_parametrize(q, speed_fraction), template)


def plan_recording(
    plan: Plan, template: JointRecording, speed_fraction: float = PLAYBACK_SPEED_FRACTION
) -> JointRecording:
    """:func:`path_recording` of the plan's joint path."""
    return path_recording(plan.q, template, speed_fraction)


def path_to_csv(
    q: np.ndarray,
    report: PlanReport,
    template: JointRecording,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
    force: bool = False,
) -> str:
    """A planned joint path (M, 7) [rad] with its report as a playback CSV in the recorder
    layout (a stored plan: the path and the report without the :class:`Plan`).

    Raises:
        NotExportableError: The plan did not pass its checks and ``force`` is false.
    """
    if not force:
        check_exportable(report)
    return format_joint_angles(path_recording(q, template, speed_fraction))


def plan_to_csv(
    plan: Plan,
    template: JointRecording,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
    force: bool = False,
) -> str:
    """:func:`path_to_csv` of a plan.

    Raises:
        NotExportableError: The plan did not pass its checks and ``force`` is false.
    """
    return path_to_csv(plan.q, plan.report, template, speed_fraction, force)
