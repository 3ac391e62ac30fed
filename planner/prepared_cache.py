"""Prepared demonstrations cached by content, so a second look at a recording is free.

:func:`planner.transfer.prepare_demonstration` costs 30–90 ms of work on a real recording,
and in a fresh process ~1 s more: the compiled kernels' target is initialised (numba loads
scipy.linalg for it), the cavity outline and the collision meshes are built. The command line
runs one process per command, so an in-process cache alone would never hit; this one keeps
the result on disk, keyed by what the preparation reads:

- the recording, the passive's pose and the task (their pickled bytes, so the same recording
  under another folder or name hits, and an edited file misses),
- the declared task kind and the options,
- the code: the size and modification time of every file of ``planner/`` and of the installed
  entry files of the libraries results depend on (:data:`_LIBRARIES`: numpy, pinocchio, numba,
  FCL, toppra, scipy, trimesh), and Python's version (a changed planner or library never reads
  an old result).

Entries live under ``$MOTION_TRANSFER_CACHE_DIR`` if set (empty: no disk cache), else
``$XDG_CACHE_HOME/motion-transfer/prepared`` (``~/.cache/…``), as pickles in a folder made
0700: only the user's own cache is read (a folder another user owns, or that group or others
may write, is not read at all: a pickle can run code). Anything wrong with an entry (torn,
foreign, another type) is a miss, never an error: the server's uploads go through here too.
The newest :data:`DISK_ENTRIES` are kept. A small in-process LRU (:data:`MEMORY_ENTRIES`)
sits in front, for services and loops that prepare the same recording again.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import pickle
import sys
from collections import OrderedDict
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:  # planner.transfer loads the kernels: only on a miss
    from collections.abc import Callable

    from planner.demonstration import Demonstration
    from planner.robot import BaxterLeftArm
    from planner.tasks import TaskKind
    from planner.transfer import PreparedDemonstration, TransferOptions

__all__ = [
    "DISK_ENTRIES",
    "MEMORY_ENTRIES",
    "cache_dir",
    "cache_key",
    "derived_cached",
    "prepare_cached",
    "value_cached",
]

DISK_ENTRIES = 64
MEMORY_ENTRIES = 16
_FORMAT = b"prepared-v1"
_PLANNER_DIR = Path(__file__).resolve().parent
_memory: OrderedDict[str, PreparedDemonstration] = OrderedDict()
_T = TypeVar("_T")
_code: bytes | None = None
# The libraries whose code the cached values depend on: the kinematics, the compiled kernels,
# the collision checks, the playback timing, the containers' meshes and fits.
_LIBRARIES = ("numpy", "pinocchio", "numba", "fcl", "toppra", "scipy", "trimesh")
_last_key: tuple[tuple[object, ...], str] | None = None


def cache_dir() -> Path | None:
    """The disk cache's folder, or ``None`` when ``MOTION_TRANSFER_CACHE_DIR`` is empty."""
    configured = os.environ.get("MOTION_TRANSFER_CACHE_DIR")
    if configured is not None:
        return Path(configured).expanduser() if configured.strip() else None
    base = os.environ.get("XDG_CACHE_HOME")
    if not base:
        try:
            base = str(Path.home() / ".cache")
        except (RuntimeError, KeyError):  # no home (a service user): no disk cache
            return None
    return Path(base) / "motion-transfer" / "prepared"


def _installed(package: str) -> str:
    """Where ``package`` is installed and its entry file's size and mtime, found without
    importing it (pinocchio's import alone costs ~0.1 s, and a second look needs none): a
    reinstall or an upgrade rewrites the file."""
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    origin = None if spec is None else spec.origin
    if origin is None:
        return f"{package}: not found"
    try:
        st = os.stat(origin)
    except OSError:
        return f"{package}: {origin}"
    return f"{package}: {origin}|{st.st_size}|{st.st_mtime_ns}"


def _code_fingerprint() -> bytes:
    """Size and mtime of every file of ``planner/`` and of the installed packages the results
    depend on (:data:`_LIBRARIES`), and Python's version."""
    global _code
    if _code is None:
        h = hashlib.sha256(_FORMAT)
        h.update("|".join((sys.version, *map(_installed, _LIBRARIES))).encode())
        for path in sorted(_PLANNER_DIR.rglob("*")):
            if path.suffix in (".py", ".json", ".urdf", ".csv") and "__pycache__" not in path.parts:
                st = path.stat()
                h.update(f"{path.relative_to(_PLANNER_DIR)}|{st.st_size}|{st.st_mtime_ns}".encode())
        _code = h.digest()
    return _code


def cache_key(
    demo: Demonstration,
    options: TransferOptions | None = None,
    task: TaskKind | str | None = None,
) -> str:
    """Hex digest naming the preparation of ``demo`` with ``options`` and ``task``.

    The last key is remembered with the objects it was made of (the same objects, compared by
    identity: a recording's arrays are read-only), so a command that looks up the preparation
    and its derived values hashes the recording once."""
    global _last_key
    if options is not None and options == type(options)():
        options = None  # the defaults spelled out (the command line's): the same preparation
    content = (demo.recording, demo.T_world_passive, demo.task, options, task)
    if _last_key is not None:
        seen, key = _last_key
        if all(a is b for a, b in zip(seen, content, strict=True)):
            return key
    h = hashlib.sha256(_code_fingerprint())
    h.update(pickle.dumps(content, protocol=pickle.HIGHEST_PROTOCOL))
    key = h.hexdigest()
    _last_key = (content, key)
    return key


