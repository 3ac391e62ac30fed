"""Errors of the study package, in the shape of :mod:`planner.errors` (bad input, with the
objects needed to act on it, rebuilt from their arguments when they cross a process pool)."""

from __future__ import annotations

from collections.abc import Sequence

from planner.errors import InvalidInputError

__all__ = [
    "BackendError",
    "ExperimentConfigError",
    "ResultsConfigMismatchError",
    "ResultsFileError",
]


class ExperimentConfigError(InvalidInputError):
    """An experiment config with a missing, unknown or out-of-range key.

    Attributes:
        source: The config file (or ``"<dict>"``).
        key: Dotted path of the offending key, e.g. ``"passive.ab_m.thin"`` or
            ``"n_values[0]"``; ``"(file)"`` when the file itself cannot be read.
        problem: What is wrong.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        super().__init__(f"{source}: key {key!r}: {problem}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.source, self.key, self.problem))


class ResultsFileError(InvalidInputError):
    """A results file that cannot be read or resumed (damaged, or missing its metadata)."""

    def __init__(self, path: object, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.path, self.problem))


class ResultsConfigMismatchError(ResultsFileError):
    """Resuming a results file that was written with a different config.

    Attributes:
        differing_keys: Dotted config keys whose values differ.
    """

    def __init__(self, path: object, differing_keys: Sequence[str]) -> None:
        self.differing_keys = tuple(differing_keys)
        keys = ", ".join(self.differing_keys) or "(the demonstration's files)"
        super().__init__(
            path,
            f"this results file was written with a different experiment config "
            f"(differs in: {keys}). Resume it with the config it was made with, or start "
            f"fresh with --no-resume (overwrites this file) or another --out path.",
        )

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.path, self.differing_keys))


class BackendError(InvalidInputError):
    """A study backend that cannot be used (unknown name, Ray not installed, no cluster).

    Attributes:
        backend: The backend asked for.
        problem: What is wrong and what to do.
    """

    def __init__(self, backend: str, problem: str) -> None:
        self.backend = backend
        self.problem = problem
        super().__init__(f"backend {backend!r}: {problem}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.backend, self.problem))
