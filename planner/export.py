"""Plans out of the process: a JSON document and a Baxter playback CSV.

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

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.defaults import PLAYBACK_SPEED_FRACTION
from planner.demonstration import JointRecording, container_to_json, format_joint_angles
from planner.errors import InvalidInputError, NotExportableError
from planner.se3 import quat_wxyz
from planner.tasks.rules import rules_for
from planner.transfer import Plan, PlanReport

if TYPE_CHECKING:  # planner.timing loads toppra (and matplotlib, ~0.6 s): only when timing
    from planner.timing import Timing

DEFAULT_SPEED_FRACTION = PLAYBACK_SPEED_FRACTION  # planner.timing's default, without its import

__all__ = [
    "check_exportable",
    "export_refusal",
    "path_recording",
    "path_to_csv",
    "plan_recording",
    "plan_to_csv",
    "plan_to_dict",
    "pose_to_dict",
    "recording_from_timing",
    "report_from_dict",
    "report_to_dict",
    "timing_to_dict",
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


def report_to_dict(report: PlanReport) -> dict[str, Any]:
    """The ``"report"`` section of a plan document: the report's fields, and
    ``export_refusal`` (:func:`export_refusal`); :func:`report_from_dict` reads it back."""
    return {
        **dataclasses.asdict(report),
        "colliding_steps": list(report.colliding_steps),
        "export_refusal": export_refusal(report),
    }


def report_from_dict(doc: Mapping[str, Any]) -> PlanReport:
    """The :class:`PlanReport` of a plan document's ``"report"`` section (stored plans).

    Fields missing from older documents take their defaults.

    Raises:
        InvalidInputError: A required field is missing.
    """
    names = {f.name for f in dataclasses.fields(PlanReport)}
    values = {k: v for k, v in doc.items() if k in names}
    if "colliding_steps" in values:
        values["colliding_steps"] = tuple(int(i) for i in values["colliding_steps"])
    try:
        return PlanReport(**values)
    except TypeError as exc:
        raise InvalidInputError(f"not a plan report: {exc}") from None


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
    q: np.ndarray, template: JointRecording, speed_fraction: float = DEFAULT_SPEED_FRACTION
) -> JointRecording:
    """A joint path (M, 7) [rad] as a recording whose right arm and grippers come from
    ``template``'s first row (not checked: see :func:`path_to_csv`)."""
    from planner.timing import time_parametrize

    return recording_from_timing(time_parametrize(q, speed_fraction), template)


def plan_recording(
    plan: Plan, template: JointRecording, speed_fraction: float = DEFAULT_SPEED_FRACTION
) -> JointRecording:
    """:func:`path_recording` of the plan's joint path."""
    return path_recording(plan.q, template, speed_fraction)


def path_to_csv(
    q: np.ndarray,
    report: PlanReport,
    template: JointRecording,
    speed_fraction: float = DEFAULT_SPEED_FRACTION,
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
    speed_fraction: float = DEFAULT_SPEED_FRACTION,
    force: bool = False,
) -> str:
    """:func:`path_to_csv` of a plan.

    Raises:
        NotExportableError: The plan did not pass its checks and ``force`` is false.
    """
    return path_to_csv(plan.q, plan.report, template, speed_fraction, force)


def timing_to_dict(timing: Timing) -> dict[str, float]:
    """The timing's summary: speed fraction, duration [s], rate [Hz], peak fractions."""
    peak_v, peak_a = timing.peak_fractions
    return {
        "speed_fraction": timing.speed_fraction,
        "duration_s": timing.duration_s,
        "rate_hz": 100.0,
        "peak_velocity_fraction": peak_v,
        "peak_acceleration_fraction": peak_a,
    }


def pose_to_dict(T: np.ndarray) -> dict[str, list[float]]:
    """``{"position": [x, y, z] [m], "wxyz": [w, x, y, z]}`` of a pose (4, 4)."""
    return {
        "position": [float(v) for v in T[:3, 3]],
        "wxyz": [float(v) for v in quat_wxyz(T[:3, :3])],
    }


def plan_to_dict(
    plan: Plan, include_path: bool = True, speed_fraction: float = DEFAULT_SPEED_FRACTION
) -> dict[str, Any]:
    """JSON-ready document of a plan with a top-level ``report`` (its fields, and
    ``export_refusal``: why the plan may not leave for the robot, or ``None``), its
    ``timing`` at ``speed_fraction`` (:func:`timing_to_dict`) and, with the path, each row's
    time on the clock of the playback CSV at that speed (``path.time_s`` [s])."""
    inst = plan.instance
    from planner.timing import time_parametrize

    timing = time_parametrize(plan.q, speed_fraction)
    doc: dict[str, Any] = {
        "method": plan.method.value,
        "report": report_to_dict(plan.report),
        "timing": timing_to_dict(timing),
        "instance": {
            "primary": container_to_json(inst.primary),
            "passive": container_to_json(inst.passive),
            "T_world_passive": np.asarray(inst.T_world_passive).tolist(),
        },
        "T_primary_cframe": plan.T_primary_cframe.tolist(),
        "T_world_passive_cframe": plan.T_world_passive_cframe.tolist(),
        "T_gripper_primary": plan.T_gripper_primary.tolist(),
        "guiding_poses": [pose_to_dict(T) for T in plan.guiding_T_world_gripper],
    }
    if include_path:
        doc["path"] = {
            "q": plan.q.tolist(),
            "time_s": timing.row_time_s.tolist(),
            "gripper_position": plan.T_world_gripper[:, :3, 3].tolist(),
            "cframe_position": plan.T_world_primary_cframe[:, :3, 3].tolist(),
            "tilt_deg": plan.checks.tilt_deg.tolist(),
            "inside_rim": plan.checks.inside_rim.tolist(),
            "segment": plan.segment.tolist(),
        }
    return doc
