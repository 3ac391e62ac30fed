"""Reading ``task.json``: its pydantic models (the task: :mod:`~planner.demonstration.task_file`).

Imported when a ``task.json`` is read (pydantic and its models cost ~0.1 s of start-up a
folder without one never needs): every key is optional and keeps the value of
:data:`~planner.demonstration.task_file.DEFAULT_TASK` when missing; an unknown key, a value of
the wrong type or out of range is a :class:`~planner.errors.DemonstrationFormatError` naming
the file and the key.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from planner.containers import Container
from planner.demonstration.task_file import DEFAULT_TASK, TASK_FILE, DemonstrationTask
from planner.errors import ContainerError, DemonstrationFormatError, InvalidInputError
from planner.grasp import Grasp
from planner.jsonfile import Number, Text, json_outline_problem, problem
from planner.presets import get_tool_preset, make_tool
from planner.tasks import TaskKind
from planner.tools import Tool, ToolShape

__all__ = [
    "ContainerJson",
    "GraspJson",
    "TaskFile",
    "ToolJson",
    "decode_task_json",
    "task_from_json",
]

_NUMBER = "a finite number"
_UNSET = math.nan  # "not in the file": a model default, never the value of a valid key
Vector3 = tuple[Number, Number, Number]


def _over(default: object, given: BaseModel) -> dict[str, Any]:
    """The fields of ``given``'s model taken from ``default``, except those the file set."""
    values = {name: getattr(default, name) for name in type(given).model_fields}
    return values | {name: getattr(given, name) for name in given.model_fields_set}


class ContainerJson(BaseModel):
    """A container in ``task.json``: any of ``a``, ``b``, ``n``, ``h``, ``wall_m`` [m]."""

    model_config = ConfigDict(extra="forbid")

    a: Number = Field(default=_UNSET, description=_NUMBER)
    b: Number = Field(default=_UNSET, description=_NUMBER)
    n: Number = Field(default=_UNSET, description=_NUMBER)
    h: Number = Field(default=_UNSET, description=_NUMBER)
    wall_m: Number = Field(default=_UNSET, description=_NUMBER)

    def container(self, default: Container, key: str, source: str) -> Container:
        """``default`` with the keys given here replaced."""
        try:
            return Container(**_over(default, self))
        except ContainerError as exc:
            raise DemonstrationFormatError(source, f"bad value in '{key}': {exc}") from None


class GraspJson(BaseModel):
    """The grasp in ``task.json``: ``offset_m`` [m] and ``rpy_rad`` [rad], 3 numbers each."""

    model_config = ConfigDict(extra="forbid")

    offset_m: Vector3 = Field(default=(_UNSET,) * 3, description="a list of 3 numbers")
    rpy_rad: Vector3 = Field(default=(_UNSET,) * 3, description="a list of 3 numbers")

    def grasp(self, default: Grasp, source: str) -> Grasp:
        """``default`` with the keys given here replaced."""
        try:
            return Grasp(**_over(default, self))
        except InvalidInputError as exc:
            raise DemonstrationFormatError(source, f"bad value in 'grasp': {exc}") from None


