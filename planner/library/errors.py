"""Errors of the library package, in the shape of :mod:`planner.errors` (bad input with the
objects needed to act on it, rebuilt from their arguments when they cross a process pool)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from planner.errors import InvalidInputError

__all__ = ["LibraryError", "MixedTaskKindsError", "NoLibraryPlanError"]


class LibraryError(InvalidInputError):
    """A library that cannot be used as given (empty, names twice, a bad budget or grid)."""


class MixedTaskKindsError(LibraryError):
    """A library whose recordings do not all do the same task (a pour and a scoop).

    Attributes:
        kinds: Task kind → the names of the recordings of that kind.
    """

    def __init__(self, kinds: Mapping[str, Sequence[str]]) -> None:
        self.kinds = {k: tuple(v) for k, v in kinds.items()}
        listed = "; ".join(f"{k}: {', '.join(v)}" for k, v in sorted(self.kinds.items()))
        super().__init__(
            f"a library holds recordings of one task kind only, got {listed}; plan each kind "
            "from its own library"
        )

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.kinds,))


class NoLibraryPlanError(LibraryError):
    """No recording of the library could plan the instance at all (each one raised).

    Attributes:
        errors: Recording name → why it could not plan.
    """

    def __init__(self, errors: Mapping[str, str]) -> None:
        self.errors = dict(errors)
        listed = "; ".join(f"{name}: {why}" for name, why in self.errors.items())
        super().__init__(f"no recording of the library could plan this instance ({listed})")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.errors,))
