"""Container presets for real (YCB) objects, loaded from ``assets/objects.json``.

The JSON file is the single source of truth (sizes in metres, REFERENCE §5); this module only
reads and validates it, and turns user strings into :class:`~planner.containers.Container`.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, cast, get_args

from planner.containers import Container
from planner.errors import InvalidInputError, PlannerError, UnknownPresetError

__all__ = ["OBJECTS_PATH", "Preset", "Role", "get_preset", "load_presets", "parse_container"]

OBJECTS_PATH = Path(__file__).resolve().parents[1] / "assets" / "objects.json"

Role = Literal["primary", "passive", "either"]
_ROLES: tuple[str, ...] = get_args(Role)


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


def load_presets() -> dict[str, Preset]:
    """All presets of ``assets/objects.json`` by name (the file is read once; a fresh dict).

    Raises:
        PlannerError: The bundled file is missing or malformed — a packaging bug, not a user
            error.
    """
    return dict(_cached_presets())


@functools.cache
def _cached_presets() -> dict[str, Preset]:
    return _read_presets(OBJECTS_PATH)


def get_preset(name: str) -> Preset:
    """The preset called ``name``.

    Raises:
        UnknownPresetError: No such preset; the error lists the valid names.
    """
    presets = _cached_presets()
    try:
        return presets[name]
    except KeyError:
        raise UnknownPresetError(name, list(presets)) from None


def parse_container(spec: str) -> Container:
    """A container from a preset name or from ``"a,b,n,h"`` in metres.

    Examples: ``"bowl"``, ``"0.03,0.03,2,0.1"``.

    Raises:
        UnknownPresetError: ``spec`` has no comma and is not a preset name.
        InvalidInputError: Not exactly four comma-separated values, or one is not a number.
        ContainerError: The numbers are outside the supported container range.
    """
    if not isinstance(spec, str):
        raise InvalidInputError(f"container spec must be a string, got {type(spec).__name__}")
    text = spec.strip()
    if "," not in text:
        return get_preset(text).container
    parts = [part.strip() for part in text.split(",")]
    if len(parts) != 4:
        raise InvalidInputError(
            f"container spec {spec!r} has {len(parts)} values; expected 4 numbers 'a,b,n,h' "
            "in metres, or a preset name"
        )
    values: list[float] = []
    for label, part in zip("abnh", parts, strict=True):
        try:
            values.append(float(part))
        except ValueError:
            raise InvalidInputError(
                f"container spec {spec!r}: {label} = {part!r} is not a number"
            ) from None
    a, b, n, h = values
    return Container(a=a, b=b, n=n, h=h)


def _read_presets(path: Path) -> dict[str, Preset]:
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
        objects = raw["objects"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise PlannerError(f"{path}: cannot read the container presets ({exc})") from exc
    if not isinstance(objects, dict) or not objects:
        raise PlannerError(f"{path}: 'objects' must be a non-empty mapping")
    presets: dict[str, Preset] = {}
    for name, entry in objects.items():
        try:
            role = entry["role"]
            if role not in _ROLES:
                raise ValueError(f"role {role!r} is not one of {', '.join(_ROLES)}")
            sizes = {key: float(entry[key]) for key in ("a", "b", "n", "h")}
            if not all(math.isfinite(v) for v in sizes.values()):
                raise ValueError("sizes must be finite")
            wall = {"wall_m": float(entry["wall_m"])} if "wall_m" in entry else {}
            presets[name] = Preset(
                name=name,
                display_name=str(entry["display_name"]),
                container=Container(**sizes, **wall),
                role=cast(Role, role),
                source=str(entry["source"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise PlannerError(f"{path}: preset {name!r} is malformed ({exc})") from exc
    return presets
