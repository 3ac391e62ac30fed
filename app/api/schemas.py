"""Request and response models of the REST API (separate from the planner's domain types).

Units: metres and radians unless a field name says otherwise (``_deg``, ``_s``). Poses are
``{"position": [x, y, z], "wxyz": [w, x, y, z]}`` or 4×4 row-major matrices, in Baxter's
``base`` frame. Every number in a request must be finite: ``NaN`` and ``Infinity`` (which
Python's JSON reader accepts) are rejected with 422. An integer field takes a number with a
zero fractional part as the integer it is (``96941.0``), as JSON Schema's ``integer`` does;
``true`` and ``"1"`` stay refused (strict models).

:class:`PlanReportOut` has the fields of :class:`planner.transfer.PlanReport`, in its order;
:class:`PlanOut` and its parts those of :class:`planner.document.PlanDocument` and its sections
(``tests/api/test_schemas.py`` holds both); :data:`MethodName` the values of
:class:`planner.transfer.Method`.
"""

from __future__ import annotations

import math
from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    JsonValue,
    Tag,
    field_validator,
    model_validator,
)

from planner.cframes import LipRule, PassiveHeading
from planner.containers import MAX_EXPONENT, MAX_SIZE_M, MIN_EXPONENT, MIN_SIZE_M
from planner.defaults import WALL_M
from planner.document import DOCUMENT_VERSION
from planner.errors import UnknownPresetError
from planner.library.plan import DEFAULT_MAX_RECORDINGS
from planner.options import TILT_THRESHOLD_RANGE_DEG, YAW_RANGE_RAD, PlanningOptions
from planner.presets import get_preset, get_tool_preset, load_presets, load_tool_presets
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
from planner.tools import MAX_HANDLE_M, MAX_HANDLE_WIDTH_M, MIN_HANDLE_WIDTH_M
from planner.transfer import MAX_CANDIDATES

__all__ = [
    "MAX_LIBRARY_PLAN",
    "AttemptOut",
    "BudgetIn",
    "CompareRequest",
    "ComparisonOut",
    "ContainerDims",
    "ContainerOut",
    "ContainerSpec",
    "DeletedOut",
    "DemonstrationDetail",
    "DemonstrationSummary",
    "ErrorOut",
    "FieldErrorOut",
    "HealthOut",
    "JsonInt",
    "LibraryOut",
    "MethodName",
    "ObjectOut",
    "PassivePose",
    "PassiveYaw",
    "PlanOptions",
    "PlanOut",
    "PlanPath",
    "PlanReportOut",
    "PlanRequest",
    "PlanSummary",
    "PoseOut",
    "PresetRef",
    "QualityOut",
    "RecognitionOut",
    "TaskName",
    "TimingOut",
    "ToolIn",
    "ToolOut",
]


def _integral_float_to_int(value: Any) -> Any:
    # JSON Schema (2020-12, OpenAPI 3.1) calls 96941.0 an integer; strict pydantic would not.
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


JsonInt = Annotated[int, BeforeValidator(_integral_float_to_int)]
"""An integer request field: also ``96941.0``, as JSON Schema's ``integer``."""

MethodName = Literal["cframe", "baseline"]
TaskName = Literal["pour", "scoop"]
# Recordings a library plan request may name (each may cost up to 8 candidate plans).
MAX_LIBRARY_PLAN = 8
# Bounds before the validator: after it, pydantic writes them as "ge"/"le" in the JSON schema.
DemoId = Annotated[int, Field(ge=1, le=2**62), BeforeValidator(_integral_float_to_int)]
Matrix4 = Annotated[list[list[float]], Field(min_length=4, max_length=4)]
Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vector4 = Annotated[list[float], Field(min_length=4, max_length=4)]
# The passive's yaw of a plan or map request (planner.options.YAW_RANGE_RAD).
PassiveYaw = Annotated[
    float,
    Field(
        ge=YAW_RANGE_RAD[0],
        le=YAW_RANGE_RAD[1],
        description="rotation about +Z [rad], one turn either way (not wrapped)",
    ),
]


