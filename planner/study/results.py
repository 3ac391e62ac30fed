"""The results store: one CSV row per instance × attempt × method, plus a metadata sidecar.

Columns (:data:`COLUMNS`): the sampled instance (lengths in metres, yaw in radians), the
outcome — the :class:`~planner.transfer.PlanReport` fields named in
:data:`PLAN_REPORT_COLUMNS`, copied from the report, not retyped — and the study's keys
(``demonstration``, ``variant``, ``attempt``, ``counted``). Columns are only ever added at the
end; files written before ``demonstration`` and ``variant`` existed (:data:`LEGACY_COLUMNS`)
still read, with those filled in from their metadata, but are not resumed. A scoop study's
files add the scoop's own columns at the end (:data:`SCOOP_COLUMNS`); a pour study's keep
exactly the pouring columns (:data:`COLUMNS`).

All rows of an instance are written with one ``write`` followed by ``flush`` (fsync'd at most
once a second, :mod:`planner.study.store`), so an interruption loses at most the instances in
flight; a torn tail (partial line, or an
instance with missing rows) is cut off on resume. The sidecar ``<results>.meta.json`` holds the
config, its hash, the demonstrations and a log of the run sessions (backend, workers, wall
time, plans); resuming a file made with another config raises
:class:`~planner.study.errors.ResultsConfigMismatchError`.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pydantic import BeforeValidator, TypeAdapter, ValidationError

from planner.study.config import (
    InstanceKey,
    Study,
    Variant,
    config_hash,
    config_to_dict,
    flatten,
    hashed_view,
)
from planner.study.errors import ResultsConfigMismatchError, ResultsFileError
from planner.study.store import AppendOnlyStore, meta_path_for, new_session, read_sidecar
from planner.transfer import PlanReport

__all__ = [
    "COLUMNS",
    "LEGACY_COLUMNS",
    "NOT_IN_ROWS",
    "PLAN_REPORT_COLUMNS",
    "RESULTS_FORMAT",
    "SCOOP_COLUMNS",
    "SCOOP_REPORT_COLUMNS",
    "ResultRow",
    "ResultsStore",
    "columns_for",
    "meta_path_for",
    "new_session",
    "read_meta",
    "read_results",
]

RESULTS_FORMAT = "motion-transfer-experiment-results/2"
_READABLE_FORMATS = ("motion-transfer-experiment-results/1", RESULTS_FORMAT)

# PlanReport fields that are no columns, and why.
NOT_IN_ROWS: dict[str, str] = {
    "colliding_steps": "a list per plan; collision_free says whether there is any",
    "tilt_threshold_deg": "the config's, the same on every row",
    "tool": "words for people; the scoop columns give the tool's shape and sizes",
    "tool_estimated": "the study's tools are sampled, never estimated",
    "tip_enter_index": "a path step; tip_enters says whether there is one",
    "level_tolerance_deg": "the checks', the same on every row",
    "approach_poses": "how the path was shaped, not a result (the plan's document has it)",
}
# The scoop's own report fields: columns of a scoop study's files only, after the pour's.
SCOOP_REPORT_COLUMNS: tuple[str, ...] = (
    "task",
    "tip_enters",
    "tip_depth_m",
    "carried_level",
    "max_carry_tilt_deg",
)
PLAN_REPORT_COLUMNS: tuple[str, ...] = tuple(
    f.name
    for f in dataclasses.fields(PlanReport)
    if f.name not in NOT_IN_ROWS and f.name not in SCOOP_REPORT_COLUMNS
)


# ------------------------------------------------------------------------- CSV cell types


def _csv_bool(value: Any) -> Any:
    if isinstance(value, bool):
        return value
    if value in ("true", "false"):
        return value == "true"
    raise ValueError(f"must be true or false, got {value!r}")


def _csv_none(value: Any) -> Any:
    return None if value == "" else value


CsvBool = Annotated[bool, BeforeValidator(_csv_bool)]


def _csv_optional_bool(value: Any) -> Any:
    return None if value in ("", None) else _csv_bool(value)


CsvOptionalBool = Annotated[bool | None, BeforeValidator(_csv_optional_bool)]
CsvOptionalInt = Annotated[int | None, BeforeValidator(_csv_none)]


@dataclass(frozen=True)
class ResultRow:
    """One row of the results file: an instance × attempt × method (units in the names).

    The outcome fields from ``status`` to ``passive_heading`` (except ``counted``) are the
    :class:`~planner.transfer.PlanReport` fields of the same names. ``rerouted`` is ``None``
    and ``lip_angle_deg`` NaN in rows read from files that predate those columns.
    """

    group: int
    passive_category: str
    primary_category: str
    instance: int
    attempt: int
    method: str
    primary_a_m: float
    primary_b_m: float
    primary_n: float
    primary_h_m: float
    passive_a_m: float
    passive_b_m: float
    passive_n: float
    passive_h_m: float
    passive_x_m: float
    passive_y_m: float
    passive_yaw_rad: float
    status: str
    reached_goal: CsvBool
    collision_free: CsvBool
    table_collision_free: CsvBool
    pours_in: CsvBool
    pour_start_index: CsvOptionalInt
    max_tilt_outside_deg: float
    planning_time_s: float
    iterations: int
    path_steps: int
    counted: CsvBool
    message: str
    # ---- added with studies over many demonstrations and variants
    demonstration: str
    variant: str
    rerouted: CsvOptionalBool
    lip_rule: str
    lip_angle_deg: float
    lift_m: float
    candidates_tried: int
    lip_label: str
    pour_scale: float
    passive_heading: str
    # ---- scoop studies only (SCOOP_COLUMNS): the tool and the scoop checks
    task: str = "pour"
    tool_shape: str = ""
    tool_handle_m: float = 0.0
    tip_enters: CsvBool = False
    tip_depth_m: float = 0.0
    carried_level: CsvBool = False
    max_carry_tilt_deg: float = 0.0

    @property
    def key(self) -> InstanceKey:
        return InstanceKey(self.demonstration, self.variant, self.group, self.instance)

    def cells(self, columns: Sequence[str] = ()) -> list[str]:
        """The row's CSV cells of ``columns`` (default: its task's, :func:`columns_for`)."""
        out = []
        for name in columns or columns_for(self.task):
            v = getattr(self, name)
            if isinstance(v, bool):
                out.append("true" if v else "false")
            elif v is None:
                out.append("")
            elif isinstance(v, float):
                out.append(repr(v))
            else:
                out.append(str(v))
        return out

    @classmethod
    def from_cells(cls, cells: Sequence[str], header: Sequence[str] = ()) -> ResultRow:
        """Parse one CSV row (``header`` defaults to :data:`COLUMNS`).

        Raises:
            ValueError: Wrong cell count or a cell of the wrong type (names the column).
        """
        names = tuple(header) or COLUMNS
        if len(cells) != len(names):
            raise ValueError(f"{len(cells)} cells, expected {len(names)}")
        try:
            return _ROW_ADAPTER.validate_python(dict(zip(names, cells, strict=True)))
        except ValidationError as exc:
            err = exc.errors()[0]
            column = ".".join(str(p) for p in err["loc"])
            raise ValueError(f"column {column}: {err['msg']}, got {err.get('input')!r}") from None


_ROW_ADAPTER = TypeAdapter(ResultRow)
SCOOP_COLUMNS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(ResultRow))
COLUMNS: tuple[str, ...] = SCOOP_COLUMNS[: SCOOP_COLUMNS.index("passive_heading") + 1]
LEGACY_COLUMNS: tuple[str, ...] = COLUMNS[: COLUMNS.index("message") + 1]


def columns_for(task: str) -> tuple[str, ...]:
    """The columns of a study of ``task``: a pour's, or a scoop's (the pour's, then its own)."""
    return COLUMNS if task == "pour" else SCOOP_COLUMNS


def _legacy_cells(meta: Mapping[str, Any] | None) -> dict[str, str]:
    """Values of the added columns for a legacy file, from what its metadata recorded."""
    config = (meta or {}).get("config", {})
    demo = str(config.get("demonstration", "(unknown)"))
    variant = Variant("paper", bool(config.get("reroute_first_approach", False)), False)
    return {
        "demonstration": Path(demo).name,
        "variant": variant.label,
        "rerouted": "",  # not recorded then
        "lip_rule": variant.lip_rule,
        "lip_angle_deg": "nan",
        "lift_m": "0.0",
        "candidates_tried": "1",
        "lip_label": "",
        "pour_scale": "1.0",
        "passive_heading": "towards_primary",
    }


# ----------------------------------------------------------------------------- metadata


def read_meta(results_path: str | Path) -> dict[str, Any] | None:
    """The sidecar metadata of a results file, or ``None`` when it has none."""
    return read_sidecar(results_path, _READABLE_FORMATS)


# ------------------------------------------------------------------------------ reading


@dataclass(frozen=True)
class _Scan:
    rows: list[ResultRow]
    keep_bytes: int  # length of the consistent prefix of the file
    dropped_rows: int
    legacy: bool


def _instance_complete(rows: Sequence[ResultRow], n_methods: int, max_attempts: int) -> bool:
    by_attempt: dict[int, int] = {}
    for row in rows:
        by_attempt[row.attempt] = by_attempt.get(row.attempt, 0) + 1
    if any(count != n_methods for count in by_attempt.values()):
        return False
    if any(row.counted for row in rows):
        return True
    return len(by_attempt) == max_attempts


def _scan_results(
    path: Path,
    n_methods: int | None = None,
    max_attempts: int | None = None,
    meta: Mapping[str, Any] | None = None,
) -> _Scan:
    """Parse a results file; find the prefix made of whole lines and whole instances.

    Rows of one instance are contiguous (written with one call). A torn tail — a partial last
    line or a last instance missing rows — is excluded from ``rows`` and ``keep_bytes``.
    """
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    lines = data[:end].decode("utf-8").split("\n")[:-1]
    if not lines:
        if end < len(data):
            return _Scan([], 0, 0, False)  # a torn header: start over
        raise ResultsFileError(path, "empty file (no header)")
    header = tuple(next(csv.reader([lines[0]])))
    legacy = header == LEGACY_COLUMNS
    if header not in (COLUMNS, SCOOP_COLUMNS) and not legacy:
        raise ResultsFileError(
            path, "header does not match this version's columns; start fresh with --no-resume"
        )
    fill = _legacy_cells(meta) if legacy else {}
    names = (*header, *fill)
    offset = len(lines[0].encode()) + 1
    rows: list[ResultRow] = []
    block_start_offset, block_start_row = offset, 0
    seen: set[InstanceKey] = set()
    seen_rows: set[tuple[InstanceKey, int, str]] = set()
    for number, line in enumerate(lines[1:], start=2):
        try:
            row = ResultRow.from_cells([*next(csv.reader([line])), *fill.values()], names)
        except (ValueError, StopIteration) as exc:
            raise ResultsFileError(path, f"line {number}: {exc}") from None
        row_id = (row.key, row.attempt, row.method)
        if row_id in seen_rows:
            raise ResultsFileError(
                path,
                f"line {number}: duplicate row for instance {tuple(row.key)}, attempt "
                f"{row.attempt}, method {row.method}; the file is damaged",
            )
        seen_rows.add(row_id)
        if not rows or row.key != rows[-1].key:
            if row.key in seen:
                raise ResultsFileError(
                    path,
                    f"line {number}: instance {tuple(row.key)} appears twice; the file is damaged",
                )
            if rows and n_methods is not None and max_attempts is not None:
                block = rows[block_start_row:]
                if not _instance_complete(block, n_methods, max_attempts):
                    raise ResultsFileError(
                        path,
                        f"line {number}: instance {tuple(rows[-1].key)} before it is incomplete",
                    )
            seen.add(row.key)
            block_start_offset, block_start_row = offset, len(rows)
        rows.append(row)
        offset += len(line.encode()) + 1
    dropped = 0
    if (
        rows
        and n_methods is not None
        and max_attempts is not None
        and not _instance_complete(rows[block_start_row:], n_methods, max_attempts)
    ):
        dropped = len(rows) - block_start_row
        rows = rows[:block_start_row]
        offset = block_start_offset
    return _Scan(rows, offset, dropped, legacy)


def read_results(results_path: str | Path) -> list[ResultRow]:
    """Every whole row of a results file (a torn last line is ignored).

    Files written before the ``demonstration`` and ``variant`` columns existed read too; those
    columns come from their metadata.
    """
    path = Path(results_path)
    if not path.exists():
        raise ResultsFileError(path, "no such results file")
    return _scan_results(path, meta=read_meta(path)).rows


# ------------------------------------------------------------------------------ writing


def _demonstrations_meta(study: Study) -> list[dict[str, str]]:
    return [
        {"name": d.name, "folder": str(d.folder), "sha256": d.sha256} for d in study.demonstrations
    ]


class ResultsStore(AppendOnlyStore):
    """Append-only writer of whole instances, plus the metadata sidecar.

    Args:
        path: The results CSV.
        study: The study whose rows go in.
        resume: Continue an existing file made with the same config; otherwise overwrite.
        session: Extra fields of this run's session log entry (backend, workers).
    """

    def __init__(self, path: Path, study: Study, resume: bool, session: Mapping[str, Any]) -> None:
        self.path = path
        self.meta_path = meta_path_for(path)
        self.study = study
        self.hash = config_hash(study)
        self.done: set[InstanceKey] = set()
        self.dropped_rows = 0
        path.parent.mkdir(parents=True, exist_ok=True)
        if resume and path.exists():
            meta = read_meta(path)
            if meta is None:
                raise ResultsFileError(
                    path,
                    f"has no metadata file {self.meta_path.name}, so the config that made it is "
                    "unknown; start fresh with --no-resume (overwrites it) or choose another "
                    "--out path",
                )
            if meta.get("config_hash") != self.hash:
                raise ResultsConfigMismatchError(path, self._differing_keys(meta))
            names = [d["name"] for d in meta.get("demonstrations", [])]
            if names and names != [d.name for d in study.demonstrations]:
                raise ResultsConfigMismatchError(path, ["demonstration folder names"])
            scan = _scan_results(path, len(study.config.methods), study.config.max_attempts, meta)
            if scan.legacy:
                raise ResultsFileError(
                    path,
                    "was written by an older version (no demonstration and variant columns): "
                    "it still reports (motion-transfer experiment report), but to run the study "
                    "again start fresh with --no-resume or another --out path",
                )
            with path.open("r+b") as f:
                f.truncate(scan.keep_bytes)
            if scan.keep_bytes == 0:
                self._write_header()
            self.done = {row.key for row in scan.rows}
            self.dropped_rows = scan.dropped_rows
            self.meta = meta
        else:
            self._write_header()
            self.meta = {
                "format": RESULTS_FORMAT,
                "config_hash": self.hash,
                "config": config_to_dict(study.config),
                "config_hashed": hashed_view(study),
                "demonstrations": _demonstrations_meta(study),
                "variants": [v.label for v in study.variants],
                "columns": list(columns_for(study.config.task)),
                "sessions": [],
            }
        self._start(session, newline="")

    def _differing_keys(self, meta: Mapping[str, Any]) -> list[str]:
        old = dict(flatten(meta.get("config_hashed", {})))
        new = dict(flatten(hashed_view(self.study)))
        return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))

    def _write_header(self) -> None:
        with self.path.open("w", encoding="utf-8", newline="") as f:
            csv.writer(f, lineterminator="\n").writerow(columns_for(self.study.config.task))
            f.flush()
            os.fsync(f.fileno())

    def append(self, rows: Sequence[ResultRow]) -> None:
        """Write one instance's rows with a single write (see :class:`AppendOnlyStore`)."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        for row in rows:
            writer.writerow(row.cells())
        self._write_record(buffer.getvalue(), plans=len(rows))
        self.done.add(rows[0].key)
