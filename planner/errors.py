"""One exception root for the planner library.

Every error the library raises on purpose is a :class:`PlannerError`. The API maps
:class:`InvalidInputError` (and subclasses) to HTTP 4xx with the message; anything else that
escapes is a bug.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from enum import StrEnum
from typing import TypeVar

__all__ = [
    "ContainerError",
    "DemonstrationFormatError",
    "InvalidInputError",
    "JointLimitError",
    "NotAPourError",
    "NotAScoopError",
    "NotExportableError",
    "PlannerError",
    "ReplayBudgetError",
    "UnclearTaskError",
    "UnknownPresetError",
    "UnreachableError",
    "WrongTaskError",
    "parse_choice",
]

_Choice = TypeVar("_Choice", bound=StrEnum)


class PlannerError(Exception):
    """Root of every error raised on purpose by :mod:`planner`."""


class InvalidInputError(PlannerError, ValueError):
    """The caller passed something the planner cannot use (bad shape, NaN, out of range)."""


def parse_choice(
    choices: type[_Choice],
    value: str,
    what: str,
    error: Callable[[str], Exception] = InvalidInputError,
) -> _Choice:
    """The member of the string enum ``choices`` called ``value``.

    Raises:
        InvalidInputError: (or ``error``) No such member; the message names ``what`` and
            lists the valid values.
    """
    try:
        return choices(value)
    except ValueError:
        valid = ", ".join(c.value for c in choices)
        raise error(f"unknown {what} {value!r}; choose one of: {valid}") from None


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


class ReplayBudgetError(InvalidInputError):
    """A recording whose replay would take more tracker steps than its length allows.

    The replay of a demonstration is bounded per recorded row, so that preparing one costs
    O(rows) time and memory; an arm that jumps between poses from row to row (no person moves
    the arm that fast) exceeds the bound.

    Attributes:
        steps: Nominal steps of the replay through the guiding poses.
        rows: Recorded rows.
        limit: Steps allowed for that many rows.
    """

    def __init__(self, steps: float, rows: int, limit: float) -> None:
        self.steps = float(steps)
        self.rows = int(rows)
        self.limit = float(limit)
        super().__init__(
            f"joint_angles.csv: the arm moves too far between rows for a kinesthetic "
            f"recording: replaying its {rows} rows would take {steps:.0f} tracker steps, more "
            f"than the {limit:.0f} allowed (a jumping or corrupted recording?)"
        )

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.steps, self.rows, self.limit))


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
    """Reaching the goal would need a joint outside its limits.

    Attributes:
        joint: Name of the joint at its limit (``left_w1``; the first in arm order when
            several are), or ``None`` when unknown.
        value: Its angle where the motion stopped [rad].
        limits: Its ``(lower, upper)`` limits [rad].
        joints: Names of every joint at a limit there, ``joint`` first.
        path: The partial path (as :class:`UnreachableError`).
    """

    # Joints within this of the one closest to its limit are at their limits too [rad].
    AT_LIMIT_TOL_RAD = 1e-3

    def __init__(
        self,
        message: str,
        path: object = None,
        joint: str | None = None,
        value: float | None = None,
        limits: tuple[float, float] | None = None,
        joints: tuple[str, ...] = (),
    ) -> None:
        super().__init__(message, path)
        self.joint = joint
        self.value = value
        self.limits = limits
        self.joints = joints or ((joint,) if joint is not None else ())

    @classmethod
    def at_limits(
        cls,
        message: str,
        q: Iterable[float],
        names: Sequence[str],
        lower: Iterable[float],
        upper: Iterable[float],
        path: object = None,
    ) -> JointLimitError:
        """The error for configuration ``q`` (7,) [rad]: names the joints closest to a limit.

        ``names``, ``lower`` and ``upper`` [rad] are per joint, in the order of ``q``.
        """
        rows = [(float(v), float(lo), float(hi)) for v, lo, hi in zip(q, lower, upper, strict=True)]
        margins = [min(v - lo, hi - v) for v, lo, hi in rows]
        tightest = min(margins)
        at = [i for i, m in enumerate(margins) if m <= tightest + cls.AT_LIMIT_TOL_RAD]
        detail = "; ".join(
            f"{names[i]} = {rows[i][0]:.3f} rad is at its limit "
            f"[{rows[i][1]:.3f}, {rows[i][2]:.3f}] rad"
            for i in at
        )
        first = at[0]
        return cls(
            f"{message} ({detail})",
            path,
            names[first],
            rows[first][0],
            (rows[first][1], rows[first][2]),
            tuple(names[i] for i in at),
        )

    def __reduce__(self) -> tuple[object, ...]:
        return (
            type(self),
            (str(self), self.path, self.joint, self.value, self.limits, self.joints),
        )


class WrongTaskError(InvalidInputError):
    """The demonstration does not look like the task it is planned as (or does not say
    which task it is).

    Attributes:
        demonstration: Its name.
        warnings: What the recording does instead, one sentence each.
    """

    def __init__(self, demonstration: str, warnings: tuple[str, ...]) -> None:
        self.demonstration = demonstration
        self.warnings = tuple(warnings)
        super().__init__(
            f"demonstration {demonstration!r} {self._what}: "
            + " ".join(self.warnings)
            + " (to plan anyway: options.allow_non_pour, or --allow-non-pour)"
        )

    _what = "does not look like its task"

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.demonstration, self.warnings))


class NotAScoopError(WrongTaskError):
    """The demonstration, planned as a scoop, does not look like one."""

    _what = "is not a scoop from its passive"


class UnclearTaskError(WrongTaskError):
    """The recording does not show which task it is, and none was declared."""

    _what = "is neither clearly a pour nor a scoop; declare its task"


class NotAPourError(WrongTaskError):
    """The demonstration does not look like a pour into its recorded passive container.

    Attributes:
        demonstration: Its name.
        warnings: What the recording does instead, one sentence each.
    """

    _what = "is not a pour into its passive"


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
