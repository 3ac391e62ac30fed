"""Request and response models of the REST API (separate from the planner's domain types).

Units: metres and radians unless a field name says otherwise (``_deg``, ``_s``). Poses are
``{"position": [x, y, z], "wxyz": [w, x, y, z]}`` or 4×4 row-major matrices, in Baxter's
``base`` frame. Every number in a request must be finite: ``NaN`` and ``Infinity`` (which
Python's JSON reader accepts) are rejected with 422. An integer field takes a number with a
zero fractional part as the integer it is (``96941.0``), as JSON Schema's ``integer`` does;
``true`` and ``"1"`` stay refused (strict models).

:class:`PlanReportOut` has the fields of :class:`planner.transfer.PlanReport`, in its order
(``tests/api/test_schemas.py`` holds them to it); :data:`MethodName` the values of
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
from planner.defaults import TILT_THRESHOLD_DEG, WALL_M
from planner.errors import UnknownPresetError
from planner.presets import get_preset, load_presets
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M

__all__ = [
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
    "MethodName",
    "ObjectOut",
    "PassivePose",
    "PlanOptions",
    "PlanOut",
    "PlanPath",
    "PlanReportOut",
    "PlanRequest",
    "PlanSummary",
    "PoseOut",
    "PresetRef",
    "TimingOut",
]


def _integral_float_to_int(value: Any) -> Any:
    # JSON Schema (2020-12, OpenAPI 3.1) calls 96941.0 an integer; strict pydantic would not.
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


JsonInt = Annotated[int, BeforeValidator(_integral_float_to_int)]
"""An integer request field: also ``96941.0``, as JSON Schema's ``integer``."""

MethodName = Literal["cframe", "baseline"]
Matrix4 = Annotated[list[list[float]], Field(min_length=4, max_length=4)]
Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vector4 = Annotated[list[float], Field(min_length=4, max_length=4)]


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


class PassivePose(_Request):
    """Where the passive's base stands on the table (z is the table surface, −0.0645 m),
    inside the workspace x ∈ [0.706, 1.080] m, y ∈ [−0.237, 0.783] m (Baxter's base frame).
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
    yaw: float = Field(
        default=0.0, ge=-2 * math.pi, le=2 * math.pi, description="rotation about +Z [rad]"
    )


class PlanOptions(_Request):
    tilt_threshold_deg: float = Field(
        default=TILT_THRESHOLD_DEG,
        gt=0.0,
        lt=180.0,
        description="tilt of the primary from vertical at which it pours [deg]",
    )
    reroute: bool = Field(
        default=True,
        description="when joint limits stop the screws, re-route the approach to the first "
        "guiding pose through another arm configuration (report.rerouted says it happened)",
    )
    lip_rule: Literal["demonstration", "paper"] = Field(
        default=LipRule.DEMONSTRATION.value,
        description="how the new primary's lip is chosen: demonstration (the valid lip placed "
        "relative to the grasp like the demonstrated one) or paper (the paper's rule)",
    )
    candidate_search: bool = Field(
        default=True,
        description="C-frames: when the first plan fails a check, try the other lips, the "
        "demonstrated heading, lifts and a narrowed pour (report.candidates_tried)",
    )
    allow_non_pour: bool = Field(
        default=False,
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


class CompareRequest(_Request):
    """A new task instance to transfer a demonstration to."""

    model_config = ConfigDict(json_schema_extra={"examples": [_INSTANCE_EXAMPLE, _DIMS_EXAMPLE]})

    demonstration_id: JsonInt = Field(ge=1, le=2**62)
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


class PlanRequest(CompareRequest):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {**_INSTANCE_EXAMPLE, "method": "cframe"},
                {**_DIMS_EXAMPLE, "method": "baseline"},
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
    q_start: list[float]
    guiding: GuidingOut
    cframes: CFramesOut
    T_gripper_primary: PoseOut
    recorded: RecordedOut
    warnings: list[str] = Field(
        description="why the recording may not be a pour into its passive (empty if it is); "
        "plans from it are refused with 422 unless options.allow_non_pour"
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
        description="where the passive C-frame's x axis points: towards_primary (the paper) or "
        "demonstration (the demonstrated heading in the world)",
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


class PlanOut(PlanSummary):
    request: dict[str, Any] = Field(description="the request that produced the plan")
    instance: InstanceOut
    T_primary_cframe: Matrix4
    T_world_passive_cframe: Matrix4
    T_gripper_primary: Matrix4
    guiding_poses: list[PoseOut]
    timing: TimingOut | None = None
    path: PlanPath | None = None


class ComparisonOut(_Response):
    cframe: PlanOut
    baseline: PlanOut
