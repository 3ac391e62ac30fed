"""The pydantic model of ``assets/objects.json`` (:mod:`planner.presets` reads it with this).

Imported when the presets are first read, not when :mod:`planner.presets` is (reading a
demonstration folder imports the presets' module but reads no preset unless its ``task.json``
names one).
"""

from __future__ import annotations

from typing import Annotated, Literal, get_args

from pydantic import BaseModel, ConfigDict, Field

from planner.containers import Role
from planner.defaults import WALL_M
from planner.jsonfile import Number, Text

__all__ = ["BowlJson", "ObjectsFile", "PresetJson", "ToolPresetJson"]

# The keys' types with what a person must write (:func:`planner.jsonfile.problem` says it).
_Number = Annotated[Number, Field(description="a finite number")]
_Text = Annotated[Text, Field(description="a string")]
_ROLES = ", ".join(repr(role) for role in get_args(Role))


class PresetJson(BaseModel):
    """One entry of ``objects.json`` (sizes in metres)."""

    model_config = ConfigDict(extra="forbid")

    display_name: _Text
    a: _Number
    b: _Number
    n: _Number
    h: _Number
    wall_m: _Number = WALL_M
    role: Role = Field(description=f"one of {_ROLES}")
    source: _Text


class BowlJson(BaseModel):
    """A tool's bowl in ``objects.json`` (sizes in metres)."""

    model_config = ConfigDict(extra="forbid")

    a: _Number
    b: _Number
    n: _Number
    h: _Number
    wall_m: _Number = WALL_M


class ToolPresetJson(BaseModel):
    """One tool of ``objects.json`` (sizes in metres)."""

    model_config = ConfigDict(extra="forbid")

    display_name: _Text
    shape: Literal["spoon", "cup"] = Field(description="one of 'spoon', 'cup'")
    bowl: BowlJson
    handle_length_m: _Number = 0.0
    handle_width_m: _Number = 0.01
    source: _Text


class ObjectsFile(BaseModel):
    """``assets/objects.json``: a description, the units, the containers and the scooping
    tools by name."""

    model_config = ConfigDict(extra="forbid")

    description: _Text = ""
    units: Literal["m"] = Field(default="m", description="'m'")
    objects: dict[str, PresetJson] = Field(min_length=1, description="a non-empty object")
    tools: dict[str, ToolPresetJson] = Field(default_factory=dict, description="an object")
