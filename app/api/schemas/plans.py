"""Response models of plans: the report, the instance, the path, the timing of its CSV, a
library plan's attempts, the whole plan document and a comparison."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import Field

from app.api.schemas.base import Matrix4, MethodName, _Response
from app.api.schemas.demonstrations import ContainerOut, PoseOut
from planner.cframes import LipRule, PassiveHeading
from planner.document import DOCUMENT_VERSION

__all__ = [
    "AttemptOut",
    "ComparisonOut",
    "InstanceOut",
    "LibraryOut",
    "PlanOut",
    "PlanPath",
    "PlanReportOut",
    "PlanSummary",
    "TimingOut",
]


class PlanReportOut(_Response):
    status: str
    reached_goal: bool
    message: str
    collision_free: bool
    colliding_steps: list[int]
    table_collision_free: bool
    pours_in: bool
    pour_start_index: int | None
    max_tilt_outside_deg: float
    tilt_threshold_deg: float
    planning_time_s: float
    iterations: int
    path_steps: int
    rerouted: bool = Field(
        default=False,
        description="the approach to the first guiding pose went through another arm "
        "configuration instead of along a screw",
    )
    lip_rule: str = Field(
        default=LipRule.PAPER.value, description="rule that chose the primary's lip"
    )
    lip_angle_deg: float = Field(
        default=0.0,
        description="angle of the lip about the primary's axis, from its +x axis [deg]",
    )
    lift_m: float = Field(
        default=0.0,
        description="largest vertical lift added to the transferred poses by the candidate "
        "search [m]",
    )
    candidates_tried: int = Field(
        default=1, description="candidate plans computed to get this one (1 = the first)"
    )
    lip_label: str = Field(default="", description="which candidate lip it is, for people")
    pour_scale: float = Field(
        default=1.0,
        description="scale of the lip's horizontal wander around the passive's C-frame during "
        "the pour, set by the candidate search (1 = as demonstrated)",
    )
    passive_heading: str = Field(
        default=PassiveHeading.TOWARDS_PRIMARY.value,
        description="where the passive C-frame's x axis points: towards_primary (the paper), "
        "demonstration (the demonstrated heading in the world) or from_shoulder (that heading "
        "turned by the passive's bearing from the arm's shoulder)",
    )
    task: Literal["pour", "scoop"] = Field(
        default="pour", description="the task kind planned: pour or scoop"
    )
    tool: str = Field(default="", description="the scooping tool, for people; empty for pours")
    tool_estimated: bool = Field(
        default=False, description="the tool was estimated from the recording, not declared"
    )
    tip_enters: bool = Field(
        default=False,
        description="scoop: the tool's tip enters the passive through its opening and reaches "
        "the contents (below their surface, inside the wall)",
    )
    tip_enter_index: int | None = Field(
        default=None, description="scoop: first path step with the tip in the contents, or null"
    )
    tip_depth_m: float = Field(
        default=0.0, description="scoop: deepest the tip goes below the passive's rim [m]"
    )
    carried_level: bool = Field(
        default=False,
        description="scoop: from leaving the contents to the end the bowl's axis stays within "
        "level_tolerance_deg of vertical",
    )
    max_carry_tilt_deg: float = Field(
        default=0.0, description="scoop: largest tilt of the bowl's axis over that carry [deg]"
    )
    level_tolerance_deg: float = Field(
        default=0.0, description="scoop: tolerance of carried_level [deg]"
    )
    approach_poses: int = Field(
        default=0,
        description="poses the task kind put before the transferred guiding poses (a pour's "
        "upright pre-pour pose above the passive); they lead guiding_poses",
    )
    export_refusal: str | None = Field(
        default=None,
        description="why the plan may not be played on the robot (its CSV answers 409 "
        "unless ?force=true); null when it passed every check",
    )


class InstanceOut(_Response):
    primary: ContainerOut
    passive: ContainerOut
    T_world_passive: Matrix4


class PlanPath(_Response):
    q: list[list[float]] = Field(description="joint path (M, 7) [rad]")
    time_s: list[float] | None = Field(
        default=None, description="time of each row on the playback clock of the CSV (M,) [s]"
    )
    gripper_position: list[list[float]] = Field(description="tool origin (M, 3) [m]")
    cframe_position: list[list[float]] = Field(description="primary C-frame origin (M, 3) [m]")
    tilt_deg: list[float]
    inside_rim: list[bool]
    segment: list[int]
    in_contents: list[bool] | None = Field(
        default=None, description="scoops: the tool's tip in the contents (M,); null for pours"
    )
    carry_start_index: int | None = Field(
        default=None,
        description="scoops: first row of the carry out of the passive (null: none, or a pour)",
    )


class TimingOut(_Response):
    speed_fraction: float = Field(description="of the joint velocity and acceleration limits")
    duration_s: float
    rate_hz: float
    peak_velocity_fraction: float = Field(description="peak |q̇| of the CSV / scaled limit")
    peak_acceleration_fraction: float = Field(description="peak |q̈| of the CSV / scaled limit")


class PlanSummary(_Response):
    id: int
    demonstration_id: int
    method: MethodName
    created_at: datetime
    source: Literal["api", "scene"] = Field(
        description="where the plan was made: the REST API, or the 3D scene (saved there)"
    )
    scene_url: str = Field(description="opens the plan in the 3D scene")
    csv_url: str
    report: PlanReportOut


class AttemptOut(_Response):
    """One recording of a library plan's library, in rank order."""

    demonstration: str = Field(description="the recording's name")
    demonstration_id: int
    rank: int = Field(description="0 = tried first")
    distance: float | None = Field(description="rank key: recorded passive pose's distance")
    region_success: float | None
    cost: float
    is_pour: bool = Field(
        description="the recording does its task (a pour into its passive, or a scoop from it)"
    )
    outcome: Literal["passed", "failed", "error", "not_tried"]
    failure: str = Field(description="its first failed check (none when it passed)")
    reason: str = Field(description="what failed, the planner's refusal, or why not tried")
    taken: bool = Field(description="this recording's plan is the plan")
    max_candidates: int
    report: PlanReportOut | None = Field(
        default=None, description="its plan's report (planned recordings only)"
    )


class LibraryOut(_Response):
    """How a library plan was made."""

    passed: bool
    reason: str | None = Field(description="why no recording passed (null when one did)")
    plans_computed: int
    planning_time_s: float
    attempts: list[AttemptOut]


class PlanOut(PlanSummary):
    version: int = Field(
        default=DOCUMENT_VERSION,
        description="layout version of the plan document (plans stored in an older one are "
        "read into it; what they did not record is null)",
    )
    request: dict[str, Any] = Field(description="the request that produced the plan")
    demonstration: str | None = Field(
        default=None, description="library plans: the name of the recording used"
    )
    library: LibraryOut | None = Field(
        default=None,
        description="library plans (demonstration_ids): every recording tried or not, and why",
    )
    instance: InstanceOut
    T_primary_cframe: Matrix4
    T_world_passive_cframe: Matrix4
    T_gripper_primary: Matrix4
    guiding_poses: list[PoseOut]
    table_steps: list[int] | None = Field(
        default=None,
        description="path steps at which the held object goes into the table (the planner's "
        "swept check); null in plans stored before version 2",
    )
    timing: TimingOut | None = None
    path: PlanPath | None = None


class ComparisonOut(_Response):
    cframe: PlanOut
    baseline: PlanOut
