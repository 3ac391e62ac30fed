"""A library: several prepared demonstrations of one task kind, each by its unique name."""

from __future__ import annotations

import glob
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from planner.demonstration import read_demonstration
from planner.library.errors import LibraryError, MixedTaskKindsError
from planner.robot import BaxterLeftArm
from planner.tasks import TaskKind
from planner.transfer import PreparedDemonstration, TransferOptions, prepare_demonstration

__all__ = ["DemonstrationLibrary", "find_demonstration_folders"]


def _is_demonstration(folder: Path) -> bool:
    return (folder / "joint_angles.csv").is_file()


def find_demonstration_folders(patterns: Sequence[str]) -> list[Path]:
    """The demonstration folders named by ``patterns`` (folders or glob patterns such as
    ``'recordings/*'``), each once, in the order given (a glob's matches sorted by name).

    Raises:
        LibraryError: A pattern that matches no folder holding a ``joint_angles.csv``.
    """
    found: list[Path] = []
    for pattern in patterns:
        path = Path(pattern).expanduser()
        if glob.has_magic(pattern):
            matches = sorted(Path(p) for p in glob.glob(str(path)) if Path(p).is_dir())
            folders = [m.resolve() for m in matches if _is_demonstration(m)]
            if not folders:
                raise LibraryError(f"pattern {pattern!r} matches no demonstration folder")
        elif path.is_dir() and _is_demonstration(path):
            folders = [path.resolve()]
        else:
            raise LibraryError(
                f"{pattern!r} is no demonstration folder (a folder with joint_angles.csv)"
            )
        found += [f for f in folders if f not in found]
    if not found:
        raise LibraryError("a library needs at least one demonstration folder")
    return found


@dataclass(frozen=True)
class DemonstrationLibrary:
    """Prepared demonstrations of one task kind, in the order given.

    Attributes:
        demonstrations: The recordings (at least one), names (``demo.name``) unique, all of
            the same :attr:`~planner.transfer.PreparedDemonstration.kind`.

    Raises:
        LibraryError: Empty, or a name given twice.
        MixedTaskKindsError: Recordings of different task kinds.
    """

    demonstrations: tuple[PreparedDemonstration, ...]

    def __post_init__(self) -> None:
        demos = tuple(self.demonstrations)
        object.__setattr__(self, "demonstrations", demos)
        if not demos:
            raise LibraryError("a library needs at least one demonstration")
        names = [p.demo.name for p in demos]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise LibraryError(
                f"demonstration names must be unique in a library, given twice: {twice}"
            )
        kinds: dict[str, list[str]] = {}
        for p in demos:
            kinds.setdefault(TaskKind(p.kind).value, []).append(p.demo.name)
        if len(kinds) > 1:
            raise MixedTaskKindsError(kinds)

    @classmethod
    def of(cls, demonstrations: Iterable[PreparedDemonstration]) -> DemonstrationLibrary:
        return cls(tuple(demonstrations))

    @classmethod
    def read(
        cls,
        folders: Sequence[str | Path],
        options: TransferOptions | None = None,
        arm: BaxterLeftArm | None = None,
    ) -> DemonstrationLibrary:
        """Read and prepare the demonstrations of ``folders`` (names: the folder names)."""
        return cls.of(prepare_demonstration(read_demonstration(f), options, arm) for f in folders)

    @property
    def kind(self) -> TaskKind:
        return TaskKind(self.demonstrations[0].kind)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.demo.name for p in self.demonstrations)

    def __len__(self) -> int:
        return len(self.demonstrations)

    def __iter__(self) -> Iterator[PreparedDemonstration]:
        return iter(self.demonstrations)

    def get(self, name: str) -> PreparedDemonstration:
        """The recording called ``name``.

        Raises:
            LibraryError: No such recording; the message lists the library's names.
        """
        for p in self.demonstrations:
            if p.demo.name == name:
                return p
        raise LibraryError(f"no demonstration {name!r} in the library; it holds: {self.names}")

    def subset(self, names: Iterable[str]) -> DemonstrationLibrary:
        """The recordings called ``names``, in that order."""
        return DemonstrationLibrary(tuple(self.get(n) for n in names))
