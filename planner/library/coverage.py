"""Where a library works: per region, instances, passes, the estimate and its lower bound, the
recordings that cover it, the dominant failure; and where to record the next demonstration.

A :class:`Coverage` is also a :class:`~planner.library.ranking.SuccessPrior`: planning from
the library with it ranks first the recording that passed most often in the instance's
region (``coverage.json`` read back with :func:`read_coverage`).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.files import write_text_atomic
from planner.library.bounds import BoundMethod, lower_bound
from planner.library.errors import LibraryError
from planner.library.regions import Region, RegionGrid
from planner.library.results import InstanceRow

__all__ = [
    "COVERAGE_FORMAT",
    "Coverage",
    "NextDemonstration",
    "RecordingCover",
    "RegionCoverage",
    "coverage_from_rows",
    "coverage_to_dict",
    "read_coverage",
    "write_coverage",
]

COVERAGE_FORMAT = "motion-transfer-library-coverage/1"


@dataclass(frozen=True)
class RecordingCover:
    """A recording in a region.

    Attributes:
        demonstration: The recording.
        passed: Instances of the region it passes on its own.
        used: Instances where the library plan used it and passed.
    """

    demonstration: str
    passed: int
    used: int


@dataclass(frozen=True)
class RegionCoverage:
    """One region's figures.

    Attributes:
        region: The region.
        instances: Instances planned there.
        passed: Library plans that passed every check.
        p_hat: ``passed / instances`` (NaN without instances).
        p_lower: One-sided lower confidence bound (:func:`~planner.library.bounds.lower_bound`).
        confidence: Of ``p_lower``.
        bound: Method of ``p_lower``.
        recordings: Every recording with what it does here, most passes first.
        failures: First failed check (:class:`~planner.library.outcomes.FailureKind` value)
            → library plans failing it.
    """

    region: Region
    instances: int
    passed: int
    p_hat: float
    p_lower: float
    confidence: float
    bound: BoundMethod
    recordings: tuple[RecordingCover, ...]
    failures: Mapping[str, int]

    @property
    def covering(self) -> tuple[RecordingCover, ...]:
        """Recordings that pass at least one instance here."""
        return tuple(r for r in self.recordings if r.passed > 0)

    @property
    def best_recording(self) -> str | None:
        return self.covering[0].demonstration if self.covering else None

    @property
    def dominant_failure(self) -> str | None:
        """The most common first failed check of the library plans here (None if none)."""
        if not self.failures:
            return None
        return max(self.failures.items(), key=lambda kv: (kv[1], kv[0]))[0]


@dataclass(frozen=True)
class NextDemonstration:
    """Where recording one more demonstration is expected to help most.

    Attributes:
        region: The region with the lowest lower bound (then lowest estimate, most failures).
        x_m, y_m: Suggested bowl position: the centroid of the region's failed instances
            (the centre when none failed) [m].
        yaw_rad: Mean yaw of those instances (0 when none failed) [rad].
        why: For people.
    """

    region: Region
    x_m: float
    y_m: float
    yaw_rad: float
    why: str


@dataclass(frozen=True)
class Coverage:
    """Every region of a library evaluation and the suggestion for the next demonstration."""

    grid: RegionGrid
    demonstrations: tuple[str, ...]
    regions: tuple[RegionCoverage, ...]
    next_demonstration: NextDemonstration
    confidence: float
    bound: BoundMethod

    def success(self, demonstration: str, x: float, y: float) -> float | None:
        """Fraction of the region's instances that ``demonstration`` passes on its own
        (:class:`~planner.library.ranking.SuccessPrior`); ``None`` if unmeasured."""
        region = self.grid.region_of(x, y)
        if region is None:
            return None
        rc = self.regions[region.index]
        cover = next((r for r in rc.recordings if r.demonstration == demonstration), None)
        if cover is None or rc.instances == 0:
            return None
        return cover.passed / rc.instances

    @property
    def mean_p_lower(self) -> float:
        return sum(r.p_lower for r in self.regions) / len(self.regions)

    @property
    def min_p_lower(self) -> float:
        return min(r.p_lower for r in self.regions)

    def certified(self, target: float) -> int:
        """Regions whose lower bound reaches ``target``."""
        return sum(r.p_lower >= target for r in self.regions)


def _region_coverage(
    region: Region,
    rows: Sequence[InstanceRow],
    names: Sequence[str],
    confidence: float,
    bound: BoundMethod,
) -> RegionCoverage:
    n = len(rows)
    k = sum(r.library_passed for r in rows)
    alone = Counter(res.demonstration for r in rows for res in r.recordings if res.passed)
    used = Counter(r.library_demonstration for r in rows if r.library_passed)
    recordings = sorted(
        (RecordingCover(name, alone[name], used[name]) for name in names),
        key=lambda c: (-c.passed, -c.used, names.index(c.demonstration)),
    )
    failures = Counter(r.library_failure for r in rows if not r.library_passed)
    return RegionCoverage(
        region=region,
        instances=n,
        passed=k,
        p_hat=k / n if n else math.nan,
        p_lower=lower_bound(k, n, confidence, bound),
        confidence=confidence,
        bound=bound,
        recordings=tuple(recordings),
        failures=dict(failures),
    )


def _next_demonstration(
    regions: Sequence[RegionCoverage], rows_by_region: Mapping[int, Sequence[InstanceRow]]
) -> NextDemonstration:
    def key(rc: RegionCoverage) -> tuple[float, float, int, int]:
        p_hat = -1.0 if math.isnan(rc.p_hat) else rc.p_hat
        return (rc.p_lower, p_hat, -(rc.instances - rc.passed), rc.region.index)

    worst = min(regions, key=key)
    failed = [r for r in rows_by_region.get(worst.region.index, ()) if not r.library_passed]
    if failed:
        x = sum(r.x_m for r in failed) / len(failed)
        y = sum(r.y_m for r in failed) / len(failed)
        yaw = math.atan2(
            sum(math.sin(r.yaw_rad) for r in failed), sum(math.cos(r.yaw_rad) for r in failed)
        )
        where = f"the centroid of its {len(failed)} failed instance(s)"
    else:
        (x, y), yaw = worst.region.centre, 0.0
        where = "its centre (no instance failed there)"
    stated = (
        f"{worst.passed} of {worst.instances} passed, p_lower {worst.p_lower:.2f} "
        f"({worst.bound.value}, {worst.confidence:.0%} confidence)"
    )
    if worst.dominant_failure is not None:
        stated += (
            f"; the most common failure there is '{worst.dominant_failure}' "
            f"({worst.failures[worst.dominant_failure]} instance(s))"
        )
    covering = worst.covering
    stated += (
        "; no recording of the library passes any instance there"
        if not covering
        else "; recordings that pass there: "
        + ", ".join(f"{c.demonstration} ({c.passed}/{worst.instances})" for c in covering)
    )
    if failed:
        advice = (
            f"A demonstration recorded with the bowl at {where} starts where the library "
            "fails most."
        )
    else:
        advice = (
            f"No instance failed there: the bound is low for want of instances, so more "
            f"instances (or a recording with the bowl at {where}) raise it most."
        )
    why = (
        f"region {worst.region.label} has the lowest certified success of the workspace: "
        f"{stated}. {advice}"
    )
    return NextDemonstration(worst.region, x, y, yaw, why)


def coverage_from_rows(
    rows: Iterable[InstanceRow],
    grid: RegionGrid,
    demonstrations: Sequence[str],
    confidence: float,
    bound: BoundMethod | str = BoundMethod.CLOPPER_PEARSON,
) -> Coverage:
    """The coverage of the library made of ``demonstrations`` from evaluation rows."""
    bound = BoundMethod.parse(bound)
    by_region: dict[int, list[InstanceRow]] = {}
    for row in rows:
        by_region.setdefault(row.region, []).append(row)
    regions = tuple(
        _region_coverage(region, by_region.get(region.index, []), demonstrations, confidence, bound)
        for region in grid.regions
    )
    nxt = _next_demonstration(regions, by_region)
    return Coverage(grid, tuple(demonstrations), regions, nxt, confidence, bound)


def _number(v: float) -> float | None:
    return None if math.isnan(v) else round(v, 6)


def coverage_to_dict(coverage: Coverage, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``coverage.json``'s content (per region: ``x_range``, ``y_range``, ``instances``,
    ``passed``, ``p_hat``, ``p_lower``, ``confidence``, ``demonstrations``; top level:
    ``next_demonstration`` with the region and a bowl pose ``{x, y, yaw}``)."""
    nxt = coverage.next_demonstration
    return {
        "format": COVERAGE_FORMAT,
        **(extra or {}),
        "grid": {
            "nx": coverage.grid.nx,
            "ny": coverage.grid.ny,
            "x_range": list(coverage.grid.x_range),
            "y_range": list(coverage.grid.y_range),
        },
        "bound": coverage.bound.value,
        "confidence": coverage.confidence,
        "library": list(coverage.demonstrations),
        "regions": [
            {
                "index": rc.region.index,
                "label": rc.region.label,
                "x_range": [round(v, 6) for v in rc.region.x_range],
                "y_range": [round(v, 6) for v in rc.region.y_range],
                "instances": rc.instances,
                "passed": rc.passed,
                "p_hat": _number(rc.p_hat),
                "p_lower": round(rc.p_lower, 6),
                "confidence": rc.confidence,
                "bound": rc.bound.value,
                "demonstrations": [
                    {"name": c.demonstration, "passed": c.passed, "used": c.used}
                    for c in rc.covering
                ],
                "recordings": [
                    {"name": c.demonstration, "passed": c.passed, "used": c.used}
                    for c in rc.recordings
                ],
                "best_demonstration": rc.best_recording,
                "dominant_failure": rc.dominant_failure,
                "failures": dict(rc.failures),
            }
            for rc in coverage.regions
        ],
        "next_demonstration": {
            "region": {
                "index": nxt.region.index,
                "label": nxt.region.label,
                "x_range": [round(v, 6) for v in nxt.region.x_range],
                "y_range": [round(v, 6) for v in nxt.region.y_range],
            },
            "bowl_pose": {
                "x": round(nxt.x_m, 4),
                "y": round(nxt.y_m, 4),
                "yaw": round(nxt.yaw_rad, 4),
            },
            "why": nxt.why,
        },
    }


