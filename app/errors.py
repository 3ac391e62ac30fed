"""The errors of ``app/``, under the planner's root :class:`~planner.errors.PlannerError`.

One hierarchy for the whole program: whatever ``app/`` raises on purpose is a
:class:`AppError`, and everything the planner raises is a ``PlannerError``, so the command line
and the API each catch one root. Like the planner's errors, each survives a process pool with
its attributes (``__reduce__`` where the constructor takes more than the message).

======================================  ===================================================
``AppError``                            root of the errors below
``ServiceError``                        the planning service (stored state, the pool)
``NotFound`` / ``Conflict``             unknown id / contradicts the stored state
``Overloaded`` / ``PlanTimeout``        retry after ``retry_after_s`` seconds
``ResourceLimitExceeded``               a request needed more memory than a worker may use
``StorageError``                        the database (closed, or from a newer version)
``ScenePortInUseError``                 the 3D scene's port is taken (also an ``OSError``)
``CliError``                            a command-line mistake (one line, exit status 2)
======================================  ===================================================
"""

from __future__ import annotations

from planner.errors import PlannerError

__all__ = [
    "AppError",
    "CliError",
    "Conflict",
    "NotFound",
    "Overloaded",
    "PlanTimeout",
    "ResourceLimitExceeded",
    "ScenePortInUseError",
    "ServiceError",
    "StorageError",
]


class AppError(PlannerError):
    """Root of every error ``app/`` raises on purpose."""


class ServiceError(AppError):
    """Root of the planning service's own errors (bad planner input stays a PlannerError)."""


class NotFound(ServiceError):  # noqa: N818 (public API names)
    """No demonstration or plan with that id."""


class Conflict(ServiceError):  # noqa: N818 (public API names)
    """The request contradicts the stored state (name taken, built-in, still referenced)."""


class Overloaded(ServiceError):  # noqa: N818 (public API names)
    """Every worker is busy and the queue is full; retry after ``retry_after_s`` [s]."""

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (str(self), self.retry_after_s))


class PlanTimeout(Overloaded):
    """The plan was not done within the per-request time limit; nothing was stored."""


class ResourceLimitExceeded(ServiceError):  # noqa: N818 (public API names)
    """A request made its worker pass the memory ceiling; the worker was replaced, nothing
    was stored. Retrying the same request fails the same way (a 422, not a 503)."""


class StorageError(AppError):
    """The database cannot be used (closed, or written by a newer program)."""


class ScenePortInUseError(AppError, OSError):
    """The scene's port is taken; viser would otherwise silently move to the next one.

    Built like an ``OSError``: ``ScenePortInUseError(errno.EADDRINUSE, message)``.
    """


class CliError(AppError):
    """A user-facing command-line error: printed as one line, exit status 2."""
