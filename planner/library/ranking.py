"""The order in which a library's recordings are tried for an instance.

Rule (lexicographic, first key first):

1. recordings that look like a pour into their passive (no
   :attr:`~planner.transfer.PreparedDemonstration.warnings`) before those that do not;
2. when a measured success is known for the instance's region (a :class:`SuccessPrior`, e.g.
   a library's coverage), the higher measured success first — measured evidence beats a
   proxy; recordings with no measurement there come after those with one;
3. the nearest recorded passive pose: the distance between the instance's (x, y, yaw) and
   the recording's, each normalised — x and y by the workspace's extent
   (:data:`~planner.robot.PASSIVE_WORKSPACE_X_M`, ``_Y_M``), yaw by π (wrapped to [−π, π]);
4. the cheaper recording: fewer guiding poses to plan through;
5. the name, so the order is total and reproducible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planner.library.library import DemonstrationLibrary
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M
from planner.se3 import yaw_of
from planner.transfer import PreparedDemonstration, TaskInstance

__all__ = [
    "RankedDemonstration",
    "SuccessPrior",
    "pose_distance",
    "rank_demonstrations",
    "recorded_pose",
]

X_SCALE_M = PASSIVE_WORKSPACE_X_M[1] - PASSIVE_WORKSPACE_X_M[0]
Y_SCALE_M = PASSIVE_WORKSPACE_Y_M[1] - PASSIVE_WORKSPACE_Y_M[0]


class SuccessPrior(Protocol):
    """Measured success of a recording where the passive stands (e.g. a library's coverage)."""

    def success(self, demonstration: str, x: float, y: float) -> float | None:
        """Fraction of instances passed in the region of (x, y) [m], or ``None`` if unknown."""
        ...


@dataclass(frozen=True)
class RankedDemonstration:
    """A recording's place in the order for one instance.

    Attributes:
        name: The recording.
        rank: 0 for the one tried first.
        distance: Normalised pose distance to the instance (see the module docstring).
        region_success: Its measured success in the instance's region, if known.
        cost: Guiding poses it plans through.
        is_pour: It looks like a pour into its passive.
    """

    name: str
    rank: int
    distance: float
    region_success: float | None
    cost: int
    is_pour: bool


def recorded_pose(prepared: PreparedDemonstration) -> tuple[float, float, float]:
    """Where the recording's passive stood: (x [m], y [m], yaw [rad])."""
    T = np.asarray(prepared.demo.T_world_passive)
    return float(T[0, 3]), float(T[1, 3]), yaw_of(T)


def pose_distance(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    """Normalised distance between two passive poses (x [m], y [m], yaw [rad])."""
    dyaw = math.remainder(a[2] - b[2], math.tau)
    return math.sqrt(
        ((a[0] - b[0]) / X_SCALE_M) ** 2 + ((a[1] - b[1]) / Y_SCALE_M) ** 2 + (dyaw / math.pi) ** 2
    )


def rank_demonstrations(
    library: DemonstrationLibrary,
    instance: TaskInstance,
    prior: SuccessPrior | None = None,
) -> tuple[RankedDemonstration, ...]:
    """The library's recordings in the order to try them for ``instance`` (module docstring)."""
    T = np.asarray(instance.T_world_passive)
    pose = (float(T[0, 3]), float(T[1, 3]), yaw_of(T))
    scored = []
    for p in library:
        success = prior.success(p.demo.name, pose[0], pose[1]) if prior is not None else None
        distance = pose_distance(pose, recorded_pose(p))
        cost = len(p.guiding.T_world_gripper)
        key = (
            bool(p.warnings),
            success is None,
            -(success or 0.0),
            distance,
            cost,
            p.demo.name,
        )
        scored.append((key, p.demo.name, distance, success, cost, not p.warnings))
    scored.sort(key=lambda s: s[0])
    return tuple(
        RankedDemonstration(name, rank, distance, success, cost, is_pour)
        for rank, (_, name, distance, success, cost, is_pour) in enumerate(scored)
    )