class _Request(BaseModel):
    # allow_inf_nan=False: JSON ``NaN``/``Infinity`` literals parse as floats; refuse them.
    # strict: no coercion of true/"1.5" into numbers, which the schema does not allow.
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class _Response(BaseModel):
    model_config = ConfigDict(extra="ignore")


# ------------------------------------------------------------------------------- requests


def _preset_enum(schema: dict[str, JsonValue]) -> None:
    # Called when the OpenAPI document is built, so importing this module reads no file.
    schema["enum"] = list(sorted(load_presets()))


class PresetRef(_Request):
    """A container preset by name (``GET /api/objects`` lists them)."""

    preset: str = Field(
        min_length=1,
        max_length=64,
        examples=["tomato_soup_can", "bowl"],
        json_schema_extra=_preset_enum,
    )

    @field_validator("preset")
    @classmethod
    def _known(cls, name: str) -> str:
        try:
            get_preset(name)
        except UnknownPresetError as exc:
            raise ValueError(str(exc)) from None
        return name


class ContainerDims(_Request):
    """A super-ellipse container ``|x/a|^n + |y/b|^n = 1``, rim at height ``h`` [m]."""

    a: float = Field(ge=MIN_SIZE_M, le=MAX_SIZE_M, description="half-width along x [m]")
    b: float = Field(ge=MIN_SIZE_M, le=MAX_SIZE_M, description="half-width along y [m]")
    n: float = Field(ge=MIN_EXPONENT, le=MAX_EXPONENT, description="exponent (2 = ellipse)")
    h: float = Field(ge=MIN_SIZE_M, le=MAX_SIZE_M, description="height of the rim [m]")
    wall_m: float | None = Field(
        default=None,
        ge=0.0005,
        le=0.3,
        description=f"wall thickness [m], at most min(a, b)/2; default {WALL_M}",
    )

    @model_validator(mode="after")
    def _wall_fits(self) -> ContainerDims:
        # Cross-field, so not expressible in JSON Schema; the error's location names the
        # container (primary or passive).
        limit = 0.5 * min(self.a, self.b)
        if self.wall_m is not None and self.wall_m > limit:
            raise ValueError(
                f"wall_m = {self.wall_m:g} m is thicker than min(a, b)/2 = {limit:g} m "
                "of this container"
            )
        return self


def _container_kind(value: Any) -> str:
    if isinstance(value, dict):
        return "by_preset" if "preset" in value else "by_dims"
    return "by_preset" if isinstance(value, PresetRef) else "by_dims"


# Tagged so that a bad a, b, n, h reports only the dimension errors, not "preset missing".
ContainerSpec = Annotated[
    Annotated[PresetRef, Tag("by_preset")] | Annotated[ContainerDims, Tag("by_dims")],
    Discriminator(_container_kind),
]
UNION_TAGS = frozenset({"by_preset", "by_dims"})


def _tool_enum(schema: dict[str, JsonValue]) -> None:
    schema["enum"] = list(sorted(load_tool_presets()))


