"""The paper's kinematic-simulation study (REFERENCE §2) as a resumable, parallel runner.

Protocol. Containers fall in categories by size: *thin* when both half-widths a, b are below
a threshold (else *fat*), *short* when the height h is below a threshold (else *tall*), with
separate thresholds for the primary and the passive. The 4 passive × 4 primary categories
give 16 groups. Each group has ``len(n_values) × instances_per_n`` instances; instance ``i``
uses the exponent ``n_values[i % len(n_values)]``, so any prefix of a run covers every n.
Its a, b, h are drawn uniformly and independently inside the category's ranges, the passive
is placed uniformly on the table area with a uniform yaw. Every configured method plans
every instance. When any method fails kinematically (does not reach every guiding pose
within the joint limits) the instance is *resampled* — same group, index and n, a new
draw — up to ``max_attempts`` times. The rows of every attempt are kept (``attempt``
column); only the attempt where all methods reached the goal has ``counted = true``. An
instance whose attempts are all exhausted has no counted row.

Reproducibility. The random generator of instance ``i`` of group ``g`` at attempt ``k`` is
``np.random.SeedSequence([seed, g, i, k])``, where ``g`` is the canonical group number
``4 · passive_index + primary_index`` in :data:`CATEGORIES` order. Results therefore do not
depend on the worker count, the order of completion, on resuming, or on which subset of
groups a config selects.

Results file. CSV, one row per instance × attempt × method (:data:`COLUMNS`), lengths in
metres, yaw in radians. All rows of an instance are written with one ``write`` followed by
``flush`` and ``fsync``, so an interruption loses at most the instances in flight; a torn
tail (partial line, or an instance with missing rows) is cut off on resume. The sidecar
``<results>.meta.json`` holds the config, its hash and a log of the run sessions (workers,
wall time, plans); resuming a file made with another config raises
:class:`ResultsConfigMismatchError`.

Config file. JSON, see ``assets/experiments/paper.json``; :func:`load_config` checks every
key and names the bad one.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import hashlib
import io
import json
import math
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from planner.checks import CheckOptions
from planner.containers import MAX_EXPONENT, MAX_SIZE_M, MIN_EXPONENT, MIN_SIZE_M, Container
from planner.demonstration import read_demonstration
from planner.errors import ContainerError, InvalidInputError, PlannerError
from planner.files import write_text_atomic
from planner.motion import MotionOptions
from planner.robot import load_left_arm
from planner.segmentation import SegmentationOptions
from planner.transfer import (
    MAX_PASSIVE_DISTANCE_M,
    Method,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
    prepare_demonstration,
)

__all__ = [
    "CATEGORIES",
    "CATEGORY_TITLES",
    "COLUMNS",
    "PAPER_N_VALUES",
    "ContainerSampling",
    "ExperimentConfig",
    "ExperimentConfigError",
    "Interval",
    "ResultRow",
    "ResultsConfigMismatchError",
    "ResultsFileError",
    "RunSummary",
    "SampledInstance",
    "TableArea",
    "add_cli",
    "config_from_dict",
    "config_hash",
    "config_to_dict",
    "load_config",
    "main",
    "meta_path_for",
    "read_meta",
    "read_results",
    "run_experiment",
    "sample_instance",
]

REPO_ROOT = Path(__file__).resolve().parents[1]

# Paper order of the categories (rows and columns of Tables I and II).
CATEGORIES: tuple[str, ...] = ("fat_tall", "fat_short", "thin_tall", "thin_short")
CATEGORY_TITLES: dict[str, str] = {
    "fat_tall": "Fat Tall",
    "fat_short": "Fat Short",
    "thin_tall": "Thin Tall",
    "thin_short": "Thin Short",
}
PAPER_N_VALUES: tuple[float, ...] = (0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 4.0, 5.0, 7.0, 8.0)
N_PAIRINGS = ("same", "independent")
RESULTS_FORMAT = "motion-transfer-experiment-results/1"
WALL_THICKNESS_M = 0.003  # of every sampled container (Container's default)
_META_REFRESH_S = 10.0


def _group_number(passive_category: str, primary_category: str) -> int:
    return 4 * CATEGORIES.index(passive_category) + CATEGORIES.index(primary_category)


# ---------------------------------------------------------------------------------- errors


class ExperimentConfigError(InvalidInputError):
    """An experiment config with a missing, unknown or out-of-range key.

    Attributes:
        source: The config file (or ``"<dict>"``).
        key: Dotted path of the offending key, e.g. ``"passive.ab_m.thin"``.
        problem: What is wrong.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        super().__init__(f"{source}: key {key!r}: {problem}")