def _private(directory: Path) -> bool:
    """Whether ``directory`` is this user's and only this user may write it (or is absent)."""
    try:
        st = directory.stat()
    except FileNotFoundError:
        return True
    except OSError:
        return False
    getuid = getattr(os, "getuid", None)  # POSIX only
    return (getuid is None or st.st_uid == getuid()) and not st.st_mode & 0o022


def _read(path: Path, kind: type[_T]) -> _T | None:
    try:
        with path.open("rb") as f:
            value = pickle.load(f)
    except FileNotFoundError:
        return None
    except Exception:  # a truncated or stale entry is a miss, and is replaced
        return None
    if not isinstance(value, kind):
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # recently used: kept longest
    return value


def _folder(directory: Path | bool | None) -> Path | None:
    """The disk cache's folder to use: ``directory`` as :func:`prepare_cached` takes it, and
    only if it is this user's own."""
    folder = cache_dir() if directory is True else directory or None
    return folder if folder is not None and _private(folder) else None


def _write(directory: Path, path: Path, prepared: object) -> None:
    import tempfile  # only when an entry is written: a second look writes none

    try:
        directory.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".entry.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(prepared, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        entries = sorted(directory.glob("*.pickle"), key=lambda p: p.stat().st_mtime_ns)
        for old in entries[:-DISK_ENTRIES]:
            old.unlink(missing_ok=True)
    except OSError:  # a read-only or full cache only costs the next look its preparation
        with contextlib.suppress(NameError, OSError):
            os.unlink(tmp)


def prepare_cached(
    demo: Demonstration,
    options: TransferOptions | None = None,
    task: TaskKind | str | None = None,
    *,
    directory: Path | bool | None = True,
    arm: BaxterLeftArm | None = None,
    memory: bool = True,
) -> PreparedDemonstration:
    """:func:`planner.transfer.prepare_demonstration` of ``demo``, from the cache when the same
    content was prepared before (by any process, with the default arm).

    The result holds ``demo`` itself (its name and folder), whichever recording of the same
    content filled the cache. Errors of the preparation are raised as it raises them and are
    not cached.

    Args:
        directory: The disk cache's folder; ``True`` for :func:`cache_dir`, ``None`` or
            ``False`` for the in-process cache only.
        arm: The arm to prepare with on a miss (default :func:`~planner.robot.load_left_arm`);
            the key does not name it, so it must be an arm of the one model.
        memory: Keep the result in the in-process LRU too (a service that keeps prepared
            demonstrations itself says ``False``).
    """
    from planner.transfer import PreparedDemonstration

    key = cache_key(demo, options, task)
    prepared = _memory.get(key)
    folder = _folder(directory)
    path = folder / f"{key}.pickle" if folder is not None else None
    if prepared is None and path is not None:
        prepared = _read(path, PreparedDemonstration)
    if prepared is None:
        from planner.transfer import prepare_demonstration

        prepared = prepare_demonstration(demo, options, arm, task=task)
        if folder is not None and path is not None:
            _write(folder, path, prepared)
    if memory:
        _memory[key] = prepared
        _memory.move_to_end(key)
        while len(_memory) > MEMORY_ENTRIES:
            _memory.popitem(last=False)
    return replace(prepared, demo=demo)


def derived_cached(
    name: str,
    kind: type[_T],
    compute: Callable[[], _T],
    demo: Demonstration,
    options: TransferOptions | None = None,
    task: TaskKind | str | None = None,
    *,
    directory: Path | bool | None = True,
) -> _T:
    """A value computed from the preparation of ``demo`` (e.g. its quality grade, ``name``),
    from the disk cache when the same content, options and planner code made it before, else
    ``compute()`` (then stored). The entry is keyed like :func:`prepare_cached`'s, plus
    ``name``, and is read only as a ``kind``; ``compute`` must depend on nothing else."""
    folder = _folder(directory)
    if folder is None:
        return compute()
    key = hashlib.sha256(f"{cache_key(demo, options, task)}|{name}".encode()).hexdigest()
    return _cached(folder, key, kind, compute)


def value_cached(
    name: str,
    kind: type[_T],
    compute: Callable[[], _T],
    content: object,
    *,
    directory: Path | bool | None = True,
) -> _T:
    """A value computed from ``content`` alone (picklable, e.g. a joint path and a speed) by
    the planner's code, from the disk cache when the same ``name``, content and code made it
    before, else ``compute()`` (then stored); read only as a ``kind``."""
    folder = _folder(directory)
    if folder is None:
        return compute()
    h = hashlib.sha256(_code_fingerprint())
    h.update(name.encode())
    h.update(pickle.dumps(content, protocol=pickle.HIGHEST_PROTOCOL))
    return _cached(folder, h.hexdigest(), kind, compute)


def _cached(folder: Path, key: str, kind: type[_T], compute: Callable[[], _T]) -> _T:
    path = folder / f"{key}.pickle"
    value = _read(path, kind)
    if value is None:
        value = compute()
        _write(folder, path, value)
    return value
