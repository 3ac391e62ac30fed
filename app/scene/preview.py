"""The C-frames and transferred guiding poses a tab shows: those of its plans, or, before any
plan, a live preview of the transfer for the task as edited (a direct planner call, cheap
enough to run on every edit: no path is planned)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.scene.state import ClientState
from planner.robot import BaxterLeftArm
from planner.transfer import Method, PreparedDemonstration, transfer_guiding_poses

__all__ = ["ShownFrames", "shown_frames"]


@dataclass(frozen=True)
class ShownFrames:
    """Attributes:
    T_primary_cframe: ``Cr`` in the primary's base (4, 4).
    T_world_passive_cframe: ``Cs`` in the world (4, 4).
    guiding: Transferred guiding poses (K, 4, 4) by method.
    """

    T_primary_cframe: np.ndarray
    T_world_passive_cframe: np.ndarray
    guiding: dict[str, np.ndarray]


def shown_frames(
    state: ClientState, prepared: Callable[[int], PreparedDemonstration], arm: BaxterLeftArm
) -> ShownFrames:
    """What ``state`` shows: its plans' frames (the driving plan's C-frames), else a preview
    from the demonstration ``prepared(id)``."""
    if state.plans:
        main = state.driving_plan
        assert main is not None
        return ShownFrames(
            main.T_primary_cframe,
            main.T_world_passive_cframe,
            {m: v.guiding_T_world_gripper for m, v in state.plans.items()},
        )
    demo = prepared(state.demonstration_id)
    instance = state.instance()
    moved = {m: transfer_guiding_poses(demo, instance, Method(m), arm) for m in state.methods}
    # The C-frames of the instance (the baseline uses none; show the method's own).
    frames = moved.get("cframe") or transfer_guiding_poses(demo, instance, Method.CFRAME, arm)
    return ShownFrames(
        frames.T_primary_cframe,
        frames.T_world_passive_cframe,
        {m: t.T_world_gripper for m, t in moved.items()},
    )
