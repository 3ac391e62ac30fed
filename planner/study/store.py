"""What the study's and the library's results writers share: an append-only file of whole
records, each written with one ``write`` and flushed, beside a metadata sidecar
(``<name>.meta.json``, replaced atomically) that logs every run session of the file.

A flushed record is in the operating system's hands, so an interrupted or killed run loses at
most the records in flight. The file is fsync'd at most once a second (:data:`FSYNC_EVERY_S`),
before each sidecar write and at the end: an fsync per record cost the study ~17 ms an
instance on a loaded machine, and what a crash of the machine itself can now lose is the last
second of records, which a resumed run computes again (it keeps whole records only). The
sidecar is never half written.
The writers (:class:`~planner.study.results.ResultsStore`,
:class:`~planner.library.results.RowStore`) decide what a record and the sidecar hold, and
how a file is resumed.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from planner.files import write_text_atomic
from planner.study.errors import ResultsFileError

__all__ = ["AppendOnlyStore", "meta_path_for", "new_session", "read_sidecar"]

# The sidecar is rewritten at most this often while records come in [s] (and at the end).
META_REFRESH_S = 10.0
# The file is fsync'd at most this often while records come in [s] (and before the sidecar).
FSYNC_EVERY_S = 1.0


def meta_path_for(results_path: str | Path) -> Path:
    """``results.csv`` → ``results.meta.json`` (same folder)."""
    p = Path(results_path)
    return p.with_name(p.stem + ".meta.json")


def read_sidecar(results_path: str | Path, formats: tuple[str, ...]) -> dict[str, Any] | None:
    """The sidecar of a results file, or ``None`` when it has none.

    Raises:
        ResultsFileError: Unreadable, or not of one of ``formats`` (the last is named).
    """
    path = meta_path_for(results_path)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultsFileError(path, f"unreadable metadata: {exc}") from None
    if not isinstance(data, dict) or data.get("format") not in formats:
        raise ResultsFileError(path, f"not a {formats[-1]} metadata file")
    return data


def new_session(session: Mapping[str, Any]) -> dict[str, Any]:
    """The metadata record of one run of a results file: when it started, on how many CPUs,
    ``session``'s own keys, and its counters (updated as rows are written)."""
    return {
        "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        **session,
        "cpu_count": os.cpu_count(),
        "wall_s": 0.0,
        "instances": 0,
        "plans": 0,
        "state": "running",
    }


class AppendOnlyStore:
    """Base of the results writers: records appended whole, the session logged in the sidecar.

    A subclass prepares the file (truncated to its whole records, or fresh) and its metadata,
    then calls :meth:`_start`; each record goes through :meth:`_write_record`.
    """

    path: Path
    meta_path: Path
    meta: dict[str, Any]
    session: dict[str, Any]
    file: IO[str]

    def _start(self, session: Mapping[str, Any], newline: str | None = None) -> None:
        """Log a new session in ``self.meta``, write the sidecar, open the file to append."""
        self.session = new_session(session)
        self.meta["sessions"].append(self.session)
        self.started = time.perf_counter()
        self.last_meta = 0.0
        self.file = self.path.open("a", encoding="utf-8", newline=newline)
        self.write_meta()  # sets last_sync too

    def _write_record(self, text: str, plans: int) -> None:
        """Append one instance's ``text`` with a single write, flushed (fsync'd at most once a
        second)."""
        self.file.write(text)
        self.file.flush()
        self.session["instances"] += 1
        self.session["plans"] += plans
        now = time.perf_counter()
        if now - self.last_meta > META_REFRESH_S:
            self.write_meta()  # fsyncs first
        elif now - self.last_sync >= FSYNC_EVERY_S:
            self.sync()

    def write_meta(self, state: str | None = None) -> None:
        """Rewrite the sidecar (atomically) with this session's wall time and ``state``, after
        the records it counts are fsync'd."""
        self.sync()
        self.session["wall_s"] = round(time.perf_counter() - self.started, 3)
        if state is not None:
            self.session["state"] = state
        write_text_atomic(self.meta_path, json.dumps(self.meta, indent=2) + "\n")
        self.last_meta = time.perf_counter()

    def sync(self) -> None:
        """fsync the records written so far."""
        os.fsync(self.file.fileno())
        self.last_sync = time.perf_counter()

    def close(self, state: str) -> None:
        """Close the file; the sidecar's session ends in ``state`` (``done``, ``interrupted``)."""
        self.write_meta(state)
        self.file.close()
