"""The rows of a library evaluation: one JSON line per instance, written as instances finish.

A row holds the instance, what the library plan did (the recording taken, pass or the first
failed check) and what **every** recording does on its own on that instance, so the greedy
selection (:mod:`planner.library.selection`) needs no re-planning. Each line is written with
one ``write`` and flushed (fsync'd at most once a second, :mod:`planner.study.store`): an
interruption loses at most the instances in flight; a torn last line is cut off on resume.
``rows.meta.json`` beside it holds the config's digest
(:meth:`~planner.library.config.EvaluationConfig.digest`) and a log of the run sessions;
resuming with another config is refused with :class:`~planner.study.ResultsConfigMismatchError`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from planner.containers import Container
from planner.library.bounds import BoundMethod
from planner.library.config import EvaluationConfig
from planner.library.plan import LibraryBudget
from planner.library.regions import RegionGrid
from planner.library.sampling import InstanceDistribution
from planner.study.config import DemonstrationSource
from planner.study.errors import ResultsConfigMismatchError, ResultsFileError
from planner.study.store import AppendOnlyStore, meta_path_for, read_sidecar

__all__ = [
    "ROWS_FORMAT",
    "InstanceRow",
    "RecordingResult",
    "RowStore",
    "config_from_meta",
    "read_meta",
    "read_rows",
    "rows_in_order",
    "run_totals",
]

ROWS_FORMAT = "motion-transfer-library-rows/1"


@dataclass(frozen=True)
class RecordingResult:
    """One recording planned on its own for one instance.

    Attributes:
        demonstration: The recording.
        rank: Its place in the library's order for this instance (0 first).
        passed: Its plan passes every check.
        failure: :class:`~planner.library.outcomes.FailureKind` value (``"none"`` if passed).
        candidates: Candidate plans computed (0 when the planner refused).
    """

    demonstration: str
    rank: int
    passed: bool
    failure: str
    candidates: int


@dataclass(frozen=True)
class InstanceRow:
    """One instance of an evaluation (lengths in metres, yaw in radians).

    Attributes:
        region: Region index; ``index`` the instance within it.
        primary: (a, b, n, h) of the held container.
        passive: (a, b, n, h) of the receiving container.
        library_demonstration: The recording the library plan used ("" if none could plan).
        library_passed: The library plan passes every check.
        library_failure: Its first failed check (``"none"`` if it passed).
        library_tried: Recordings the library plan planned, in rank order.
        library_plans: Candidate plans the library plan computed.
        recordings: Every recording on its own, in the library's order.
        plans_computed: Candidate plans computed for this row (a library attempt that ran
            its search in full is reused as that recording's own result).
        time_s: Wall time of this row (library plan and the other recordings) [s].
    """

    region: int
    index: int
    x_m: float
    y_m: float
    yaw_rad: float
    primary: tuple[float, float, float, float]
    passive: tuple[float, float, float, float]
    library_demonstration: str
    library_passed: bool
    library_failure: str
    library_tried: tuple[str, ...]
    library_plans: int
    recordings: tuple[RecordingResult, ...]
    plans_computed: int
    time_s: float

    @property
    def key(self) -> tuple[int, int]:
        return (self.region, self.index)

    def result(self, demonstration: str) -> RecordingResult:
        return next(r for r in self.recordings if r.demonstration == demonstration)


_ROW = TypeAdapter(InstanceRow)


def read_meta(rows_path: str | Path) -> dict[str, Any] | None:
    """The sidecar of a rows file, or ``None`` when it has none."""
    return read_sidecar(rows_path, (ROWS_FORMAT,))


def _scan(path: Path) -> tuple[list[InstanceRow], int]:
    """The whole lines of a rows file and the byte length of that prefix."""
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    rows: list[InstanceRow] = []
    seen: set[tuple[int, int]] = set()
    for number, line in enumerate(data[:end].decode("utf-8").splitlines(), start=1):
        try:
            row = _ROW.validate_python(json.loads(line))
        except (json.JSONDecodeError, ValidationError) as exc:
            raise ResultsFileError(path, f"line {number}: not a row ({exc})") from None
        if row.key in seen:
            raise ResultsFileError(path, f"line {number}: instance {row.key} appears twice")
        seen.add(row.key)
        rows.append(row)
    return rows, end


def read_rows(rows_path: str | Path) -> list[InstanceRow]:
    """Every whole row of a rows file (a torn last line is ignored)."""
    path = Path(rows_path)
    if not path.exists():
        raise ResultsFileError(path, "no such rows file")
    return _scan(path)[0]


class RowStore(AppendOnlyStore):
    """Append-only writer of instance rows, plus the metadata sidecar.

    Args:
        path: The rows file (``rows.jsonl``).
        config: The evaluation whose rows go in.
        resume: Continue an existing file made with the same config; otherwise overwrite.
        session: Extra fields of this run's session log entry (backend, workers).
    """

    def __init__(
        self, path: Path, config: EvaluationConfig, resume: bool, session: dict[str, Any]
    ) -> None:
        self.path = path
        self.meta_path = meta_path_for(path)
        self.digest = config.digest()
        self.rows: list[InstanceRow] = []
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = read_meta(path) if resume and path.exists() else None
        if resume and path.exists():
            if meta is None:
                raise ResultsFileError(
                    path, "has no metadata file, so its config is unknown; use --no-resume"
                )
            if meta.get("config_digest") != self.digest:
                old, new = meta.get("config", {}), config.hashed()
                keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
                raise ResultsConfigMismatchError(path, keys)
            self.rows, keep = _scan(path)
            with path.open("r+b") as f:
                f.truncate(keep)
            self.meta = meta
        else:
            path.write_bytes(b"")
            self.meta = {
                "format": ROWS_FORMAT,
                "config_digest": self.digest,
                "config": config.hashed(),
                # Not hashed: what a report at another confidence needs to rebuild the config.
                "name": config.name,
                "confidence": config.confidence,
                "bound": config.bound.value,
                "sources": [
                    {"name": d.name, "folder": str(d.folder), "sha256": d.sha256}
                    for d in config.demonstrations
                ],
                "sessions": [],
            }
        self.done = {row.key for row in self.rows}
        self._start(session)

    def append(self, row: InstanceRow) -> None:
        """Write one row with a single write (see :class:`AppendOnlyStore`)."""
        text = json.dumps(asdict(row), separators=(",", ":")) + "\n"
        self._write_record(text, plans=row.plans_computed)
        self.rows.append(row)
        self.done.add(row.key)

    @property
    def wall_s(self) -> float:
        """Wall time of every session of the file so far [s]."""
        return float(sum(s.get("wall_s", 0.0) for s in self.meta["sessions"]))


def rows_in_order(rows: Sequence[InstanceRow]) -> list[InstanceRow]:
    """Rows sorted by (region, index): the same summary whatever the completion order."""
    return sorted(rows, key=lambda r: r.key)


def run_totals(rows_path: str | Path) -> dict[str, Any]:
    """Over every session of a rows file: wall time [s], plans, and the last session's
    backend and workers (what a report says about the run)."""
    meta = read_meta(rows_path) or {"sessions": []}
    sessions = meta["sessions"]
    last = sessions[-1] if sessions else {}
    return {
        "wall_s": float(sum(s.get("wall_s", 0.0) for s in sessions)),
        "plans": int(sum(s.get("plans", 0) for s in sessions)),
        "sessions": len(sessions),
        "backend": last.get("backend", "?"),
        "workers": last.get("workers", "?"),
        "cpu_count": last.get("cpu_count"),
    }


def config_from_meta(
    rows_path: str | Path, confidence: float | None = None, bound: str | None = None
) -> EvaluationConfig:
    """The config a rows file was made with, from its sidecar; ``confidence`` and ``bound``
    (which do not change the rows) may be replaced.

    Raises:
        ResultsFileError: No sidecar, or one without what the config needs.
    """
    path = Path(rows_path)
    meta = read_meta(path)
    if meta is None:
        raise ResultsFileError(path, "has no metadata file, so its config is unknown")
    try:
        c = meta["config"]
        g = c["grid"]
        sources = tuple(
            DemonstrationSource(s["name"], Path(s["folder"]), s["sha256"]) for s in meta["sources"]
        )
        return EvaluationConfig(
            demonstrations=sources,
            distribution=InstanceDistribution(
                Container(*c["primary"]),
                Container(*c["passive"]),
                size_spread=c["size_spread"],
                yaw_range_deg=tuple(c["yaw_range_deg"]),
            ),
            grid=RegionGrid(g[0], g[1], (g[2], g[3]), (g[4], g[5])),
            instances_per_region=c["instances_per_region"],
            seed=c["seed"],
            confidence=meta["confidence"] if confidence is None else confidence,
            bound=BoundMethod.parse(meta["bound"] if bound is None else bound),
            budget=LibraryBudget(*c["budget"]),
            method=c["method"],
            name=meta["name"],
        )
    except (KeyError, TypeError, IndexError) as exc:
        raise ResultsFileError(path, f"metadata lacks the config ({exc})") from None