class ResultsFileError(InvalidInputError):
    """A results file that cannot be resumed (damaged, or missing its metadata)."""

    def __init__(self, path: object, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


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


# ---------------------------------------------------------------------------------- config


@dataclass(frozen=True)
class Interval:
    """Uniform sampling range ``[low, high)``."""

    low: float
    high: float

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class ContainerSampling:
    """Category thresholds and sampling ranges of one role (primary or passive) [m].

    Thin means both a and b below ``thin_below_m``; short means h below ``short_below_m``.
    Thin ranges lie below the threshold, fat ranges at or above it (checked on load), so a
    sampled container always belongs to the category it was drawn for.
    """

    thin_below_m: float
    short_below_m: float
    thin_ab_m: Interval
    fat_ab_m: Interval
    short_h_m: Interval
    tall_h_m: Interval

    def category(self, a: float, b: float, h: float) -> str:
        width = "thin" if a < self.thin_below_m and b < self.thin_below_m else "fat"
        height = "short" if h < self.short_below_m else "tall"
        return f"{width}_{height}"

    def sample(self, category: str, n: float, rng: np.random.Generator) -> Container:
        """Draw a, b (independently) and h of ``category`` for exponent ``n``."""
        width, height = category.split("_")
        ab = self.thin_ab_m if width == "thin" else self.fat_ab_m
        hr = self.short_h_m if height == "short" else self.tall_h_m
        a, b, h = ab.sample(rng), ab.sample(rng), hr.sample(rng)
        # uniform(low, high) may round up to high; keep thin / short strictly below.
        if width == "thin":
            a, b = (min(v, math.nextafter(self.thin_below_m, 0.0)) for v in (a, b))
        if height == "short":
            h = min(h, math.nextafter(self.short_below_m, 0.0))
        return Container(a, b, n, h, wall_m=WALL_THICKNESS_M)


@dataclass(frozen=True)
class TableArea:
    """Where the passive's base may stand: x, y [m] and yaw [deg], each uniform."""

    x_m: Interval
    y_m: Interval
    yaw_deg: Interval


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything that decides the study's results (see the module docstring).

    Attributes:
        name: Short name of the study.
        demonstration: The demonstration folder, as written in the config.
        demonstration_dir: That folder resolved to an absolute path.
        seed: Root seed of every instance's generator.
        methods: Transfer methods run on every instance (``"cframe"``, ``"baseline"``).
        tilt_threshold_deg: Pouring starts at this tilt from vertical [deg].
        n_values: Super-ellipse exponents; each gets ``instances_per_n`` instances per group.
        instances_per_n: Instances per n value and group.
        n_pairing: ``"same"``: primary and passive share the instance's n; ``"independent"``:
            the primary takes the instance's n and the passive's n is drawn from n_values.
        max_attempts: Draws per instance before it is given up as a kinematic failure.
        roi_factor: Keep only the guiding poses within this factor of the tool's closest
            approach to the passive (the lab's region of interest); ``None`` keeps all,
            including the demonstration's start and its return.
        reroute_first_approach: Let the planner re-route the approach to the first guiding
            pose through another arm configuration when the screws cannot be followed
            (:mod:`planner.motion`). Off by default: the paper's planner had no such step,
            and with it every kinematic failure costs ~0.15 s more.
        primary: Thresholds and ranges of the held container.
        passive: Thresholds and ranges of the receiving container.
        table: The passive's placement area.
        passive_categories: Rows of the study (default all four, paper order).
        primary_categories: Columns of the study (default all four, paper order).
        description: Free text.
        source: The config file it was read from (not part of the hash).
    """

    name: str
    demonstration: str
    demonstration_dir: Path
    seed: int
    methods: tuple[str, ...]
    tilt_threshold_deg: float
    n_values: tuple[float, ...]
    instances_per_n: int
    n_pairing: str
    max_attempts: int
    primary: ContainerSampling
    passive: ContainerSampling
    table: TableArea
    passive_categories: tuple[str, ...] = CATEGORIES
    primary_categories: tuple[str, ...] = CATEGORIES
    roi_factor: float | None = None
    reroute_first_approach: bool = False
    description: str = ""
    source: Path | None = dataclasses.field(default=None, compare=False)

    @property
    def instances_per_group(self) -> int:
        return len(self.n_values) * self.instances_per_n

    @property
    def groups(self) -> tuple[tuple[int, str, str], ...]:
        """(group number, passive category, primary category) of every selected group."""
        return tuple(
            (_group_number(p, r), p, r)
            for p in self.passive_categories
            for r in self.primary_categories
        )

    @property
    def instance_count(self) -> int:
        return len(self.groups) * self.instances_per_group

    def instance_keys(self) -> list[tuple[int, int]]:
        """(group, instance) of every instance, index-major so a partial run covers every
        group evenly."""
        return [(g, i) for i in range(self.instances_per_group) for g, _, _ in self.groups]

    def n_of(self, instance: int) -> float:
        return self.n_values[instance % len(self.n_values)]

    def with_changes(self, **changes: Any) -> ExperimentConfig:
        """A copy with fields replaced, validated again."""
        data = config_to_dict(dataclasses.replace(self, **changes))
        base = self.source.parent if self.source else None
        return config_from_dict(data, source=str(self.source or "<dict>"), base_dir=base)


_TOP_KEYS = {
    "name": True,
    "demonstration": True,
    "seed": True,
    "methods": True,
    "tilt_threshold_deg": True,
    "n_values": True,
    "instances_per_n": True,
    "n_pairing": True,
    "max_attempts": True,
    "primary": True,
    "passive": True,
    "table": True,
    "passive_categories": False,
    "primary_categories": False,
    "description": False,
    "roi_factor": False,
    "reroute_first_approach": False,
}


class _Reader:
    """Typed access to a JSON object that reports errors with the dotted key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, key: str, problem: str) -> ExperimentConfigError:
        return ExperimentConfigError(self.source, key, problem)

    def obj(self, value: Any, key: str, keys: Mapping[str, bool]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.error(key, f"must be a JSON object, got {type(value).__name__}")
        prefix = f"{key}." if key else ""
        unknown = sorted(set(value) - set(keys))
        if unknown:
            raise self.error(
                prefix + unknown[0], f"unknown key; allowed here: {', '.join(sorted(keys))}"
            )
        missing = [k for k, required in keys.items() if required and k not in value]
        if missing:
            raise self.error(prefix + missing[0], "missing")
        return value

    def number(
        self,
        value: Any,
        key: str,
        low: float | None = None,
        high: float | None = None,
        strict_low: bool = False,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"must be a number, got {value!r}")
        x = float(value)
        if not math.isfinite(x):
            raise self.error(key, f"must be finite, got {value!r}")
        if low is not None and (x <= low if strict_low else x < low):
            raise self.error(key, f"must be {'>' if strict_low else '≥'} {low}, got {x}")
        if high is not None and x > high:
            raise self.error(key, f"must be ≤ {high}, got {x}")
        return x

    def integer(self, value: Any, key: str, low: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {value!r}")
        if value < low:
            raise self.error(key, f"must be ≥ {low}, got {value}")
        return int(value)

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r}")
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"must be a non-empty string, got {value!r}")
        return value

    def interval(
        self, value: Any, key: str, low: float | None = None, high: float | None = None
    ) -> Interval:
        if not isinstance(value, list | tuple) or len(value) != 2:
            raise self.error(key, f"must be a [low, high] pair, got {value!r}")
        lo = self.number(value[0], f"{key}[0]", low, high)
        hi = self.number(value[1], f"{key}[1]", low, high)
        if not lo < hi:
            raise self.error(key, f"low must be below high, got [{lo}, {hi}]")
        return Interval(lo, hi)

    def choices(self, value: Any, key: str, allowed: Sequence[str]) -> tuple[str, ...]:
        if not isinstance(value, list | tuple) or not value:
            raise self.error(key, f"must be a non-empty list, got {value!r}")
        for item in value:
            if item not in allowed:
                raise self.error(key, f"unknown value {item!r}; choose from {', '.join(allowed)}")
        if len(set(value)) != len(value):
            raise self.error(key, f"has duplicates: {list(value)}")
        return tuple(value)


def _container_sampling(r: _Reader, value: Any, key: str) -> ContainerSampling:
    obj = r.obj(
        value, key, {"thin_below_m": True, "short_below_m": True, "ab_m": True, "h_m": True}
    )
    thin_below = r.number(obj["thin_below_m"], f"{key}.thin_below_m", 0.0, strict_low=True)
    short_below = r.number(obj["short_below_m"], f"{key}.short_below_m", 0.0, strict_low=True)
    ab = r.obj(obj["ab_m"], f"{key}.ab_m", {"thin": True, "fat": True})
    hh = r.obj(obj["h_m"], f"{key}.h_m", {"short": True, "tall": True})
    lo_ab = 2.0 * WALL_THICKNESS_M  # the wall must fit twice across the half-width
    thin = r.interval(ab["thin"], f"{key}.ab_m.thin", max(lo_ab, MIN_SIZE_M), MAX_SIZE_M)
    fat = r.interval(ab["fat"], f"{key}.ab_m.fat", max(lo_ab, MIN_SIZE_M), MAX_SIZE_M)
    short = r.interval(hh["short"], f"{key}.h_m.short", MIN_SIZE_M, MAX_SIZE_M)
    tall = r.interval(hh["tall"], f"{key}.h_m.tall", MIN_SIZE_M, MAX_SIZE_M)
    if thin.high > thin_below:
        raise r.error(f"{key}.ab_m.thin", f"must lie below thin_below_m = {thin_below} m")
    if fat.low < thin_below:
        raise r.error(f"{key}.ab_m.fat", f"must start at or above thin_below_m = {thin_below} m")
    if short.high > short_below:
        raise r.error(f"{key}.h_m.short", f"must lie below short_below_m = {short_below} m")
    if tall.low < short_below:
        raise r.error(f"{key}.h_m.tall", f"must start at or above short_below_m = {short_below} m")
    return ContainerSampling(thin_below, short_below, thin, fat, short, tall)


def _resolve_demonstration(r: _Reader, value: str, base_dir: Path | None) -> Path:
    path = Path(value).expanduser()
    candidates = (
        [path]
        if path.is_absolute()
        else [*([base_dir / path] if base_dir is not None else []), REPO_ROOT / path]
    )
    for candidate in candidates:
        if candidate.is_dir():
            return candidate.resolve()
    tried = ", ".join(str(c) for c in candidates)
    raise r.error("demonstration", f"no demonstration folder {value!r} (looked in: {tried})")


def config_from_dict(
    obj: Any, source: str = "<dict>", base_dir: str | Path | None = None
) -> ExperimentConfig:
    """Validate a decoded JSON config.

    Args:
        obj: The decoded JSON object.
        source: Name used in error messages.
        base_dir: Folder a relative ``demonstration`` path is tried against first (then the
            repository root).

    Raises:
        ExperimentConfigError: Naming the first bad key.
    """
    r = _Reader(source)
    top = r.obj(obj, "", _TOP_KEYS)
    demo_text = r.string(top["demonstration"], "demonstration")
    demo_dir = _resolve_demonstration(r, demo_text, Path(base_dir) if base_dir else None)
    n_raw = top["n_values"]
    if not isinstance(n_raw, list) or not n_raw:
        raise r.error("n_values", f"must be a non-empty list of numbers, got {n_raw!r}")

    n_values = tuple(
        r.number(v, f"n_values[{k}]", MIN_EXPONENT, MAX_EXPONENT) for k, v in enumerate(n_raw)
    )
    if len(set(n_values)) != len(n_values):
        raise r.error("n_values", f"has duplicates: {list(n_values)}")
    n_pairing = top["n_pairing"]
    if n_pairing not in N_PAIRINGS:
        raise r.error(
            "n_pairing", f"unknown value {n_pairing!r}; choose from {', '.join(N_PAIRINGS)}"
        )
    seed = r.integer(top["seed"], "seed", 0)
    table_obj = r.obj(top["table"], "table", {"x_m": True, "y_m": True, "yaw_deg": True})
    table = TableArea(
        x_m=r.interval(table_obj["x_m"], "table.x_m"),
        y_m=r.interval(table_obj["y_m"], "table.y_m"),
        yaw_deg=r.interval(table_obj["yaw_deg"], "table.yaw_deg", -360.0, 360.0),
    )
    reach = max(
        math.hypot(x, y)
        for x in (table.x_m.low, table.x_m.high)
        for y in (table.y_m.low, table.y_m.high)
    )
    if reach > MAX_PASSIVE_DISTANCE_M:
        raise r.error(
            "table", f"reaches {reach:.3f} m from the base, beyond {MAX_PASSIVE_DISTANCE_M} m"
        )
    config = ExperimentConfig(
        name=r.string(top["name"], "name"),
        demonstration=demo_text,
        demonstration_dir=demo_dir,
        seed=seed,
        methods=r.choices(top["methods"], "methods", [m.value for m in Method]),
        tilt_threshold_deg=r.number(
            top["tilt_threshold_deg"], "tilt_threshold_deg", 0.0, 180.0, strict_low=True
        ),
        n_values=n_values,
        instances_per_n=r.integer(top["instances_per_n"], "instances_per_n", 1),
        n_pairing=n_pairing,
        max_attempts=r.integer(top["max_attempts"], "max_attempts", 1),
        primary=_container_sampling(r, top["primary"], "primary"),
        passive=_container_sampling(r, top["passive"], "passive"),
        table=table,
        passive_categories=r.choices(
            top.get("passive_categories", list(CATEGORIES)), "passive_categories", CATEGORIES
        ),
        primary_categories=r.choices(
            top.get("primary_categories", list(CATEGORIES)), "primary_categories", CATEGORIES
        ),
        roi_factor=None
        if top.get("roi_factor") is None
        else r.number(top["roi_factor"], "roi_factor", 1.0),
        reroute_first_approach=r.boolean(
            top.get("reroute_first_approach", False), "reroute_first_approach"
        ),
        description=str(top.get("description", "")),
        source=Path(source) if source != "<dict>" else None,
    )
    # Fail at load time, not in a worker, if a range extreme is no valid container.
    for role in ("primary", "passive"):
        s: ContainerSampling = getattr(config, role)
        for n in config.n_values:
            for a in (s.thin_ab_m.low, s.fat_ab_m.high):
                for h in (s.short_h_m.low, s.tall_h_m.high):
                    try:
                        Container(a, a, n, h, wall_m=WALL_THICKNESS_M)
                    except ContainerError as exc:
                        raise r.error(role, f"range gives an invalid container: {exc}") from None
    return config


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment config JSON file.

    Raises:
        ExperimentConfigError: Unreadable file, bad JSON, or a bad key (named).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ExperimentConfigError(str(p), "(file)", f"cannot read: {exc.strerror}") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ExperimentConfigError(
            str(p), "(file)", f"invalid JSON at line {exc.lineno}: {exc.msg}"
        ) from None
    return config_from_dict(obj, source=str(p), base_dir=p.resolve().parent)


def _interval_list(v: Interval) -> list[float]:
    return [v.low, v.high]


def _sampling_dict(s: ContainerSampling) -> dict[str, Any]:
    return {
        "thin_below_m": s.thin_below_m,
        "short_below_m": s.short_below_m,
        "ab_m": {"thin": _interval_list(s.thin_ab_m), "fat": _interval_list(s.fat_ab_m)},
        "h_m": {"short": _interval_list(s.short_h_m), "tall": _interval_list(s.tall_h_m)},
    }


def config_to_dict(config: ExperimentConfig) -> dict[str, Any]:
    """The config as JSON-ready data (the file layout of :func:`load_config`)."""
    return {
        "name": config.name,
        "description": config.description,
        "demonstration": config.demonstration,
        "seed": config.seed,
        "methods": list(config.methods),
        "tilt_threshold_deg": config.tilt_threshold_deg,
        "n_values": list(config.n_values),
        "instances_per_n": config.instances_per_n,
        "n_pairing": config.n_pairing,
        "max_attempts": config.max_attempts,
        "roi_factor": config.roi_factor,
        "reroute_first_approach": config.reroute_first_approach,
        "primary": _sampling_dict(config.primary),
        "passive": _sampling_dict(config.passive),
        "table": {
            "x_m": _interval_list(config.table.x_m),
            "y_m": _interval_list(config.table.y_m),
            "yaw_deg": _interval_list(config.table.yaw_deg),
        },
        "passive_categories": list(config.passive_categories),
        "primary_categories": list(config.primary_categories),
    }


def _demonstration_digest(folder: Path) -> str:
    """SHA-256 over the demonstration's content, so the hash follows content, not location.

    The recordings count byte for byte; ``task.json`` counts by its parsed content without
    its free-text ``description``.
    """
    digest = hashlib.sha256()
    for name in ("joint_angles.csv", "object_poses.csv", "task.json"):
        path = folder / name
        digest.update(name.encode())
        data = path.read_bytes() if path.exists() else b"<missing>"
        if name == "task.json" and path.exists():
            with contextlib.suppress(ValueError):
                task = json.loads(data)
                if isinstance(task, dict):
                    task.pop("description", None)
                data = json.dumps(task, sort_keys=True, separators=(",", ":")).encode()
        digest.update(data)
    return digest.hexdigest()


def _hashed_view(config: ExperimentConfig) -> dict[str, Any]:
    """What decides the results: the config minus free text, the demo by its content."""
    data = config_to_dict(config)
    del data["description"], data["name"], data["demonstration"]
    data["demonstration_sha256"] = _demonstration_digest(config.demonstration_dir)
    return data


def config_hash(config: ExperimentConfig) -> str:
    """SHA-256 of the canonical JSON of everything that decides the results."""
    text = json.dumps(_hashed_view(config), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, Mapping):
        out: dict[str, Any] = {}
        for k, v in data.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: data}


