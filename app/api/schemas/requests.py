"""Request models: containers (a preset or dimensions), the scooping tool, a library's budget,
the passive's pose, the plan options and the plan and comparison requests."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    ConfigDict,
    Discriminator,
    Field,
    JsonValue,
    Tag,
    field_validator,
    model_validator,
)

from app.api.schemas.base import (
    MAX_LIBRARY_PLAN,
    DemoId,
    MethodName,
    PassiveYaw,
    TaskName,
    _Request,
)
from planner.containers import MAX_EXPONENT, MAX_SIZE_M, MIN_EXPONENT, MIN_SIZE_M
from planner.defaults import WALL_M
from planner.errors import UnknownPresetError
from planner.library.plan import DEFAULT_MAX_RECORDINGS
from planner.options import TILT_THRESHOLD_RANGE_DEG, PlanningOptions
from planner.presets import get_preset, get_tool_preset, load_presets, load_tool_presets
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
from planner.tools import MAX_HANDLE_M, MAX_HANDLE_WIDTH_M, MIN_HANDLE_WIDTH_M
from planner.transfer import MAX_CANDIDATES

__all__ = [
    "UNION_TAGS",
    "BudgetIn",
    "CompareRequest",
    "ContainerDims",
    "ContainerSpec",
    "PassivePose",
    "PlanOptions",
    "PlanRequest",
    "PresetRef",
    "ToolIn",
]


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
