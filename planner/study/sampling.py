"""The draws of the study: containers and placement of one instance, a pure function of the seed.

Instance ``i`` of group ``g`` uses the exponent ``n_values[i % len(n_values)]``, so any prefix
of a run covers every n. Its a, b, h are drawn uniformly and independently inside the
category's ranges, the passive is placed uniformly on the table area with a uniform yaw.

The random generator of instance ``i`` of group ``g`` at attempt ``k`` is
``np.random.SeedSequence([seed, g, i, k])``: results do not depend on the worker count, the
backend, the order of completion, on resuming, or on which groups a config selects — and every
demonstration and variant of a study is given the same draws, so they are compared on the
same instances (until a kinematic failure makes one of them resample).

A scoop study draws, in this order, the passive (of the instance's n), the tool of the group's
column (its bowl a, b, h and its handle) and the placement. The tool is held as the
demonstration holds its own (:func:`held_like`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.containers import Container
from planner.errors import InvalidInputError
from planner.study.config import ExperimentConfig
from planner.tools import Tool, with_grip

__all__ = ["SampledInstance", "held_like", "sample_instance"]


@dataclass(frozen=True)
class SampledInstance:
    """One draw of the study.

    Attributes:
        group: Group number (a pour: the paper's 0–15).
        passive_category: e.g. ``"fat_tall"``.
        primary_category: e.g. ``"thin_short"``; a scoop's: the tool's name (``"ladle"``).
        instance: Index within the group.
        attempt: 0 for the first draw, k for the k-th resample.
        primary: Held container; a scoop's: the tool's bowl.
        passive: Receiving container.
        x_m: Passive base x [m].
        y_m: Passive base y [m].
        yaw_rad: Passive yaw about world z [rad].
        tool: A scoop's tool with its default grip (:func:`held_like` holds it as the
            demonstration's); ``None`` for pours.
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
    tool: Tool | None = None


def sample_instance(
    config: ExperimentConfig, group: int, instance: int, attempt: int = 0
) -> SampledInstance:
    """The draw of ``(group, instance, attempt)``; a pure function of the config's seed."""
    if not 0 <= group < config.group_count:
        raise InvalidInputError(f"group must be in 0..{config.group_count - 1}, got {group}")
    if not 0 <= instance < config.instances_per_group:
        raise InvalidInputError(
            f"instance must be in 0..{config.instances_per_group - 1}, got {instance}"
        )
    passive_cat, primary_cat = config.categories_of(group)
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, group, instance, attempt]))
    n = config.n_of(instance)
    if config.tools is not None:
        passive = config.passive.sample(passive_cat, n, rng)
        tool = config.tools[primary_cat].sample(rng)
        x = config.table.x_m.sample(rng)
        y = config.table.y_m.sample(rng)
        yaw = math.radians(config.table.yaw_deg.sample(rng))
        return SampledInstance(
            group, passive_cat, primary_cat, instance, attempt, tool.bowl, passive, x, y, yaw, tool
        )
    assert config.primary is not None, "a pour study samples primaries"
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


def held_like(tool: Tool, demonstrated: Tool) -> Tool:
    """``tool`` held as the demonstration holds ``demonstrated``: the same rotation of the
    tool frame in the gripper, and the end of the handle (a cup: the back of its rim,
    ``(−a, 0, h)``) where the demonstrated handle's end is — a longer handle puts the bowl
    farther from the fingers, along the same direction."""

    def end(t: Tool) -> np.ndarray:
        return np.array([-t.bowl.a - t.handle_length_m, 0.0, t.bowl.h])

    T = np.array(demonstrated.T_gripper_tool)
    R = T[:3, :3]
    T[:3, 3] = T[:3, 3] + R @ (end(demonstrated) - end(tool))
    note = "held as the demonstration holds its tool"
    return with_grip(tool, T, estimated=False, note=note)
