"""Container presets for real (YCB) objects, loaded from ``assets/objects.json``.

The JSON file is the single source of truth (sizes in metres, REFERENCE §5); this module only
reads it (the pydantic model :class:`planner.objects_file.ObjectsFile`, imported on the first
read) and turns user strings into :class:`~planner.containers.Container` and, for scooping,
:class:`~planner.tools.Tool`.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TypeVar

from planner.containers import Container, Role
from planner.data import OBJECTS_PATH
from planner.errors import InvalidInputError, PlannerError, UnknownPresetError
from planner.tools import Tool, ToolShape, cup_tool, spoon_tool

_P = TypeVar("_P")

__all__ = [
    "OBJECTS_PATH",
    "Preset",
    "Role",
    "ToolPreset",
    "get_preset",
    "get_tool_preset",
    "load_presets",
    "load_tool_presets",
    "make_tool",
    "parse_container",
    "parse_tool",
]


@dataclass(frozen=True)
class Preset:
    """A named container preset.

    Attributes:
        name: Key used in the API and on the command line (``tomato_soup_can``).
        display_name: Human-readable name for the UI.
        container: The super-ellipse prism [m].
        role: Which side of the pour the object usually plays.
        source: Where the numbers come from.
    """

    name: str
    display_name: str
    container: Container
    role: Role
    source: str


@dataclass(frozen=True)
class ToolPreset:
    """A named scooping tool.

    Attributes:
        name: Key used in the API and on the command line (``spoon``).
        display_name: Human-readable name for the UI.
        tool: The tool, held with its default grip (:mod:`planner.tools`).
        source: Where the numbers come from.
    """

    name: str
    display_name: str
    tool: Tool
    source: str


def load_presets() -> dict[str, Preset]:
    """All presets of ``assets/objects.json`` by name (the file is read once; a fresh dict).

    Raises:
        PlannerError: The bundled file is missing or malformed — a packaging bug, not a user
            error.
    """
    return dict(_cached_presets())


def _cached_presets() -> dict[str, Preset]:
    return _objects_file()[0]


@functools.cache
def _objects_file() -> tuple[dict[str, Preset], dict[str, ToolPreset]]:
    """The containers and the tools of ``assets/objects.json``, read once for both."""
    return _read_presets(OBJECTS_PATH)


def load_tool_presets() -> dict[str, ToolPreset]:
    """All tools of ``assets/objects.json`` (its ``tools`` section) by name (a fresh dict)."""
    return dict(_cached_tools())


def _cached_tools() -> dict[str, ToolPreset]:
    return _objects_file()[1]


def _named(table: Mapping[str, _P], name: str) -> _P:
    """``table[name]``; an :class:`UnknownPresetError` listing the names otherwise."""
    try:
        return table[name]
    except KeyError:
        raise UnknownPresetError(name, list(table)) from None


def get_tool_preset(name: str) -> ToolPreset:
    """The tool preset called ``name``.

    Raises:
        UnknownPresetError: No such tool; the error lists the valid names.
    """
    return _named(_cached_tools(), name)


def make_tool(
    shape: ToolShape | str, bowl: Container, handle_length_m: float, handle_width_m: float = 0.01
) -> Tool:
    """A tool of ``shape`` with its default grip (a cup has no handle)."""
    if ToolShape.parse(shape) is ToolShape.CUP:
        return cup_tool(bowl)
    return spoon_tool(bowl, handle_length_m, handle_width_m)


def parse_tool(spec: str) -> Tool:
    """A tool from a preset name or from ``"shape,a,b,n,h[,handle_length]"`` in metres.

    Examples: ``"spoon"``, ``"spoon,0.022,0.016,2,0.01,0.15"``, ``"cup,0.04,0.04,2,0.08"``.

    Raises:
        UnknownPresetError: ``spec`` has no comma and is not a tool preset.
        InvalidInputError: Wrong count of values, an unknown shape or a value not a number.
        ContainerError: The bowl is outside the supported container range.
    """
    text = _spec_text(spec, "tool")
    if "," not in text:
        return get_tool_preset(text).tool
    shape, *parts = (part.strip() for part in text.split(","))
    if len(parts) not in (4, 5):
        raise InvalidInputError(
            f"tool spec {spec!r} has {len(parts)} numbers; expected 'shape,a,b,n,h' or "
            "'shape,a,b,n,h,handle_length' in metres, or a tool preset name"
        )
    values = _spec_numbers(spec, "tool", ("a", "b", "n", "h", "handle_length"), parts)
    a, b, n, h = values[:4]
    handle = values[4] if len(values) == 5 else 0.0
    return make_tool(shape, Container(a=a, b=b, n=n, h=h), handle)


def get_preset(name: str) -> Preset:
    """The preset called ``name``.

    Raises:
        UnknownPresetError: No such preset; the error lists the valid names.
    """
    return _named(_cached_presets(), name)


def parse_container(spec: str) -> Container:
    """A container from a preset name or from ``"a,b,n,h"`` in metres.

    Examples: ``"bowl"``, ``"0.03,0.03,2,0.1"``.

    Raises:
        UnknownPresetError: ``spec`` has no comma and is not a preset name.
        InvalidInputError: Not exactly four comma-separated values, or one is not a number.
        ContainerError: The numbers are outside the supported container range.
    """
    text = _spec_text(spec, "container")
    if "," not in text:
        return get_preset(text).container
    parts = [part.strip() for part in text.split(",")]
    if len(parts) != 4:
        raise InvalidInputError(
            f"container spec {spec!r} has {len(parts)} values; expected 4 numbers 'a,b,n,h' "
            "in metres, or a preset name"
        )
    a, b, n, h = _spec_numbers(spec, "container", "abnh", parts)
    return Container(a=a, b=b, n=n, h=h)


def _spec_text(spec: object, what: str) -> str:
    """``spec`` stripped; a ``what`` spec that is not a string is refused."""
    if not isinstance(spec, str):
        raise InvalidInputError(f"{what} spec must be a string, got {type(spec).__name__}")
    return spec.strip()


def _spec_numbers(spec: str, what: str, labels: Sequence[str], parts: Sequence[str]) -> list[float]:
    """``parts`` of a ``what`` spec as numbers, one per label; the first that is not a number
    is refused by its label."""
    values: list[float] = []
    for label, part in zip(labels, parts, strict=False):
        try:
            values.append(float(part))
        except ValueError:
            message = f"{what} spec {spec!r}: {label} = {part!r} is not a number"
            raise InvalidInputError(message) from None
    return values


def _read_presets(path: Path) -> tuple[dict[str, Preset], dict[str, ToolPreset]]:
    from pydantic import ValidationError

    from planner.jsonfile import problem
    from planner.objects_file import ObjectsFile

    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise PlannerError(f"{path}: cannot read the container presets ({exc})") from exc
    try:
        parsed = ObjectsFile.model_validate(raw)
    except ValidationError as exc:
        raise PlannerError(f"{path}: {problem(exc, ObjectsFile, raw, path.name)}") from None
    presets: dict[str, Preset] = {}
    for name, entry in parsed.objects.items():
        try:
            container = Container(a=entry.a, b=entry.b, n=entry.n, h=entry.h, wall_m=entry.wall_m)
        except InvalidInputError as exc:
            raise PlannerError(f"{path}: bad value in 'objects.{name}': {exc}") from None
        presets[name] = Preset(name, entry.display_name, container, entry.role, entry.source)
    tools: dict[str, ToolPreset] = {}
    for name, item in parsed.tools.items():
        try:
            bowl = Container(**item.bowl.model_dump())
            tool = make_tool(item.shape, bowl, item.handle_length_m, item.handle_width_m)
        except InvalidInputError as exc:
            raise PlannerError(f"{path}: bad value in 'tools.{name}': {exc}") from None
        tools[name] = ToolPreset(
            name, item.display_name, replace(tool, note=item.source), item.source
        )
    return presets, tools
