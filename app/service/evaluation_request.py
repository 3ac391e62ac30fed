"""What a library evaluation on the server asks for (:class:`EvaluationRequest`), its bounds,
and the planner's evaluation config it becomes (:func:`evaluation_config`; the jobs are in
:mod:`app.service.evaluations`)."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.errors import NotFound
from app.service.catalogue import Catalogue
from planner.containers import Container
from planner.demonstration import container_to_json
from planner.errors import InvalidInputError
from planner.library import LibraryBudget, RegionGrid
from planner.library.bounds import BoundMethod
from planner.library.config import DEFAULT_CONFIDENCE, EvaluationConfig
from planner.library.sampling import (
    DEFAULT_SIZE_SPREAD,
    DEFAULT_YAW_RANGE_DEG,
    InstanceDistribution,
)
from planner.study.config import DemonstrationSource
from planner.transfer import Method

__all__ = [
    "MAX_INSTANCES_PER_REGION",
    "MAX_LIBRARY",
    "MAX_REGION_SIDE",
    "EvaluationRequest",
    "evaluation_config",
    "stored_source",
]

MAX_REGION_SIDE = 8  # regions along x and along y, at most
MAX_INSTANCES_PER_REGION = 16
MAX_LIBRARY = 8  # recordings of one evaluation, at most


@dataclass(frozen=True)
class EvaluationRequest:
    """What an evaluation runs (the instance distribution of
    :class:`~planner.library.sampling.InstanceDistribution`).

    Attributes:
        demonstration_ids: The library (1–:data:`MAX_LIBRARY` stored demonstrations of one
            task kind).
        primary: Nominal held container.
        passive: Nominal receiving container.
        regions: (nx, ny) regions over the passive's workspace, each side
            1–:data:`MAX_REGION_SIDE`.
        instances_per_region: 1–:data:`MAX_INSTANCES_PER_REGION`.
        seed: Root seed of the draws (≥ 0).
        confidence: Of the lower bounds, in (0, 1).
        bound: ``"clopper-pearson"`` or ``"hoeffding"``.
        budget: Of each library plan (``None``: the default).
        method: ``"cframe"`` or ``"baseline"``.
        size_spread: Relative spread of a, b, h of both containers, in [0, 0.5].
        yaw_range_deg: Passive yaw range [deg].
    """

    demonstration_ids: tuple[int, ...]
    primary: Container
    passive: Container
    regions: tuple[int, int] = (4, 4)
    instances_per_region: int = 2
    seed: int = 0
    confidence: float = DEFAULT_CONFIDENCE
    bound: str = BoundMethod.CLOPPER_PEARSON.value
    budget: LibraryBudget | None = None
    method: str = Method.CFRAME.value
    size_spread: float = DEFAULT_SIZE_SPREAD
    yaw_range_deg: tuple[float, float] = DEFAULT_YAW_RANGE_DEG

    def to_json(self) -> dict[str, Any]:
        """The request as JSON-ready data (containers as a, b, n, h, wall_m)."""
        budget = self.budget or LibraryBudget()
        return {
            "demonstration_ids": list(self.demonstration_ids),
            "primary": container_to_json(self.primary),
            "passive": container_to_json(self.passive),
            "regions": {"nx": self.regions[0], "ny": self.regions[1]},
            "instances_per_region": self.instances_per_region,
            "seed": self.seed,
            "confidence": self.confidence,
            "bound": BoundMethod.parse(self.bound).value,
            "method": Method.parse(self.method).value,
            "budget": {"max_recordings": budget.max_recordings, "max_plans": budget.max_plans},
            "size_spread": self.size_spread,
            "yaw_range_deg": list(self.yaw_range_deg),
        }

    def check(self) -> None:
        """The bounds of this module (:data:`MAX_LIBRARY`, :data:`MAX_REGION_SIDE`,
        :data:`MAX_INSTANCES_PER_REGION`).

        Raises:
            InvalidInputError: A bound broken; the message names it.
        """
        ids = self.demonstration_ids
        if not 1 <= len(ids) <= MAX_LIBRARY:
            raise InvalidInputError(
                f"an evaluation takes 1–{MAX_LIBRARY} demonstrations, got {len(ids)}"
            )
        if len(set(ids)) != len(ids):
            raise InvalidInputError(f"demonstration_ids name a demonstration twice: {list(ids)}")
        nx, ny = self.regions
        if not (1 <= nx <= MAX_REGION_SIDE and 1 <= ny <= MAX_REGION_SIDE):
            raise InvalidInputError(
                f"regions must be 1–{MAX_REGION_SIDE} along each side, got {nx} × {ny}"
            )
        n = self.instances_per_region
        if not 1 <= n <= MAX_INSTANCES_PER_REGION:
            raise InvalidInputError(
                f"instances_per_region must be 1–{MAX_INSTANCES_PER_REGION}, got {n}"
            )
        Method.parse(self.method)
        BoundMethod.parse(self.bound)


def stored_source(catalogue: Catalogue, demo_id: int) -> DemonstrationSource:
    """A stored demonstration as an evaluation's recording: its name, a folder-like label
    (``demonstrations/<id>``, not read) and the digest of its stored texts."""
    row = catalogue.storage.get_demonstration(demo_id)
    if row is None:
        raise NotFound(f"demonstration {demo_id} not found")
    digest = hashlib.sha256()
    for text in (row.joint_angles, row.object_poses, row.task_json):
        digest.update((text or "").encode())
        digest.update(b"\0")
    return DemonstrationSource(row.name, Path("demonstrations") / str(demo_id), digest.hexdigest())


def evaluation_config(
    request: EvaluationRequest, sources: Sequence[DemonstrationSource]
) -> EvaluationConfig:
    nx, ny = request.regions
    return EvaluationConfig(
        demonstrations=tuple(sources),
        distribution=InstanceDistribution(
            request.primary, request.passive, request.size_spread, request.yaw_range_deg
        ),
        grid=RegionGrid(nx, ny),
        instances_per_region=request.instances_per_region,
        seed=request.seed,
        confidence=request.confidence,
        bound=BoundMethod.parse(request.bound),
        budget=request.budget or LibraryBudget(),
        method=Method.parse(request.method),
        name="library evaluation",
    )