class ToolIn(_Request):
    """A scooping tool: a preset (default ``spoon``, or ``mug`` for ``shape: cup``) with any
    of its dimensions replaced; a cup has no handle."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"preset": "spoon"},
                {"shape": "spoon", "bowl": {"a": 0.022, "b": 0.016, "n": 2.0, "h": 0.01}},
            ]
        }
    )

    preset: str | None = Field(
        default=None, min_length=1, max_length=64, json_schema_extra=_tool_enum
    )
    shape: Literal["spoon", "cup"] | None = None
    bowl: ContainerDims | None = Field(
        default=None, description="the bowl at the tip: a, b (a along the handle), n, h = depth"
    )
    handle_length_m: float | None = Field(
        default=None, ge=0.0, le=MAX_HANDLE_M, description="bowl's back rim to the handle's end"
    )
    handle_width_m: float | None = Field(default=None, ge=MIN_HANDLE_WIDTH_M, le=MAX_HANDLE_WIDTH_M)

    @field_validator("preset")
    @classmethod
    def _known(cls, name: str | None) -> str | None:
        if name is not None:
            try:
                get_tool_preset(name)
            except UnknownPresetError as exc:
                raise ValueError(str(exc)) from None
        return name


class BudgetIn(_Request):
    """How much a library plan may try (:class:`planner.library.LibraryBudget`)."""

    max_recordings: int = Field(
        default=DEFAULT_MAX_RECORDINGS,
        ge=1,
        le=MAX_LIBRARY_PLAN,
        description="recordings planned at most, in rank order",
    )
    max_plans: int = Field(
        default=DEFAULT_MAX_RECORDINGS * MAX_CANDIDATES,
        ge=1,
        le=MAX_LIBRARY_PLAN * MAX_CANDIDATES,
        description="candidate plans at most, summed over the recordings",
    )


class PassivePose(_Request):
    """Where the passive's base stands on the table (z is the table surface, −0.0645 m),
    inside the workspace x ∈ [0.706, 1.080] m, y ∈ [−0.237, 0.783] m (Baxter's base frame).

    The fields and bounds of :class:`planner.options.PassivePlacement` (held equal by
    ``tests/api/test_schemas.py``).
    """

    x: float = Field(
        ge=PASSIVE_WORKSPACE_X_M[0],
        le=PASSIVE_WORKSPACE_X_M[1],
        description="base x [m]; off the table outside the workspace",
    )
    y: float = Field(
        ge=PASSIVE_WORKSPACE_Y_M[0],
        le=PASSIVE_WORKSPACE_Y_M[1],
        description="base y [m]; off the table outside the workspace",
    )
    yaw: PassiveYaw = 0.0


# Defaults of the plan options: the planner's (planner.options.PlanningOptions).
_OPTIONS = PlanningOptions()


class PlanOptions(_Request):
    """The fields, defaults and bounds of :class:`planner.options.PlanningOptions` (held
    equal by ``tests/api/test_schemas.py``), which checks them again when it is built."""

    tilt_threshold_deg: float = Field(
        default=_OPTIONS.tilt_threshold_deg,
        gt=TILT_THRESHOLD_RANGE_DEG[0],
        lt=TILT_THRESHOLD_RANGE_DEG[1],
        description="tilt of the primary from vertical at which it pours [deg]",
    )
    reroute: bool = Field(
        default=_OPTIONS.reroute,
        description="when joint limits stop the screws, re-route the approach to the first "
        "guiding pose through another arm configuration (report.rerouted says it happened)",
    )
    lip_rule: Literal["demonstration", "paper"] = Field(
        default=_OPTIONS.lip_rule.value,
        description="how the new primary's lip is chosen: demonstration (the valid lip placed "
        "relative to the grasp like the demonstrated one) or paper (the paper's rule)",
    )
    candidate_search: bool = Field(
        default=_OPTIONS.candidate_search,
        description="C-frames: when the first plan fails a check, try the other lips, the "
        "demonstrated heading, lifts and a narrowed pour (report.candidates_tried)",
    )
    allow_non_pour: bool = Field(
        default=_OPTIONS.allow_non_pour,
        description="plan even if the demonstration is not a pour into its passive (its "
        "warnings); otherwise such a request is refused with 422",
    )


# Request examples shown by /docs and /redoc; a test sends each and expects 201. The
# demonstration's own containers (a soup can into a bowl) at a reachable pose beside its own.
_INSTANCE_EXAMPLE: dict[str, Any] = {
    "demonstration_id": 1,
    "primary": {"preset": "tomato_soup_can"},
    "passive": {"preset": "bowl"},
    "passive_pose": {"x": 0.84, "y": 0.3, "yaw": 0.0},
    "options": {"tilt_threshold_deg": 40.0},
}
_DIMS_EXAMPLE: dict[str, Any] = {
    **_INSTANCE_EXAMPLE,
    "primary": {"a": 0.034, "b": 0.034, "n": 2.0, "h": 0.1},
    "passive": {"a": 0.08, "b": 0.08, "n": 2.0, "h": 0.06, "wall_m": 0.004},
}


_LIBRARY_EXAMPLE: dict[str, Any] = {
    **{k: v for k, v in _INSTANCE_EXAMPLE.items() if k != "demonstration_id"},
    "demonstration_ids": [1, 3],
    "budget": {"max_recordings": 2},
}


class CompareRequest(_Request):
    """A new task instance to transfer a demonstration (or a library of them) to."""

    model_config = ConfigDict(
        json_schema_extra={"examples": [_INSTANCE_EXAMPLE, _DIMS_EXAMPLE, _LIBRARY_EXAMPLE]}
    )

    demonstration_id: DemoId | None = Field(
        default=None, description="the demonstration to transfer (or demonstration_ids)"
    )
    demonstration_ids: list[DemoId] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_LIBRARY_PLAN,
        description="instead of demonstration_id: a library of demonstrations of one task "
        "kind; they are ranked for the instance and tried within `budget` until one passes "
        "every check (the plan names the one it used and the attempts)",
    )
    budget: BudgetIn | None = Field(
        default=None, description="of a library plan (demonstration_ids only)"
    )
    task: TaskName | None = Field(
        default=None,
        description="declare the demonstration's task (default: its task.json's, else "
        "recognised); a recording that does not show it is refused with 422",
    )
    tool: ToolIn | None = Field(
        default=None,
        description="scoops: the tool of the new instance (default: the demonstration's, "
        "declared or estimated); pours ignore it",
    )
    primary: ContainerSpec = Field(description="held container: a preset or a, b, n, h")
    passive: ContainerSpec = Field(description="receiving container: a preset or a, b, n, h")
    passive_pose: PassivePose
    options: PlanOptions = Field(default_factory=PlanOptions)
    q_start: list[Annotated[float, Field(ge=-math.pi, le=math.pi)]] | None = Field(
        default=None,
        min_length=7,
        max_length=7,
        description="start joints (7,) [rad]; default: where the demonstration started",
    )

    @model_validator(mode="after")
    def _one_source(self) -> CompareRequest:
        if (self.demonstration_id is None) == (self.demonstration_ids is None):
            raise ValueError("give exactly one of demonstration_id and demonstration_ids")
        ids = self.demonstration_ids or []
        if len(set(ids)) != len(ids):
            raise ValueError(f"demonstration_ids name a demonstration twice: {ids}")
        if self.budget is not None and self.demonstration_ids is None:
            raise ValueError("budget applies to a library plan (demonstration_ids) only")
        return self


class PlanRequest(CompareRequest):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {**_INSTANCE_EXAMPLE, "method": "cframe"},
                {**_DIMS_EXAMPLE, "method": "baseline"},
                {**_LIBRARY_EXAMPLE, "method": "cframe"},
            ]
        }
    )

    method: MethodName = "cframe"


# ------------------------------------------------------------------------------- responses


class FieldErrorOut(_Response):
    loc: list[str | int]
    msg: str
    type: str


class ErrorOut(_Response):
    detail: str = Field(description="what is wrong, for a person")
    errors: list[FieldErrorOut] | None = Field(
        default=None, description="per-field problems (request validation errors only)"
    )


class DeletedOut(_Response):
    deleted: bool = True
    id: int
    plans_deleted: int = 0


class HealthOut(_Response):
    status: Literal["ok"] = "ok"
    version: str
    uptime_s: float
    workers: int
    ready: int = Field(
        description="workers done starting (a fresh install's compile the planner's kernels "
        "first); requests admitted meanwhile wait, their deadline not counting it"
    )
    running: int
    queued: int
    capacity: int


class ContainerOut(_Response):
    a: float
    b: float
    n: float
    h: float
    wall_m: float


class ObjectOut(_Response):
    name: str
    display_name: str
    role: Literal["primary", "passive", "either"]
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
