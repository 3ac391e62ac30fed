"""Response models of demonstrations and container presets: containers, poses, the task's
recognition, the scooping tool, the quality grade, guiding poses, C-frames and the checks of
the recorded path."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import Field

from app.api.schemas.base import Matrix4, TaskName, Vector3, Vector4, _Response
from planner.containers import Role

__all__ = [
    "CFramesOut",
    "ContainerOut",
    "DemonstrationDetail",
    "DemonstrationSummary",
    "GuidingOut",
    "ObjectOut",
    "PoseOut",
    "QualityOut",
    "RecognitionOut",
    "RecordedOut",
    "ToolOut",
]


class ContainerOut(_Response):
    a: float
    b: float
    n: float
    h: float
    wall_m: float


class ObjectOut(_Response):
    name: str
    display_name: str
    role: Role
    source: str
    container: ContainerOut


class PoseOut(_Response):
    position: Vector3
    wxyz: Vector4


class RecognitionOut(_Response):
    """How the task kind was decided."""

    declared: bool = Field(
        description="declared (task.json's `task`, or the upload's `task` field), not detected"
    )
    detected: TaskName | None = Field(
        description="what the recording alone shows (null when ambiguous)"
    )
    evidence: str = Field(description="what the recording does, one sentence for people")
    ambiguous: bool = Field(description="the recording does not say which task it is: declare it")
    warning: str = Field(
        description="a declared kind the recording contradicts, or the request to declare an "
        "ambiguous one; empty otherwise"
    )
    description: str = Field(description="all of it in one line for people")


class ToolOut(_Response):
    """A scoop's held tool."""

    description: str = Field(description="shape, sizes and where they come from, for people")
    estimated: bool = Field(description="estimated from the recording, not declared")
    shape: Literal["spoon", "cup"]
    bowl: ContainerOut
    handle_length_m: float
    handle_width_m: float
    tip_gripper_m: Vector3 = Field(description="the tip in left_gripper coordinates [m]")


class QualityOut(_Response):
    """How well a recording is likely to transfer (planner.quality): a probe of transfers
    onto its own objects at its recorded pose, at six cells of the lab's 4 × 4 workspace grid
    and at two other container sizes, planned with the default planner."""

    grade: Literal["good", "fair", "poor", "ungraded"] = Field(
        description="good: ≥ 75 % of the probe transfers pass every check; fair: ≥ 40 %; "
        "poor: fewer, or plans from it are refused; ungraded: too costly to probe (a replay "
        "of over 1000 tracker iterations)"
    )
    passed: int = Field(description="probe transfers that pass every check of the task")
    probes: int = Field(description="probe transfers planned (0: the planner refuses it)")
    reasons: list[str] = Field(
        description="why, for people, most frequent first (empty when every probe passed)"
    )
    summary: str = Field(description="the grade, the count and the first reason in one line")
    probe_time_s: float = Field(description="CPU time of the probe [s]")


class DemonstrationSummary(_Response):
    id: int
    name: str
    builtin: bool
    created_at: datetime
    description: str
    rows: int
    duration_s: float
    rate_hz: float
    primary: ContainerOut
    passive: ContainerOut
    T_world_passive: Matrix4
    task: TaskName = Field(description="what the demonstration does: pour or scoop")
    recognition: RecognitionOut
    tool: ToolOut | None = Field(description="scoops: the held tool (declared or estimated)")


class GuidingOut(_Response):
    rows: list[int] = Field(description="recording rows of the guiding poses")
    n_segments: int
    T_world_gripper: list[PoseOut]
    T_passive_gripper: list[PoseOut]


class CFramesOut(_Response):
    T_primary_cframe: PoseOut = Field(description="Cr^d in the primary's base frame")
    T_passive_cframe: PoseOut = Field(description="Cs^d in the passive's base frame")
    lowest_row: int
    lip_world: Vector3


class RecordedOut(_Response):
    """Checks of the recorded path itself, with the demonstration's own lip and passive."""

    pours_in: bool = Field(description="the person's pour goes into the passive")
    collision_free: bool = Field(description="the held primary never touches the passive")
    table_collision_free: bool = Field(description="… nor the table")
    max_tilt_deg: float = Field(description="largest tilt of the primary from vertical [deg]")
    max_tilt_outside_deg: float = Field(
        description="largest tilt while the lip is outside the passive's rim [deg]"
    )
    pour_rows: list[int] | None = Field(
        description="first and last recording row tilted past the threshold near the passive "
        "(the region of interest always covers them), or null"
    )


class DemonstrationDetail(DemonstrationSummary):
    plan_count: int
    quality: QualityOut | None = Field(
        default=None,
        description="how well it is likely to transfer, and why; graded at upload (the "
        "shipped ones on first read: null until the background probe has run)",
    )
    q_start: list[float]
    guiding: GuidingOut
    cframes: CFramesOut
    T_gripper_primary: PoseOut
    recorded: RecordedOut
    warnings: list[str] = Field(
        description="why the recording may not be its task (a pour into its passive, or a "
        "scoop from it), or that its task is unclear (empty if it is); plans from it are "
        "refused with 422 unless options.allow_non_pour"
    )