# --------------------------------------------------------------------------------- sampling


@dataclass(frozen=True)
class SampledInstance:
    """One draw of the study.

    Attributes:
        group: Canonical group number (0–15).
        passive_category: e.g. ``"fat_tall"``.
        primary_category: e.g. ``"thin_short"``.
        instance: Index within the group.
        attempt: 0 for the first draw, k for the k-th resample.
        primary: Held container.
        passive: Receiving container.
        x_m: Passive base x [m].
        y_m: Passive base y [m].
        yaw_rad: Passive yaw about world z [rad].
    """

    group: int
    passive_category: str
    primary_category: str
    instance: int
    attempt: int
    primary: Container
    passive: Container
    x_m: float
    y_m: float
    yaw_rad: float


def _categories_of(group: int) -> tuple[str, str]:
    return CATEGORIES[group // 4], CATEGORIES[group % 4]


def sample_instance(
    config: ExperimentConfig, group: int, instance: int, attempt: int = 0
) -> SampledInstance:
    """The draw of ``(group, instance, attempt)``; a pure function of the config's seed."""
    if not 0 <= group < 16:
        raise InvalidInputError(f"group must be in 0..15, got {group}")
    if not 0 <= instance < config.instances_per_group:
        raise InvalidInputError(
            f"instance must be in 0..{config.instances_per_group - 1}, got {instance}"
        )
    passive_cat, primary_cat = _categories_of(group)
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, group, instance, attempt]))
    n = config.n_of(instance)
    primary = config.primary.sample(primary_cat, n, rng)
    n_passive = n
    if config.n_pairing == "independent":
        n_passive = float(config.n_values[int(rng.integers(len(config.n_values)))])
    passive = config.passive.sample(passive_cat, n_passive, rng)
    x = config.table.x_m.sample(rng)
    y = config.table.y_m.sample(rng)
    yaw = math.radians(config.table.yaw_deg.sample(rng))
    return SampledInstance(
        group, passive_cat, primary_cat, instance, attempt, primary, passive, x, y, yaw
    )


