"""What every API model shares: the strict request and lenient response bases, the integer,
id, pose and yaw field types and the limits a request may name."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from planner.options import YAW_RANGE_RAD

__all__ = [
    "MAX_LIBRARY_PLAN",
    "DemoId",
    "JsonInt",
    "Matrix4",
    "MethodName",
    "PassiveYaw",
    "TaskName",
    "Vector3",
    "Vector4",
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
