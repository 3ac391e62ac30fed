"""Reading and writing one kinesthetic demonstration in the layout the Baxter tools produce.

One module per file of the folder: :mod:`~planner.demonstration.recording`
(``joint_angles.csv``), :mod:`~planner.demonstration.object_pose` (``object_poses.csv``),
:mod:`~planner.demonstration.task_file` (``task.json``), and
:mod:`~planner.demonstration.folder` (the folder and the :class:`Demonstration`).

A demonstration is a folder with three files:

``joint_angles.csv``
    Written by Rethink's ``joint_recorder.py`` (REFERENCE §4): comma separated, header exactly
    :data:`RECORDER_HEADER`, one row per sample. ``time`` is seconds since the recorder started
    (the first row is usually not 0), joints are radians, the gripper columns are 0–100 (% open,
    0 = closed). CRLF line ends, a UTF-8 BOM, whitespace around cells and trailing blank lines
    are tolerated. Left-arm values up to :data:`JOINT_LIMIT_SLACK_RAD` beyond a joint limit are
    sensor noise and are clipped into the limits; anything further is rejected.

``object_poses.csv``
    ``T_world_passive``: the passive container's base frame in Baxter's ``base`` frame, a 4×4
    homogeneous matrix, one row per line, four comma-separated numbers per line [m]. The
    rotation must be orthonormal within 1e-3 (small deviations are removed by SVD) and the
    container's z axis must be within :data:`MAX_PASSIVE_TILT_DEG` of world +Z, since
    containers stand upright on the table.

``task.json`` or the lab's ``geometry.txt`` (optional; missing means :data:`DEFAULT_TASK`;
``geometry.txt`` is converted by :mod:`~planner.demonstration.geometry_file`)
    The objects of the demonstration. Every key is optional; missing keys keep the value of
    :data:`DEFAULT_TASK`, unknown keys are an error::

        {
          "name": "pour_soup_into_bowl",             # str, names the demonstration
          "description": "free text",                # str
          "primary": {"a": 0.0325, "b": 0.0325, "n": 2, "h": 0.10, "wall_m": 0.003},  # [m]
          "passive": {"a": 0.08, "b": 0.08, "n": 2, "h": 0.055},                       # [m]
          "grasp": {"offset_m": [0.021, 0.0, -0.0967], "rpy_rad": [0.0, -1.5708, 0.0]},
          "task": "scoop",                           # "pour" | "scoop"; missing: recognised
          "tool": {"preset": "spoon", "handle_length_m": 0.12}   # scooping tool (optional)
        }

    ``primary`` is the container in the gripper, ``passive`` the one poured into; both are
    :class:`~planner.containers.Container` super-ellipses (``a``, ``b`` half-widths, ``n``
    exponent, ``h`` height, ``wall_m`` wall thickness, all metres except ``n``). ``grasp`` is a
    :class:`~planner.grasp.Grasp` in ``left_gripper`` coordinates. ``task`` declares the
    task kind (it overrides :func:`~planner.tasks.recognise.recognise_task`); ``tool`` is the
    held tool of a scoop (:class:`~planner.tools.Tool`: a ``preset`` of ``objects.json``'s
    tools with any of ``shape``, ``bowl``, ``handle_length_m``, ``handle_width_m``, ``grip``
    replaced); without it a scoop's tool is estimated from the recording.

Every problem with a file raises :class:`~planner.errors.DemonstrationFormatError` naming the
file, the 1-based line where there is one, and what is wrong.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from planner.demonstration.folder import (
    Demonstration,
    load_demonstration_texts,
    read_demonstration,
    write_demonstration,
)
from planner.demonstration.geometry_file import GEOMETRY_FILE, task_json_from_geometry
from planner.demonstration.object_pose import (
    MAX_PASSIVE_TILT_DEG,
    OBJECT_POSES_FILE,
    format_object_pose,
    parse_object_pose,
)
from planner.demonstration.recording import (
    GRIPPER_RANGE,
    JOINT_ANGLES_FILE,
    JOINT_LIMIT_SLACK_RAD,
    RECORDER_HEADER,
    JointRecording,
    format_joint_angles,
    parse_joint_angles,
    write_joint_angles,
)
from planner.demonstration.task_file import (
    DEFAULT_TASK,
    TASK_FILE,
    DemonstrationTask,
    container_to_json,
    task_to_json,
)

if TYPE_CHECKING:
    from planner.demonstration.task_json import task_from_json

__all__ = [
    "DEFAULT_TASK",
    "GEOMETRY_FILE",
    "GRIPPER_RANGE",
    "JOINT_ANGLES_FILE",
    "JOINT_LIMIT_SLACK_RAD",
    "MAX_PASSIVE_TILT_DEG",
    "OBJECT_POSES_FILE",
    "RECORDER_HEADER",
    "TASK_FILE",
    "Demonstration",
    "DemonstrationTask",
    "JointRecording",
    "container_to_json",
    "format_joint_angles",
    "format_object_pose",
    "load_demonstration_texts",
    "parse_joint_angles",
    "parse_object_pose",
    "read_demonstration",
    "task_from_json",
    "task_json_from_geometry",
    "task_to_json",
    "write_demonstration",
    "write_joint_angles",
]


def __getattr__(name: str) -> Any:
    """``task_from_json`` on first use: it loads pydantic, which reading a folder without a
    ``task.json`` never needs (PEP 562)."""
    if name == "task_from_json":
        from planner.demonstration.task_json import task_from_json

        return task_from_json
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
