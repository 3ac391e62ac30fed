"""Writing files so that a crash or an interruption never leaves a half-written one."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

__all__ = ["write_text_atomic"]


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8, LF) so readers see either the old file or the complete new one.

    The text goes to a temporary file in the same folder, is flushed to disk, then renamed
    over ``path``.
    """
    import tempfile  # ~5 ms of imports a command that writes nothing never needs

    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