# ---------------------------------------------------------------------------------- results


@dataclass(frozen=True)
class ResultRow:
    """One row of the results file: an instance × attempt × method (units in the names)."""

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
    reached_goal: bool
    collision_free: bool
    table_collision_free: bool
    pours_in: bool
    pour_start_index: int | None
    max_tilt_outside_deg: float
    planning_time_s: float
    iterations: int
    path_steps: int
    counted: bool
    message: str

    @property
    def key(self) -> tuple[int, int]:
        return (self.group, self.instance)

    def cells(self) -> list[str]:
        out = []
        for f in _FIELDS:
            v = getattr(self, f.name)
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
    def from_cells(cls, cells: Sequence[str]) -> ResultRow:
        if len(cells) != len(_FIELDS):
            raise ValueError(f"{len(cells)} cells, expected {len(_FIELDS)}")
        values: dict[str, Any] = {}
        for f, text in zip(_FIELDS, cells, strict=True):
            kind = _FIELD_KINDS[f.name]
            if kind is bool:
                if text not in ("true", "false"):
                    raise ValueError(f"{f.name} must be true or false, got {text!r}")
                values[f.name] = text == "true"
            elif kind is int:
                values[f.name] = int(text)
            elif kind is float:
                values[f.name] = float(text)
            elif kind == "optional_int":
                values[f.name] = int(text) if text else None
            else:
                values[f.name] = text
        return cls(**values)


