"""One exception root for the planner library.

Every error the library raises on purpose is a :class:`PlannerError`. The API maps
:class:`InvalidInputError` (and subclasses) to HTTP 4xx with the message; anything else that
escapes is a bug.
"""

from __future__ import annotations

__all__ = [
    "ContainerError",
    "DemonstrationFormatError",
    "InvalidInputError",
    "JointLimitError",
    "NotExportableError",
    "PlannerError",
    "UnknownPresetError",
    "UnreachableError",
]


class PlannerError(Exception):
    """Root of every error raised on purpose by :mod:`planner`."""


class InvalidInputError(PlannerError, ValueError):
    """The caller passed something the planner cannot use (bad shape, NaN, out of range)."""


class DemonstrationFormatError(InvalidInputError):
    """A demonstration file does not follow the recorder layout.

    Attributes:
        path: The offending file.
        line: 1-based line number in that file, or ``None`` when the problem is file-wide.
        problem: What is wrong, in words a person can act on.
    """

    def __init__(self, path: object, problem: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        self.problem = problem
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")

    def __reduce__(self) -> tuple[object, ...]:
        # Errors cross process boundaries (worker pools); rebuild from the constructor's args.
        return (type(self), (self.path, self.problem, self.line))


class ContainerError(InvalidInputError):
    """Container geometry outside the supported physical range."""


class UnknownPresetError(InvalidInputError):
    """A preset name that does not exist; the message lists the valid ones."""

    def __init__(self, name: str, choices: list[str]) -> None:
        self.name = name
        self.choices = sorted(choices)
        super().__init__(f"unknown preset {name!r}; choose one of: {', '.join(self.choices)}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.name, self.choices))


class UnreachableError(PlannerError):
    """The planner could not reach a goal pose (iteration budget or no progress).

    Planning functions return kinematic failures as results; ``JointPath.raise_for_status``
    turns them into this for callers that prefer exceptions. ``path`` is the partial path.
    """

    def __init__(self, message: str, path: object = None) -> None:
        super().__init__(message)
        self.path = path

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (str(self), self.path))


class JointLimitError(UnreachableError):
    """Reaching the goal would need a joint outside its limits."""


class NotExportableError(PlannerError):
    """A plan that did not pass its checks was asked for as a robot playback file.

    Attributes:
        reason: Which checks failed, in one line (from :func:`planner.export.export_refusal`).
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"plan not exportable to the robot: {reason}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.reason,))
