"""Is a demonstration a pour into its recorded passive container?

A pour's plan assumes the recording pours: the held primary tilts past the pouring threshold
with its lip over the passive's opening. A recording declared a pour that does something else
(scooping), or one whose ``object_poses.csv`` names the wrong place, would still plan; these
checks say so first.
Each warning is a sentence for people; an empty tuple means the recording is a pour.
"""

from __future__ import annotations

import numpy as np

from planner.checks import PathChecks
from planner.containers import Container

__all__ = ["LIP_NEAR_OPENING_M", "pour_warnings"]

# A pour counts as "into the passive" when, tilted past the threshold, the lip comes within
# this distance of the opening (horizontally, from the rim) [m].
LIP_NEAR_OPENING_M = 0.05


def pour_warnings(
    T_world_primary: np.ndarray,
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
    recorded: PathChecks,
    tilt_threshold_deg: float,
) -> tuple[str, ...]:
    """Warnings about a recorded path (N, 4, 4) of the primary's base frame.

    Args:
        recorded: :func:`planner.checks.check_path` of that path with the demonstration's
            lip, so that ``cframe_xy_passive`` is the lip over the passive's rim plane.
        tilt_threshold_deg: Tilt from vertical at which contents pour [deg].
    """
    tilt = recorded.tilt_deg
    if float(tilt.max()) < tilt_threshold_deg:
        message = (
            f"the held container never tilts past {tilt_threshold_deg:g}° "
            f"(at most {tilt.max():.0f}°), so nothing is poured"
        )
        if _dips_into(T_world_primary, primary, passive, T_world_passive):
            message += (
                "; it dips into the passive container instead, like scooping "
                '(declare "task": "scoop" to plan it as a scoop)'
            )
        return (message + ".",)
    tilted = tilt >= tilt_threshold_deg
    xy = recorded.cframe_xy_passive[tilted]
    gap = float(np.min(_distance_outside_rim(xy, passive)))
    if gap > LIP_NEAR_OPENING_M:
        return (
            f"while tilted past {tilt_threshold_deg:g}° the lip stays at least {gap:.2f} m "
            f"outside the passive's rim (more than {LIP_NEAR_OPENING_M:g} m): the pour does not "
            "go into the recorded passive — is object_poses.csv its pose?",
        )
    return ()


def _distance_outside_rim(xy: np.ndarray, passive: Container) -> np.ndarray:
    """Horizontal distance of points (M, 2) in the passive's frame from its opening [m]
    (0 inside), through the rim polygon."""
    ring = passive.rim_polyline(256)
    inside = np.asarray(passive.inside_opening(xy), dtype=bool)
    d = np.linalg.norm(xy[:, None, :] - ring[None, :, :], axis=2).min(axis=1)
    return np.where(inside, 0.0, d)


def _dips_into(
    T_world_primary: np.ndarray,
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
) -> bool:
    """Whether the primary's rim goes below the passive's rim plane inside its opening."""
    ring = primary.rim_polyline(32)
    rim = np.c_[ring, np.full(len(ring), primary.h), np.ones(len(ring))]  # (P, 4)
    T_passive_world = np.linalg.inv(T_world_passive)
    local = np.einsum("ij,njk,pk->npi", T_passive_world, T_world_primary, rim)[..., :3]
    below = local[..., 2] < passive.h
    inside = np.asarray(passive.inside_opening(local[..., :2]), dtype=bool)
    return bool(np.any(below & inside))
