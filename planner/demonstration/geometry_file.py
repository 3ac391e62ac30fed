"""The lab's ``geometry.txt`` (the browser tool dibyendu/robotics-simulator), read as a task.

Layout: ``{"source": {"a", "b", "n", "height"}, "destination": {"a", "b", "n", "height"}}``
in metres — the held container (``source``) and the one poured into (``destination``), each a
super-ellipse with its rim at ``height``. It becomes the ``primary`` and ``passive`` of a
``task.json`` (heights as ``h``; wall and grasp stay at :data:`DEFAULT_TASK`'s), so a folder
recorded for that tool uploads here as it is.
"""

from __future__ import annotations

import functools
import json
import math
from typing import Any

from planner.demonstration.task_file import DEFAULT_TASK, task_to_json
from planner.errors import DemonstrationFormatError

__all__ = ["GEOMETRY_FILE", "task_json_from_geometry"]

GEOMETRY_FILE = "geometry.txt"


@functools.cache
def _geometry_model() -> Any:
    """The pydantic model of the file, made on first use (pydantic's import is ~0.05 s that
    reading a folder without a ``geometry.txt`` never needs)."""
    from pydantic import BaseModel, ConfigDict, Field

    class _Shape(BaseModel):
        model_config = ConfigDict(extra="forbid", strict=True)

        a: float = Field(gt=0.0, description="half-width along x [m]")
        b: float = Field(gt=0.0, description="half-width along y [m]")
        n: float = Field(gt=0.0, description="super-ellipse exponent")
        height: float = Field(gt=0.0, description="rim height [m]")

    class _Geometry(BaseModel):
        model_config = ConfigDict(extra="forbid", strict=True)

        source: _Shape
        destination: _Shape

    return _Geometry


def task_json_from_geometry(text: str, source: str = GEOMETRY_FILE) -> str:
    """The ``task.json`` text of a ``geometry.txt``: source → primary, destination → passive.

    Raises:
        DemonstrationFormatError: Not JSON, a key missing or unknown, or a size that is not a
            positive number (the message names the key).
    """
    try:
        obj: Any = json.loads(text.removeprefix("\ufeff"), parse_constant=lambda c: math.nan)
    except json.JSONDecodeError as exc:
        raise DemonstrationFormatError(source, f"not valid JSON: {exc.msg}", exc.lineno) from None
    from pydantic import ValidationError

    try:
        geometry = _geometry_model().model_validate(obj)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "the file"
        raise DemonstrationFormatError(source, f"'{where}': {first['msg']}") from None
    task = task_to_json(DEFAULT_TASK)
    for role, shape in (("primary", geometry.source), ("passive", geometry.destination)):
        task[role] = {**task[role], "a": shape.a, "b": shape.b, "n": shape.n, "h": shape.height}
    task["description"] = f"containers from {source}"
    return json.dumps(task, indent=2)