class ToolJson(BaseModel):
    """The scooping tool in ``task.json``: a ``preset`` name (default ``"spoon"``, or
    ``"mug"`` for ``"shape": "cup"``) with any of ``shape``, ``bowl``, ``handle_length_m``,
    ``handle_width_m`` and ``grip`` (``offset_m``, ``rpy_rad`` of the tool frame in
    ``left_gripper`` coordinates, :mod:`planner.tools`) replaced."""

    model_config = ConfigDict(extra="forbid")

    preset: Text | None = Field(default=None, description="a tool preset name")
    shape: Literal["spoon", "cup"] | None = Field(default=None, description="'spoon' or 'cup'")
    bowl: ContainerJson = ContainerJson()
    handle_length_m: Number = Field(default=_UNSET, description=_NUMBER)
    handle_width_m: Number = Field(default=_UNSET, description=_NUMBER)
    grip: GraspJson = GraspJson()

    def tool(self, source: str) -> Tool:
        """The preset with the keys given here replaced."""
        shape = ToolShape(self.shape) if self.shape else None
        name = self.preset or ("mug" if shape is ToolShape.CUP else "spoon")
        try:
            base = get_tool_preset(name).tool
            shape = shape or base.shape
            bowl = self.bowl.container(base.bowl, "tool.bowl", source)
            set_ = self.model_fields_set
            length = self.handle_length_m if "handle_length_m" in set_ else base.handle_length_m
            width = self.handle_width_m if "handle_width_m" in set_ else base.handle_width_m
            if shape is ToolShape.CUP:
                length = 0.0
            tool = make_tool(shape, bowl, length, width)
            if self.grip.model_fields_set:
                default = Grasp(tool.grip_offset_m, tool.grip_rpy_rad)
                grip = self.grip.grasp(default, source)
                tool = replace(tool, grip_offset_m=grip.offset_m, grip_rpy_rad=grip.rpy_rad)
            return tool
        except InvalidInputError as exc:
            if isinstance(exc, DemonstrationFormatError):
                raise
            raise DemonstrationFormatError(source, f"bad value in 'tool': {exc}") from None


class TaskFile(BaseModel):
    """The whole of ``task.json`` (layout in :mod:`planner.demonstration`)."""

    model_config = ConfigDict(extra="forbid")

    name: Text | None = Field(default=None, pattern=r"\S", description="a non-empty string")
    description: Text = Field(default=DEFAULT_TASK.description, description="a string")
    primary: ContainerJson = ContainerJson()
    passive: ContainerJson = ContainerJson()
    grasp: GraspJson = GraspJson()
    task: Literal["pour", "scoop"] | None = Field(default=None, description="'pour' or 'scoop'")
    tool: ToolJson | None = None

    @classmethod
    def read(cls, obj: Any, source: str) -> TaskFile:
        """Validate the decoded JSON ``obj``.

        Raises:
            DemonstrationFormatError: Naming ``source`` and the key that is wrong.
        """
        try:
            return cls.model_validate(obj)
        except ValidationError as exc:
            raise DemonstrationFormatError(source, problem(exc, cls, obj, TASK_FILE)) from None

    def demonstration_task(self, source: str) -> DemonstrationTask:
        """The task: :data:`DEFAULT_TASK` with the keys of the file replaced."""
        return DemonstrationTask(
            primary=self.primary.container(DEFAULT_TASK.primary, "primary", source),
            passive=self.passive.container(DEFAULT_TASK.passive, "passive", source),
            grasp=self.grasp.grasp(DEFAULT_TASK.grasp, source),
            description=self.description,
            kind=TaskKind(self.task) if self.task else None,
            tool=self.tool.tool(source) if self.tool is not None else None,
        )


def decode_task_json(text: str, source: str) -> tuple[DemonstrationTask, str | None]:
    """The task and the ``"name"`` (if any) of the text of a ``task.json``."""
    if (refusal := json_outline_problem(text)) is not None:
        raise DemonstrationFormatError(source, refusal)
    try:
        obj = json.loads(text.removeprefix("\ufeff"))
    except json.JSONDecodeError as exc:
        raise DemonstrationFormatError(source, f"not valid JSON: {exc.msg}", exc.lineno) from None
    parsed = TaskFile.read(obj, source)
    return parsed.demonstration_task(source), parsed.name


def task_from_json(obj: Any, source: str = TASK_FILE) -> DemonstrationTask:
    """Build a task from the decoded content of ``task.json`` (layout in the module docstring).

    Args:
        obj: The decoded JSON object (a dict). A ``"name"`` key is checked but not kept here;
            :func:`~planner.demonstration.read_demonstration` uses it.
        source: File name used in error messages.

    Raises:
        DemonstrationFormatError: Unknown keys or invalid values; the message names the key.
    """
    return TaskFile.read(obj, source).demonstration_task(source)
