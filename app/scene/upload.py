"""Upload a demonstration folder through the page, one file at a time.

The files are told apart by name (``joint_angles.csv``, ``object_poses.csv``, ``task.json``,
``geometry.txt``), else by content (the recorder's header, a 4 × 4 matrix, JSON with
``source`` and ``destination`` is a ``geometry.txt``, other JSON a ``task.json``). A
``geometry.txt`` is converted to a ``task.json`` (:func:`planner.demonstration.
task_json_from_geometry`); the service then parses, prepares and stores the demonstration like
``POST /api/demonstrations``. The task kind may be declared in the page
(:meth:`PendingUpload.task_json` writes it into ``task.json``'s ``"task"``), else it is
detected from the recording.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

from app.service.catalogue import declare_task
from planner.containers import Container
from planner.demonstration import (
    DEFAULT_TASK,
    GEOMETRY_FILE,
    JOINT_ANGLES_FILE,
    OBJECT_POSES_FILE,
    RECORDER_HEADER,
    TASK_FILE,
    container_to_json,
    task_json_from_geometry,
)
from planner.errors import DemonstrationFormatError

__all__ = [
    "DETECT_TASK",
    "MAX_FILE_BYTES",
    "PAPER_PASSIVE",
    "PAPER_PRIMARY",
    "TASK_CHOICES",
    "PendingUpload",
    "assumed_markdown",
    "kind_of",
]

DETECT_TASK = "Detect from the recording"
# The upload's task picker: label → the ``"task"`` of task.json (None: detected).
TASK_CHOICES: dict[str, str | None] = {DETECT_TASK: None, "Pour": "pour", "Scoop": "scoop"}

MAX_FILE_BYTES = 5 * 1024 * 1024  # the default of Settings.max_upload_bytes
# The pickers' entries for the objects a folder without task.json gets (DEFAULT_TASK).
PAPER_PRIMARY = "The paper's soup can"
PAPER_PASSIVE = "The paper's bowl"
KINDS = (JOINT_ANGLES_FILE, OBJECT_POSES_FILE, TASK_FILE, GEOMETRY_FILE)


def kind_of(name: str, text: str) -> str:
    """Which file of a folder ``text`` is (one of :data:`KINDS`).

    Raises:
        DemonstrationFormatError: Neither its name nor its content says.
    """
    base = name.rsplit("/", 1)[-1].strip().lower()
    if base in KINDS:
        return base
    body = text.removeprefix("\ufeff").lstrip()
    if body.startswith(RECORDER_HEADER[0] + ","):
        return JOINT_ANGLES_FILE
    if body.startswith("{"):
        try:
            obj = json.loads(body)
        except json.JSONDecodeError:
            obj = None
        if isinstance(obj, dict):
            return GEOMETRY_FILE if {"source", "destination"} <= set(obj) else TASK_FILE
    rows = [line for line in body.splitlines() if line.strip()]
    if len(rows) == 4 and all(len(r.split(",")) == 4 for r in rows):
        return OBJECT_POSES_FILE
    raise DemonstrationFormatError(
        name, f"not a file of a demonstration folder (expected one of {', '.join(KINDS)})"
    )


@dataclass(frozen=True)
class PendingUpload:
    """The files of a folder received so far, by kind (text)."""

    files: dict[str, str] = field(default_factory=dict)

    def add(self, name: str, content: bytes, limit: int = MAX_FILE_BYTES) -> PendingUpload:
        """With one more file (a later file of the same kind replaces the earlier one);
        ``limit`` is the largest file [bytes] (the server's ``max_upload_bytes``).

        Raises:
            DemonstrationFormatError: Too large, not UTF-8, or not a file of a folder.
        """
        if len(content) > limit:
            raise DemonstrationFormatError(name, f"larger than {limit} bytes")
        try:
            text = content.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise DemonstrationFormatError(name, f"not UTF-8 text ({exc.reason})") from None
        kind = kind_of(name, text)
        files = dict(self.files)
        if kind in (TASK_FILE, GEOMETRY_FILE):  # one description of the objects
            files.pop(TASK_FILE, None)
            files.pop(GEOMETRY_FILE, None)
        files[kind] = text
        return replace(self, files=files)

    @property
    def complete(self) -> bool:
        return JOINT_ANGLES_FILE in self.files and OBJECT_POSES_FILE in self.files

    @property
    def describes_objects(self) -> bool:
        """A ``task.json`` or ``geometry.txt`` is in hand (else sizes must be assumed)."""
        return TASK_FILE in self.files or GEOMETRY_FILE in self.files

    def task_json(
        self, task: str | None = None, assumed: tuple[Container, Container] | None = None
    ) -> str | None:
        """The ``task.json`` text: given, converted from ``geometry.txt``, written from the
        ``assumed`` (primary, passive) when the folder has neither, or ``None``; with
        ``task`` (``"pour"`` or ``"scoop"``) that task declared in it
        (:func:`app.service.catalogue.declare_task`).

        Raises:
            DemonstrationFormatError: ``task`` is given and the task file is no JSON object,
                or it declares another kind.
        """
        if GEOMETRY_FILE in self.files:
            text: str | None = task_json_from_geometry(self.files[GEOMETRY_FILE])
        elif TASK_FILE in self.files:
            text = self.files[TASK_FILE]
        elif assumed is not None and assumed != (DEFAULT_TASK.primary, DEFAULT_TASK.passive):
            primary, passive = assumed
            text = json.dumps(
                {"primary": container_to_json(primary), "passive": container_to_json(passive)}
            )
        else:
            text = None
        return text if task is None else declare_task(text, task)

    def suggested_name(self) -> str:
        """The ``"name"`` of the task file, if it has one."""
        text = self.files.get(TASK_FILE)
        if text:
            try:
                name = json.loads(text).get("name")
            except (json.JSONDecodeError, AttributeError):
                return ""
            return name if isinstance(name, str) else ""
        return ""

    def summary(self) -> str:
        """Markdown list of what is in hand and what is missing."""
        lines = [f"✓ {kind}" for kind in KINDS if kind in self.files]
        lines += [
            f"… {kind} (needed)"
            for kind in (JOINT_ANGLES_FILE, OBJECT_POSES_FILE)
            if kind not in self.files
        ]
        return "  \n".join(lines)


def _sizes_cm(c: Container) -> str:
    return f"{200 * c.a:.1f} × {200 * c.b:.1f} cm, {100 * c.h:.1f} cm tall"


def assumed_markdown(primary: Container, passive: Container) -> str:
    """What a folder without ``task.json`` or ``geometry.txt`` will be planned with."""
    return (
        "⚠ No `task.json` or `geometry.txt`: the objects' sizes are assumed — held "
        f"{_sizes_cm(primary)}, passive {_sizes_cm(passive)}. Pick the objects recorded "
        "below before adding (or add the folder's `task.json`)."
    )