_FIELDS = dataclasses.fields(ResultRow)
_FIELD_KINDS: dict[str, Any] = {
    f.name: {"int | None": "optional_int", "bool": bool, "int": int, "float": float}.get(
        str(f.type), str
    )
    for f in _FIELDS
}
COLUMNS: tuple[str, ...] = tuple(f.name for f in _FIELDS)


def meta_path_for(results_path: str | Path) -> Path:
    """``results.csv`` → ``results.meta.json`` (same folder)."""
    p = Path(results_path)
    return p.with_name(p.stem + ".meta.json")


def read_meta(results_path: str | Path) -> dict[str, Any] | None:
    """The sidecar metadata of a results file, or ``None`` when it has none."""
    path = meta_path_for(results_path)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultsFileError(path, f"unreadable metadata: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != RESULTS_FORMAT:
        raise ResultsFileError(path, f"not a {RESULTS_FORMAT} metadata file")
    return data


@dataclass(frozen=True)
class _Scan:
    rows: list[ResultRow]
    keep_bytes: int  # length of the consistent prefix of the file
    dropped_rows: int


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
    path: Path, n_methods: int | None = None, max_attempts: int | None = None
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
            return _Scan([], 0, 0)  # a torn header: start over
        raise ResultsFileError(path, "empty file (no header)")
    header = next(csv.reader([lines[0]]))
    if tuple(header) != COLUMNS:
        raise ResultsFileError(
            path, "header does not match this version's columns; start fresh with --no-resume"
        )
    offset = len(lines[0].encode()) + 1
    rows: list[ResultRow] = []
    block_start_offset, block_start_row = offset, 0
    seen: set[tuple[int, int]] = set()
    seen_rows: set[tuple[int, int, int, str]] = set()
    for number, line in enumerate(lines[1:], start=2):
        try:
            row = ResultRow.from_cells(next(csv.reader([line])))
        except (ValueError, StopIteration) as exc:
            raise ResultsFileError(path, f"line {number}: {exc}") from None
        row_id = (*row.key, row.attempt, row.method)
        if row_id in seen_rows:
            raise ResultsFileError(
                path,
                f"line {number}: duplicate row for instance {row.key}, attempt "
                f"{row.attempt}, method {row.method}; the file is damaged",
            )
        seen_rows.add(row_id)
        if not rows or row.key != rows[-1].key:
            if row.key in seen:
                raise ResultsFileError(
                    path, f"line {number}: instance {row.key} appears twice; the file is damaged"
                )
            if rows and n_methods is not None and max_attempts is not None:
                block = rows[block_start_row:]
                if not _instance_complete(block, n_methods, max_attempts):
                    raise ResultsFileError(
                        path, f"line {number}: instance {rows[-1].key} before it is incomplete"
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
    return _Scan(rows, offset, dropped)


def read_results(results_path: str | Path) -> list[ResultRow]:
    """Every whole row of a results file (a torn last line is ignored)."""
    path = Path(results_path)
    if not path.exists():
        raise ResultsFileError(path, "no such results file")
    return _scan_results(path).rows


class _ResultsStore:
    """Append-only writer of whole instances, plus the metadata sidecar."""

    def __init__(self, path: Path, config: ExperimentConfig, resume: bool, workers: int) -> None:
        self.path = path
        self.meta_path = meta_path_for(path)
        self.config = config
        self.hash = config_hash(config)
        self.done: set[tuple[int, int]] = set()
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
            scan = _scan_results(path, len(config.methods), config.max_attempts)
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
                "config": config_to_dict(config),
                "config_hashed": _hashed_view(config),
                "columns": list(COLUMNS),
                "sessions": [],
            }
        self.session: dict[str, Any] = {
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "workers": workers,
            "cpu_count": os.cpu_count(),
            "wall_s": 0.0,
            "instances": 0,
            "plans": 0,
            "state": "running",
        }
        self.meta["sessions"].append(self.session)
        self.started = time.perf_counter()
        self.last_meta = 0.0
        self.write_meta()
        self.file = path.open("a", encoding="utf-8", newline="")

    def _differing_keys(self, meta: Mapping[str, Any]) -> list[str]:
        old = _flatten(meta.get("config_hashed", {}))
        new = _flatten(_hashed_view(self.config))
        return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))

    def _write_header(self) -> None:
        with self.path.open("w", encoding="utf-8", newline="") as f:
            csv.writer(f, lineterminator="\n").writerow(COLUMNS)
            f.flush()
            os.fsync(f.fileno())

    def append(self, rows: Sequence[ResultRow]) -> None:
        """Write one instance's rows with a single write, flushed and fsync'd."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        for row in rows:
            writer.writerow(row.cells())
        self.file.write(buffer.getvalue())
        self.file.flush()
        os.fsync(self.file.fileno())
        self.done.add(rows[0].key)
        self.session["instances"] += 1
        self.session["plans"] += len(rows)
        if time.perf_counter() - self.last_meta > _META_REFRESH_S:
            self.write_meta()

    def write_meta(self, state: str | None = None) -> None:
        self.session["wall_s"] = round(time.perf_counter() - self.started, 3)
        if state is not None:
            self.session["state"] = state
        write_text_atomic(self.meta_path, json.dumps(self.meta, indent=2) + "\n")
        self.last_meta = time.perf_counter()

    def close(self, state: str) -> None:
        self.file.close()
        self.write_meta(state)


# ----------------------------------------------------------------------------------- worker


@dataclass
class _WorkerState:
    config: ExperimentConfig
    prepared: PreparedDemonstration
    options: TransferOptions
    arm: Any


_WORKER: _WorkerState | None = None


def _init_worker(config: ExperimentConfig, ignore_sigint: bool = True) -> None:
    """Pool initializer: the demonstration is prepared once per process."""
    global _WORKER
    if ignore_sigint:
        # Ctrl-C reaches the whole process group; only the parent handles it.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    motion = MotionOptions() if config.reroute_first_approach else MotionOptions(reroute_attempts=0)
    options = TransferOptions(
        segmentation=SegmentationOptions(roi_factor=config.roi_factor),
        motion=motion,
        checks=CheckOptions(tilt_threshold_deg=config.tilt_threshold_deg),
    )
    arm = load_left_arm()
    demo = read_demonstration(config.demonstration_dir)
    _WORKER = _WorkerState(config, prepare_demonstration(demo, options, arm), options, arm)


def _plan_rows(state: _WorkerState, s: SampledInstance) -> list[ResultRow]:
    rows = []
    for method in state.config.methods:
        started = time.perf_counter()
        try:
            task = TaskInstance.on_table(s.primary, s.passive, s.x_m, s.y_m, s.yaw_rad)
            report = plan_transfer(state.prepared, task, method, state.options, state.arm).report
            outcome: dict[str, Any] = {
                "status": report.status,
                "reached_goal": report.reached_goal,
                "collision_free": report.collision_free,
                "table_collision_free": report.table_collision_free,
                "pours_in": report.pours_in,
                "pour_start_index": report.pour_start_index,
                "max_tilt_outside_deg": float(report.max_tilt_outside_deg),
                "planning_time_s": float(report.planning_time_s),
                "iterations": int(report.iterations),
                "path_steps": int(report.path_steps),
                "message": report.message,
            }
        except PlannerError as exc:
            # A draw the planner refuses (e.g. an undefined C-frame) is a kinematic failure.
            outcome = {
                "status": "error",
                "reached_goal": False,
                "collision_free": False,
                "table_collision_free": False,
                "pours_in": False,
                "pour_start_index": None,
                "max_tilt_outside_deg": float("nan"),
                "planning_time_s": time.perf_counter() - started,
                "iterations": 0,
                "path_steps": 0,
                "message": f"{type(exc).__name__}: {exc}",
            }
        outcome["message"] = " ".join(str(outcome["message"]).split())  # one line per row
        rows.append(
            ResultRow(
                group=s.group,
                passive_category=s.passive_category,
                primary_category=s.primary_category,
                instance=s.instance,
                attempt=s.attempt,
                method=method,
                primary_a_m=s.primary.a,
                primary_b_m=s.primary.b,
                primary_n=s.primary.n,
                primary_h_m=s.primary.h,
                passive_a_m=s.passive.a,
                passive_b_m=s.passive.b,
                passive_n=s.passive.n,
                passive_h_m=s.passive.h,
                passive_x_m=s.x_m,
                passive_y_m=s.y_m,
                passive_yaw_rad=s.yaw_rad,
                counted=False,
                **outcome,
            )
        )
    return rows


def _run_instance(key: tuple[int, int]) -> list[ResultRow]:
    """All attempts of one instance: resample until every method reaches the goal."""
    state = _WORKER
    if state is None:
        raise RuntimeError("worker not initialised (call _init_worker first)")
    group, instance = key
    rows: list[ResultRow] = []
    attempt = 0
    try:
        for attempt in range(state.config.max_attempts):
            attempt_rows = _plan_rows(
                state, sample_instance(state.config, group, instance, attempt)
            )
            if all(row.reached_goal for row in attempt_rows):
                rows += [dataclasses.replace(row, counted=True) for row in attempt_rows]
                break
            rows += attempt_rows
    except Exception as exc:
        # A non-planner exception is a bug: name the draw so it can be reproduced.
        raise RuntimeError(
            f"group {group}, instance {instance}, attempt {attempt} "
            f"(seed {state.config.seed}) crashed:\n{traceback.format_exc()}"
        ) from exc
    return rows


# ----------------------------------------------------------------------------------- runner


@dataclass(frozen=True)
class RunSummary:
    """What one call of :func:`run_experiment` did.

    Attributes:
        results_path: The results CSV.
        total_instances: Instances in the config.
        already_done: Instances found complete in the file before this run.
        written: Instances this run wrote.
        plans: Rows this run wrote (one per plan).
        wall_s: Wall time of this run [s].
        workers: Processes used.
        interrupted: Stopped by Ctrl-C / SIGTERM before finishing.
        dropped_rows: Rows of a torn last instance removed on resume.
    """

    results_path: Path
    total_instances: int
    already_done: int
    written: int
    plans: int
    wall_s: float
    workers: int
    interrupted: bool
    dropped_rows: int

    @property
    def complete(self) -> bool:
        return self.already_done + self.written == self.total_instances

    @property
    def plans_per_s(self) -> float:
        return self.plans / self.wall_s if self.wall_s > 0 else float("nan")


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Treat ``kill`` (SIGTERM) like Ctrl-C so the pool is stopped and the file kept."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _chunksize(remaining: int, workers: int) -> int:
    # Small chunks keep the ETA smooth and lose little on an interrupt.
    return max(1, min(8, remaining // (workers * 16)))


def _results_iter(
    todo: Sequence[tuple[int, int]], config: ExperimentConfig, workers: int
) -> tuple[Iterable[list[ResultRow]], Any]:
    if workers == 1:
        _init_worker(config, ignore_sigint=False)
        return (_run_instance(key) for key in todo), None
    # spawn: workers do not inherit the parent's threads (tqdm's monitor) or locks. Children
    # are born ignoring SIGINT (an ignored signal stays ignored across exec), so a Ctrl-C
    # while they import is handled by the parent alone.
    context = mp.get_context("spawn")
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if in_main else None
    try:
        pool = context.Pool(workers, initializer=_init_worker, initargs=(config,))
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
    return pool.imap_unordered(_run_instance, todo, _chunksize(len(todo), workers)), pool


def run_experiment(
    config: ExperimentConfig,
    results_path: str | Path,
    workers: int | None = None,
    resume: bool = True,
    progress: bool = True,
    stop_after: int | None = None,
) -> RunSummary:
    """Run (or continue) the study, writing rows to ``results_path`` as instances finish.

    Args:
        config: The study.
        results_path: CSV to write; its metadata goes to :func:`meta_path_for`.
        workers: Processes (default ``os.cpu_count()``); 1 runs in this process. Workers
            are *spawned*, so a script calling this needs the ``if __name__ == "__main__":``
            guard.
        resume: Continue an existing file made with the same config (skipping complete
            instances); ``False`` overwrites it.
        progress: Show a tqdm bar with ETA on stderr.
        stop_after: Stop after this many new instances (smoke runs and tests).

    Returns:
        What was done; ``interrupted`` is true after Ctrl-C / SIGTERM (the file is kept and a
        later call resumes it).

    Raises:
        ResultsConfigMismatchError: ``resume`` and the file was made with another config.
        ResultsFileError: ``resume`` and the file is damaged or lacks metadata.
    """
    path = Path(results_path)
    if workers is not None and workers < 1:
        raise InvalidInputError(f"workers must be ≥ 1, got {workers}")
    if stop_after is not None and stop_after < 0:
        raise InvalidInputError(f"stop_after must be ≥ 0, got {stop_after}")
    all_keys = config.instance_keys()
    started = time.perf_counter()
    n_workers = workers or os.cpu_count() or 1
    store = _ResultsStore(path, config, resume, n_workers)
    already = len(store.done)
    todo = [key for key in all_keys if key not in store.done]
    if stop_after is not None:
        todo = todo[:stop_after]
    n_workers = max(1, min(n_workers, len(todo)))
    store.session["workers"] = n_workers
    interrupted = False
    pool = None
    state = "finished"
    try:
        with _sigterm_as_interrupt():
            try:
                if todo:
                    results, pool = _results_iter(todo, config, n_workers)
                    bar = tqdm(
                        total=len(all_keys),
                        initial=already,
                        unit="inst",
                        desc=config.name,
                        file=sys.stderr,
                        disable=not progress,
                        dynamic_ncols=True,
                        smoothing=0.05,
                    )
                    with bar:
                        for rows in results:
                            store.append(rows)
                            bar.update(1)
                            elapsed = time.perf_counter() - started
                            bar.set_postfix(plans_per_s=f"{store.session['plans'] / elapsed:.1f}")
                    if pool is not None:
                        pool.close()
            except KeyboardInterrupt:
                interrupted = True
                state = "interrupted"
            except BaseException:
                state = "crashed"
                raise
            finally:
                if pool is not None:
                    if state != "finished":
                        pool.terminate()
                    pool.join()
    finally:
        store.close(state)
    summary = RunSummary(
        results_path=path,
        total_instances=len(all_keys),
        already_done=already,
        written=int(store.session["instances"]),
        plans=int(store.session["plans"]),
        wall_s=time.perf_counter() - started,
        workers=n_workers,
        interrupted=interrupted,
        dropped_rows=store.dropped_rows,
    )
    if interrupted:
        where = f" {config.source}" if config.source else " CONFIG"
        print(
            f"\nInterrupted: {already + summary.written} of {len(all_keys)} instances are saved "
            f"in {path}. Resume with:\n  motion-transfer experiment run{where} --out {path}",
            file=sys.stderr,
        )
    return summary


# -------------------------------------------------------------------------------------- CLI


def _cmd_run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    summary = run_experiment(
        config,
        args.out,
        workers=args.workers,
        resume=not args.no_resume,
        progress=not args.quiet,
        stop_after=args.stop_after,
    )
    print(
        f"{summary.written} instances ({summary.plans} plans) in {summary.wall_s:.1f} s "
        f"with {summary.workers} workers, {summary.plans_per_s:.1f} plans/s; "
        f"{summary.already_done + summary.written}/{summary.total_instances} done → "
        f"{summary.results_path}"
    )
    return 130 if summary.interrupted else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from planner.study_report import write_report

    config = load_config(args.config) if args.config else None
    report_path = write_report(args.results, args.out, config)
    print(f"report written to {report_path}")
    return 0


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``experiment run`` and ``experiment report`` on an argparse subparsers object.

    Each leaf parser sets ``func`` (``args.func(args) -> int`` is the exit code).
    """
    parser = subparsers.add_parser(
        "experiment", help="run the paper's kinematic-simulation study and report it"
    )
    sub = parser.add_subparsers(dest="experiment_command", required=True)
    run = sub.add_parser("run", help="run or resume a study from a config file")
    run.add_argument("config", help="experiment config JSON (e.g. assets/experiments/paper.json)")
    run.add_argument("--out", required=True, help="results CSV (metadata beside it)")
    run.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    run.add_argument(
        "--no-resume", action="store_true", help="overwrite the results file instead of resuming"
    )
    run.add_argument("--stop-after", type=int, default=None, help="stop after N new instances")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)
    report = sub.add_parser("report", help="write REPORT.md and figures from a results file")
    report.add_argument("results", help="results CSV written by 'experiment run'")
    report.add_argument("--out", required=True, help="output folder")
    report.add_argument(
        "--config", default=None, help="config to describe (default: the one in the metadata)"
    )
    report.set_defaults(func=_cmd_report)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m planner.experiment {run,report} ...``; returns the exit code."""
    parser = argparse.ArgumentParser(prog="python -m planner.experiment")
    add_cli(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["experiment", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.func(args))
    except PlannerError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
