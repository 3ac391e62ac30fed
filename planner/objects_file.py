"""The pydantic model of ``assets/objects.json`` (:mod:`planner.presets` reads it with this).

Imported when the presets are first read, not when :mod:`planner.presets` is (reading a
demonstration folder imports the presets' module but reads no preset unless its ``task.json``
names one).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from planner.defaults import WALL_M
from planner.jsonfile import Number, Text

__all__ = ["BowlJson", "ObjectsFile", "PresetJson", "ToolPresetJson"]


class PresetJson(BaseModel):
    """One entry of ``objects.json`` (sizes in metres)."""

    model_config = ConfigDict(extra="forbid")

    display_name: Text = Field(description="a string")
    a: Number = Field(description="a finite number")
    b: Number = Field(description="a finite number")
    n: Number = Field(description="a finite number")
    h: Number = Field(description="a finite number")
    wall_m: Number = Field(default=WALL_M, description="a finite number")
    # planner.presets.Role (not imported: planner.presets imports this module)
    role: Literal["primary", "passive", "either"] = Field(
        description="one of 'primary', 'passive', 'either'"
    )
    source: Text = Field(description="a string")


class BowlJson(BaseModel):
    """A tool's bowl in ``objects.json`` (sizes in metres)."""

    model_config = ConfigDict(extra="forbid")

    a: Number = Field(description="a finite number")
    b: Number = Field(description="a finite number")
    n: Number = Field(description="a finite number")
    h: Number = Field(description="a finite number")
    wall_m: Number = Field(default=WALL_M, description="a finite number")


class ToolPresetJson(BaseModel):
    """One tool of ``objects.json`` (sizes in metres)."""

    model_config = ConfigDict(extra="forbid")

    display_name: Text = Field(description="a string")
    shape: Literal["spoon", "cup"] = Field(description="one of 'spoon', 'cup'")
    bowl: BowlJson
    handle_length_m: Number = Field(default=0.0, description="a finite number")
    handle_width_m: Number = Field(default=0.01, description="a finite number")
    source: Text = Field(description="a string")


class ObjectsFile(BaseModel):
    """``assets/objects.json``: a description, the units, the containers and the scooping
    tools by name."""

    model_config = ConfigDict(extra="forbid")

    description: Text = Field(default="", description="a string")
    units: Literal["m"] = Field(default="m", description="'m'")
    objects: dict[str, PresetJson] = Field(min_length=1, description="a non-empty object")
    tools: dict[str, ToolPresetJson] = Field(default_factory=dict, description="an object")
