"""``task.json``: the objects of a demonstration (optional; missing means :data:`DEFAULT_TASK`).

Read by :mod:`planner.demonstration.task_json` (pydantic, imported only when there is a
``task.json`` to read): every key is optional and keeps the value of
:data:`DEFAULT_TASK` when missing; an unknown key, a value of the wrong type or out of range
is a :class:`~planner.errors.DemonstrationFormatError` naming the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from planner.containers import Container
from planner.grasp import REFERENCE_GRASP, Grasp
from planner.tasks import TaskKind
from planner.tools import Tool

__all__ = [
    "DEFAULT_TASK",
    "TASK_FILE",
    "DemonstrationTask",
    "container_to_json",
    "task_to_json",
    "tool_to_json",
]

TASK_FILE = "task.json"


@dataclass(frozen=True)
class DemonstrationTask:
    """The objects a demonstration was recorded with.

    Attributes:
        primary: Container held in the left gripper (poured from).
        passive: Container standing on the table (poured into, or scooped from).
        grasp: How the primary sits in the gripper.
        description: Free text from ``task.json``.
        kind: The task declared in ``task.json`` (``"task"``), ``None`` when not declared
            (it is recognised from the recording, :mod:`planner.tasks.recognise`).
        tool: The scooping tool declared in ``task.json`` (``"tool"``), ``None`` when not
            declared (a scoop's tool is then estimated from the recording).
    """

    primary: Container
    passive: Container
    grasp: Grasp
    description: str = ""
    kind: TaskKind | None = None
    tool: Tool | None = None


DEFAULT_TASK = DemonstrationTask(
    primary=Container(0.0325, 0.0325, 2, 0.10),  # YCB tomato soup can (REFERENCE §5)
    passive=Container(0.08, 0.08, 2, 0.055),  # YCB bowl
    grasp=REFERENCE_GRASP,
)


def container_to_json(c: Container) -> dict[str, float]:
    """``{"a", "b", "n", "h", "wall_m"}`` of a container, as in ``task.json`` [m]."""
    return {"a": c.a, "b": c.b, "n": c.n, "h": c.h, "wall_m": c.wall_m}


def tool_to_json(tool: Tool) -> dict[str, Any]:
    """A declared tool as in ``task.json`` (every key, so it reads back unchanged)."""
    return {
        "shape": tool.shape.value,
        "bowl": container_to_json(tool.bowl),
        "handle_length_m": tool.handle_length_m,
        "handle_width_m": tool.handle_width_m,
        "grip": {
            "offset_m": [float(v) for v in tool.grip_offset_m],
            "rpy_rad": [float(v) for v in tool.grip_rpy_rad],
        },
    }


def task_to_json(task: DemonstrationTask) -> dict[str, Any]:
    """The task as a JSON-ready dict that :func:`task_from_json` reads back unchanged."""
    out: dict[str, Any] = {
        "primary": container_to_json(task.primary),
        "passive": container_to_json(task.passive),
        "grasp": {
            "offset_m": [float(v) for v in task.grasp.offset_m],
            "rpy_rad": [float(v) for v in task.grasp.rpy_rad],
        },
    }
    if task.description:
        out["description"] = task.description
    if task.kind is not None:
        out["task"] = task.kind.value
    if task.tool is not None:
        out["tool"] = tool_to_json(task.tool)
    return out
