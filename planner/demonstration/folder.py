"""A demonstration folder: the recording, the passive's pose and the task, read and written."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.demonstration._text import frozen_array
from planner.demonstration.object_pose import (
    OBJECT_POSES_FILE,
    format_object_pose,
    parse_object_pose,
)
from planner.demonstration.recording import (
    JOINT_ANGLES_FILE,
    JointRecording,
    format_joint_angles,
    parse_joint_angles,
)
from planner.demonstration.task_file import (
    DEFAULT_TASK,
    TASK_FILE,
    DemonstrationTask,
    task_to_json,
)
from planner.errors import DemonstrationFormatError, InvalidInputError
from planner.files import write_text_atomic

__all__ = ["Demonstration", "load_demonstration_texts", "read_demonstration", "write_demonstration"]


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One demonstration: the recording, where the passive stood, and the objects.

    Compared by identity (it holds arrays).

    Attributes:
        name: Non-empty identifier (folder name unless given).
        recording: The joint recording.
        T_world_passive: (4, 4) read-only pose of the passive's base frame in ``base`` [m].
        task: The containers and grasp.
        source_dir: Folder it was read from, or ``None`` for in-memory uploads.
    """

    name: str
    recording: JointRecording
    T_world_passive: np.ndarray
    task: DemonstrationTask = DEFAULT_TASK
    source_dir: Path | None = field(default=None)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InvalidInputError(
                f"demonstration name must be a non-empty string, got {self.name!r}"
            )
        if not isinstance(self.recording, JointRecording):
            raise InvalidInputError("recording must be a JointRecording")
        if not isinstance(self.task, DemonstrationTask):
            raise InvalidInputError("task must be a DemonstrationTask")
        T = frozen_array(self.T_world_passive, (4, 4), "T_world_passive")
        object.__setattr__(self, "T_world_passive", T)
        if self.source_dir is not None:
            object.__setattr__(self, "source_dir", Path(self.source_dir))

    @property
    def q_left(self) -> np.ndarray:
        """(N, 7) left-arm joints [rad]."""
        return self.recording.q_left

    @property
    def time_s(self) -> np.ndarray:
        """(N,) sample times [s]."""
        return self.recording.time_s


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise DemonstrationFormatError(path, "file is missing")
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DemonstrationFormatError(path, f"not UTF-8 text ({exc.reason})") from None
    except OSError as exc:
        raise DemonstrationFormatError(path, f"cannot read file: {exc.strerror}") from None


def read_demonstration(path: str | Path, name: str | None = None) -> Demonstration:
    """Read a demonstration folder (``joint_angles.csv``, ``object_poses.csv``, ``task.json``).

    Args:
        path: The folder.
        name: Overrides the name; otherwise ``task.json``'s ``"name"``, else the folder name.

    Raises:
        DemonstrationFormatError: Missing folder or file, or a file in the wrong layout.
    """
    folder = Path(path)
    if not folder.exists():
        raise DemonstrationFormatError(folder, "demonstration folder does not exist")
    if not folder.is_dir():
        raise DemonstrationFormatError(folder, "not a folder (expected a demonstration folder)")
    joints_path = folder / JOINT_ANGLES_FILE
    pose_path = folder / OBJECT_POSES_FILE
    task_path = folder / TASK_FILE
    recording = parse_joint_angles(_read_text(joints_path), str(joints_path))
    T_world_passive = parse_object_pose(_read_text(pose_path), str(pose_path))
    task, json_name = DEFAULT_TASK, None
    if task_path.exists():
        from planner.demonstration.task_json import decode_task_json  # pydantic: only then

        task, json_name = decode_task_json(_read_text(task_path), str(task_path))
    return Demonstration(
        name=name or json_name or folder.resolve().name,
        recording=recording,
        T_world_passive=T_world_passive,
        task=task,
        source_dir=folder,
    )


def load_demonstration_texts(
    joint_angles: str, object_poses: str, task_json: str | None, name: str
) -> Demonstration:
    """Build a demonstration from in-memory file contents (REST uploads).

    Args:
        joint_angles: Content of ``joint_angles.csv``.
        object_poses: Content of ``object_poses.csv``.
        task_json: Content of ``task.json``, or ``None`` for :data:`DEFAULT_TASK`.
        name: Name of the demonstration (takes precedence over ``task.json``'s).

    Raises:
        DemonstrationFormatError: A text is not in the expected layout (named by file name).
    """
    recording = parse_joint_angles(joint_angles, JOINT_ANGLES_FILE)
    T_world_passive = parse_object_pose(object_poses, OBJECT_POSES_FILE)
    task = DEFAULT_TASK
    if task_json is not None and task_json.strip():
        from planner.demonstration.task_json import decode_task_json

        task, _ = decode_task_json(task_json, TASK_FILE)
    return Demonstration(name=name, recording=recording, T_world_passive=T_world_passive, task=task)


def write_demonstration(folder: str | Path, demo: Demonstration) -> None:
    """Write ``demo`` as a folder that :func:`read_demonstration` reads back unchanged.

    The folder is created if needed; each of the three files is replaced atomically.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    task = {"name": demo.name, **task_to_json(demo.task)}
    write_text_atomic(out / JOINT_ANGLES_FILE, format_joint_angles(demo.recording))
    write_text_atomic(out / OBJECT_POSES_FILE, format_object_pose(demo.T_world_passive))
    write_text_atomic(out / TASK_FILE, json.dumps(task, indent=2) + "\n")
