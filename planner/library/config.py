"""What a library evaluation runs: the recordings, regions, instances, seed and budget.

The config's hash (:meth:`EvaluationConfig.digest`) covers what decides the rows — the
recordings by content (:func:`~planner.study.config.demonstration_digest`), the regions, the
instance distribution, instances per region, seed, method, budget — and not the confidence
or the bound method, which only change how finished rows are summarised: a report at
another confidence needs no re-planning.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planner.library.bounds import BoundMethod
from planner.library.errors import LibraryError
from planner.library.plan import LibraryBudget
from planner.library.regions import RegionGrid
from planner.library.sampling import InstanceDistribution
from planner.study.config import DemonstrationSource, demonstration_digest
from planner.transfer import Method

__all__ = ["DEFAULT_CONFIDENCE", "EvaluationConfig", "sources_of"]

DEFAULT_CONFIDENCE = 0.95


def sources_of(folders: list[Path]) -> tuple[DemonstrationSource, ...]:
    """The recordings of ``folders`` by name and content (names must be unique)."""
    names = [f.name for f in folders]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise LibraryError(f"two demonstration folders share a name, rename one: {twice}")
    return tuple(DemonstrationSource(f.name, f.resolve(), demonstration_digest(f)) for f in folders)


@dataclass(frozen=True)
class EvaluationConfig:
    """A library evaluation.

    Attributes:
        demonstrations: The library's recordings (folder name, folder, content digest).
        distribution: How instances are drawn (:class:`InstanceDistribution`).
        grid: The regions.
        instances_per_region: Instances drawn in each region.
        seed: Root seed of the draws.
        confidence: Of the lower bounds, in (0, 1).
        bound: Clopper–Pearson (default) or Hoeffding.
        budget: Of each library plan.
        method: Transfer method (C-frames by default).
        name: Title of the report.
    """

    demonstrations: tuple[DemonstrationSource, ...]
    distribution: InstanceDistribution
    grid: RegionGrid = field(default_factory=RegionGrid)
    instances_per_region: int = 8
    seed: int = 0
    confidence: float = DEFAULT_CONFIDENCE
    bound: BoundMethod = BoundMethod.CLOPPER_PEARSON
    budget: LibraryBudget = field(default_factory=LibraryBudget)
    method: Method = Method.CFRAME
    name: str = "library"

    def __post_init__(self) -> None:
        if not self.demonstrations:
            raise LibraryError("a library evaluation needs at least one demonstration")
        n = self.instances_per_region
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 10_000:
            raise LibraryError(f"instances per region must be in [1, 10000], got {n!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise LibraryError(f"seed must be a whole number ≥ 0, got {self.seed!r}")
        if not 0.0 < self.confidence < 1.0:
            raise LibraryError(f"confidence must be in (0, 1), got {self.confidence!r}")
        object.__setattr__(self, "bound", BoundMethod.parse(self.bound))
        object.__setattr__(self, "method", Method.parse(self.method))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.demonstrations)

    @property
    def keys(self) -> list[tuple[int, int]]:
        """Every unit (region, instance), instance-major so a partial run covers every region."""
        return [(r, i) for i in range(self.instances_per_region) for r in range(len(self.grid))]

    def hashed(self) -> dict[str, Any]:
        """What decides the rows (module docstring), as JSON-ready data."""
        d, g, b = self.distribution, self.grid, self.budget

        def container(c: Any) -> list[float]:
            return [c.a, c.b, c.n, c.h, c.wall_m]

        return {
            "demonstrations": {s.name: s.sha256 for s in self.demonstrations},
            "primary": container(d.primary),
            "passive": container(d.passive),
            "size_spread": d.size_spread,
            "yaw_range_deg": list(d.yaw_range_deg),
            "grid": [g.nx, g.ny, *g.x_range, *g.y_range],
            "instances_per_region": self.instances_per_region,
            "seed": self.seed,
            "budget": [b.max_recordings, b.max_plans],
            "method": self.method.value,
        }

    def digest(self) -> str:
        text = json.dumps(self.hashed(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()