def write_coverage(path: Path, coverage: Coverage, extra: Mapping[str, Any] | None = None) -> None:
    write_text_atomic(path, json.dumps(coverage_to_dict(coverage, extra), indent=1) + "\n")


def read_coverage(path: str | Path) -> Coverage:
    """A ``coverage.json`` read back (e.g. as the ranking's prior for library plans).

    Raises:
        LibraryError: Unreadable, or not a coverage file.
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
        if doc.get("format") != COVERAGE_FORMAT:
            raise ValueError(f"not a {COVERAGE_FORMAT} file")
        g = doc["grid"]
        grid = RegionGrid(g["nx"], g["ny"], tuple(g["x_range"]), tuple(g["y_range"]))
        bound = BoundMethod.parse(doc["bound"])
        regions = []
        for rc, region in zip(doc["regions"], grid.regions, strict=True):
            regions.append(
                RegionCoverage(
                    region=region,
                    instances=int(rc["instances"]),
                    passed=int(rc["passed"]),
                    p_hat=math.nan if rc["p_hat"] is None else float(rc["p_hat"]),
                    p_lower=float(rc["p_lower"]),
                    confidence=float(rc["confidence"]),
                    bound=bound,
                    recordings=tuple(
                        RecordingCover(c["name"], int(c["passed"]), int(c["used"]))
                        for c in rc["recordings"]
                    ),
                    failures={str(k): int(v) for k, v in rc["failures"].items()},
                )
            )
        n = doc["next_demonstration"]
        nxt = NextDemonstration(
            grid.region(int(n["region"]["index"])),
            float(n["bowl_pose"]["x"]),
            float(n["bowl_pose"]["y"]),
            float(n["bowl_pose"]["yaw"]),
            str(n["why"]),
        )
        return Coverage(
            grid, tuple(doc["library"]), tuple(regions), nxt, float(doc["confidence"]), bound
        )
    except OSError as exc:
        raise LibraryError(f"{p}: cannot read: {exc.strerror}") from None
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise LibraryError(f"{p}: not a library coverage file ({exc})") from None
