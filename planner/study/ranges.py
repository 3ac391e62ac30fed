"""The experiment config's field types (strict numbers, ordered intervals, factor choices) and
its sampling ranges: containers by category, scooping tools, the table area of the passive.

Part of the config file's models (:mod:`planner.study.config`); an error raised at a nested
key (:class:`_AtKeyError`) is named by its dotted path."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from pydantic import (
    AfterValidator,
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    WithJsonSchema,
    model_validator,
)

from planner.cframes import LipRule
from planner.containers import MAX_EXPONENT, MAX_SIZE_M, MIN_EXPONENT, MIN_SIZE_M, Container
from planner.defaults import WALL_M
from planner.errors import ContainerError
from planner.options import YAW_RANGE_RAD
from planner.study.protocol import CATEGORIES
from planner.tools import MAX_HANDLE_M, MAX_HANDLE_WIDTH_M, MIN_HANDLE_WIDTH_M, Tool, ToolShape
from planner.transfer import MAX_PASSIVE_DISTANCE_M, Method

__all__ = [
    "ContainerSampling",
    "HeightRanges",
    "Interval",
    "TableArea",
    "ToolSampling",
    "WidthRanges",
]

# --------------------------------------------------------------------------- scalar types

Number = Annotated[float, Strict(), AllowInfNan(False)]  # "40" or true are no numbers
Integer = Annotated[int, Strict()]


def _non_empty(value: str) -> str:
    if not value.strip():
        raise ValueError("must be a non-empty string")
    return value


Text = Annotated[str, Strict(), AfterValidator(_non_empty)]


class _AtKeyError(ValueError):
    """A validation error that belongs to a sub-key of where it is raised (``ab_m.thin``)."""

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(problem)
        self.key = key


class Interval(NamedTuple):
    """Uniform sampling range ``[low, high)``; a ``[low, high]`` pair in the file."""

    low: Number
    high: Number

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


def _ordered(v: Interval) -> Interval:
    if not v.low < v.high:
        raise ValueError(f"low must be below high, got [{v.low}, {v.high}]")
    return v


def _within(low: float, high: float) -> AfterValidator:
    def check(v: Interval) -> Interval:
        for end, x in (("low", v.low), ("high", v.high)):
            if not low <= x <= high:
                raise ValueError(f"{end} must be in [{low}, {high}], got {x}")
        return v

    return AfterValidator(check)


# The wall must fit twice across a half-width.
SizeRange = Annotated[
    Interval, AfterValidator(_ordered), _within(max(2 * WALL_M, MIN_SIZE_M), MAX_SIZE_M)
]
HeightRange = Annotated[Interval, AfterValidator(_ordered), _within(MIN_SIZE_M, MAX_SIZE_M)]
Range = Annotated[Interval, AfterValidator(_ordered)]


def _choices(allowed: Sequence[str]) -> AfterValidator:
    def check(values: tuple[str, ...]) -> tuple[str, ...]:
        if not values:
            raise ValueError(f"must be a non-empty list; choose from {', '.join(allowed)}")
        for item in values:
            if item not in allowed:
                raise ValueError(f"unknown value {item!r}; choose from {', '.join(allowed)}")
        if len(set(values)) != len(values):
            raise ValueError(f"has duplicates: {list(values)}")
        return values

    return AfterValidator(check)


def _one_or_list_of_bools(value: Any) -> Any:
    if isinstance(value, bool):
        return (value,)
    if isinstance(value, list | tuple) and value and all(isinstance(v, bool) for v in value):
        if len(set(value)) != len(value):
            raise ValueError(f"has duplicates: {list(value)}")
        return tuple(value)
    raise ValueError(f"must be true, false or a list of both, got {value!r}")


BoolFactor = Annotated[
    tuple[StrictBool, ...],
    BeforeValidator(_one_or_list_of_bools),
    WithJsonSchema(
        {
            "anyOf": [
                {"type": "boolean"},
                {"type": "array", "items": {"type": "boolean"}, "minItems": 1, "uniqueItems": True},
            ]
        }
    ),
]
Methods = Annotated[tuple[str, ...], _choices([m.value for m in Method])]
LipRules = Annotated[tuple[str, ...], _choices([r.value for r in LipRule])]
Categories = Annotated[tuple[str, ...], _choices(CATEGORIES)]


def _distinct(values: tuple[float, ...]) -> tuple[float, ...]:
    if len(set(values)) != len(values):
        raise ValueError(f"has duplicates: {list(values)}")
    return values


# -------------------------------------------------------------------------------- models


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class WidthRanges(_Model):
    """Half-width ranges (a and b, drawn independently) of the two width categories [m]."""

    thin: SizeRange = Field(description="[low, high) of a and b of thin containers [m]")
    fat: SizeRange = Field(description="[low, high) of a and b of fat containers [m]")


class HeightRanges(_Model):
    """Height ranges of the two height categories [m]."""

    short: HeightRange = Field(description="[low, high) of h of short containers [m]")
    tall: HeightRange = Field(description="[low, high) of h of tall containers [m]")


class ContainerSampling(_Model):
    """Category thresholds and sampling ranges of one role (primary or passive) [m].

    Thin means both a and b below ``thin_below_m``; short means h below ``short_below_m``.
    Thin ranges lie below the threshold, fat ranges at or above it (checked on load), so a
    sampled container always belongs to the category it was drawn for.
    """

    thin_below_m: Number = Field(gt=0.0, description="thin if a and b are below this [m]")
    short_below_m: Number = Field(gt=0.0, description="short if h is below this [m]")
    ab_m: WidthRanges
    h_m: HeightRanges

    @model_validator(mode="after")
    def _ranges_match_thresholds(self) -> ContainerSampling:
        thin, short = self.thin_below_m, self.short_below_m
        if self.ab_m.thin.high > thin:
            raise _AtKeyError("ab_m.thin", f"must lie below thin_below_m = {thin} m")
        if self.ab_m.fat.low < thin:
            raise _AtKeyError("ab_m.fat", f"must start at or above thin_below_m = {thin} m")
        if self.h_m.short.high > short:
            raise _AtKeyError("h_m.short", f"must lie below short_below_m = {short} m")
        if self.h_m.tall.low < short:
            raise _AtKeyError("h_m.tall", f"must start at or above short_below_m = {short} m")
        return self

    def category(self, a: float, b: float, h: float) -> str:
        width = "thin" if a < self.thin_below_m and b < self.thin_below_m else "fat"
        height = "short" if h < self.short_below_m else "tall"
        return f"{width}_{height}"

    def sample(self, category: str, n: float, rng: np.random.Generator) -> Container:
        """Draw a, b (independently) and h of ``category`` for exponent ``n``."""
        width, height = category.split("_")
        ab = self.ab_m.thin if width == "thin" else self.ab_m.fat
        hr = self.h_m.short if height == "short" else self.h_m.tall
        a, b, h = ab.sample(rng), ab.sample(rng), hr.sample(rng)
        # uniform(low, high) may round up to high; keep thin / short strictly below.
        if width == "thin":
            a, b = (min(v, math.nextafter(self.thin_below_m, 0.0)) for v in (a, b))
        if height == "short":
            h = min(h, math.nextafter(self.short_below_m, 0.0))
        return Container(a, b, n, h, wall_m=WALL_M)


class ToolSampling(_Model):
    """Sampling ranges of one scooping tool of a scoop study (a column of its tables) [m].

    The bowl's half-widths a and b are drawn independently, its depth h and the handle's
    length uniformly; the bowl's exponent and the handle's width are fixed. A cup has no
    handle. How the drawn tool is held: :func:`planner.study.sampling.held_like`.
    """

    shape: Literal["spoon", "cup"] = Field(
        description="spoon: a bowl on a handle (a spoon or ladle); cup: a container as a scoop"
    )
    bowl_ab_m: SizeRange = Field(description="[low, high) of the bowl's a and b [m]")
    bowl_h_m: HeightRange = Field(description="[low, high) of the bowl's depth h [m]")
    bowl_n: Annotated[Number, Field(ge=MIN_EXPONENT, le=MAX_EXPONENT)] = Field(
        2.0, description="the bowl's super-ellipse exponent"
    )
    bowl_wall_m: Annotated[Number, Field(gt=0.0, le=0.01)] = Field(
        WALL_M, description="the bowl's wall thickness [m]"
    )
    handle_length_m: Annotated[Range, _within(0.0, MAX_HANDLE_M)] | None = Field(
        None, description="[low, high) of the handle from the bowl's back rim (spoons only) [m]"
    )
    handle_width_m: Annotated[Number, Field(ge=MIN_HANDLE_WIDTH_M, le=MAX_HANDLE_WIDTH_M)] = Field(
        0.01, description="side of the handle's square section [m]"
    )
    source: str = Field("", description="where the ranges come from, for the report")

    @model_validator(mode="after")
    def _handle_matches_shape(self) -> ToolSampling:
        if self.shape == "spoon" and self.handle_length_m is None:
            raise _AtKeyError("handle_length_m", "missing: a spoon has a handle")
        if self.shape == "cup" and self.handle_length_m is not None:
            raise _AtKeyError("handle_length_m", "a cup has no handle; leave it out")
        for a in (self.bowl_ab_m.low, self.bowl_ab_m.high):
            for h in (self.bowl_h_m.low, self.bowl_h_m.high):
                try:
                    Container(a, a, self.bowl_n, h, wall_m=self.bowl_wall_m)
                except ContainerError as exc:
                    raise _AtKeyError("bowl_ab_m", f"range gives an invalid bowl: {exc}") from None
        return self

    def sample(self, rng: np.random.Generator) -> Tool:
        """Draw a tool (held with its default grip; the study holds it as the
        demonstration holds its own)."""
        a, b, h = self.bowl_ab_m.sample(rng), self.bowl_ab_m.sample(rng), self.bowl_h_m.sample(rng)
        bowl = Container(a, b, self.bowl_n, h, wall_m=self.bowl_wall_m)
        handle = self.handle_length_m.sample(rng) if self.handle_length_m is not None else 0.0
        return Tool(ToolShape(self.shape), bowl, handle, self.handle_width_m)


class TableArea(_Model):
    """Where the passive's base may stand: x, y [m] and yaw [deg], each uniform."""

    x_m: Range = Field(description="[low, high) of the passive's x in the base frame [m]")
    y_m: Range = Field(description="[low, high) of the passive's y in the base frame [m]")
    yaw_deg: Annotated[Range, _within(*(math.degrees(v) for v in YAW_RANGE_RAD))] = Field(
        description="[low, high) of the passive's yaw about +z [deg]"
    )

    @model_validator(mode="after")
    def _within_reach(self) -> TableArea:
        reach = max(math.hypot(x, y) for x in self.x_m for y in self.y_m)
        if reach > MAX_PASSIVE_DISTANCE_M:
            raise ValueError(
                f"reaches {reach:.3f} m from the base, beyond {MAX_PASSIVE_DISTANCE_M} m"
            )
        return self
