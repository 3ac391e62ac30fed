"""Motion-transfer frames (C-frames) on the primary's lip and the passive's opening.

REFERENCE §1 Step 3. Every C-frame has z vertical (the container's axis, containers
upright) and its x axis in the rim plane:

* demonstration primary ``Cr^d``: the rim point that reaches the lowest z along the replayed
  demonstration (the pouring lip), x along the outward rim normal, fixed to the object;
* demonstration passive ``Cs^d``: where that lowest point, dropped vertically, meets the
  plane of the passive's opening; x towards the initial position of ``Cr^d``;
* new primary ``Cr^n``: the rim "corner" chosen by :meth:`Container.corner_point` from the
  passive's position; x along the outward rim normal there;
* new passive ``Cs^n``: the centre of the opening; x towards ``Cr^n``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from planner.containers import Container
from planner.errors import InvalidInputError
from planner.se3 import invert

__all__ = [
    "DemoCFrames",
    "LipRule",
    "demo_cframes",
    "frame_from_x",
    "passive_cframe",
    "primary_cframe",
]

RIM_SAMPLES = 720


class LipRule(StrEnum):
    """How the new primary's C-frame (its pouring lip) is chosen.

    ``paper``: the rim point the paper's rule gives from the passive's position.
    ``demonstration``: among the paper's geometrically valid lips, the one placed relative to
    the grasp like the demonstrated lip (least turn of the grasp about the container's axis).
    """

    DEMONSTRATION = "demonstration"
    PAPER = "paper"


def frame_from_x(origin: np.ndarray, x_dir: np.ndarray) -> np.ndarray:
    """Upright frame (4, 4) at ``origin`` (3,) with x along the horizontal part of ``x_dir``."""
    x = np.array([x_dir[0], x_dir[1], 0.0], dtype=float)
    norm = float(np.linalg.norm(x))
    if norm < 1e-12:
        raise InvalidInputError("C-frame x direction is vertical or zero; frames are undefined")
    x /= norm
    z = np.array([0.0, 0.0, 1.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, np.cross(z, x), z
    T[:3, 3] = origin
    return T


@dataclass(frozen=True)
class DemoCFrames:
    """C-frames found on a demonstration.

    Attributes:
        T_primary_cframe: ``Cr^d`` in the primary's base frame (4, 4).
        T_passive_cframe: ``Cs^d`` in the passive's base frame (4, 4).
        lowest_row: Row of the replayed path where the lip is lowest.
        rim_parameter: Super-ellipse parameter s of the lip.
        lip_world: World position of the lip at that row (3,) [m].
    """

    T_primary_cframe: np.ndarray
    T_passive_cframe: np.ndarray
    lowest_row: int
    rim_parameter: float
    lip_world: np.ndarray


def _rim_frame(container: Container, s: float) -> np.ndarray:
    point = np.asarray(container.rim_point(s), dtype=float)
    normal = np.asarray(container.rim_normal(s), dtype=float)
    return frame_from_x(np.array([point[0], point[1], container.h]), np.r_[normal, 0.0])


def demo_cframes(
    T_world_primary: np.ndarray,
    primary: Container,
    passive: Container,
    T_world_passive: np.ndarray,
) -> DemoCFrames:
    """C-frames of a demonstration from the primary's base poses along its replay (M, 4, 4)."""
    s = np.linspace(-np.pi, np.pi, RIM_SAMPLES, endpoint=False)
    rim = np.asarray(primary.rim_point(s), dtype=float)  # (S, 2)
    rim_local = np.c_[rim, np.full(len(s), primary.h)]  # (S, 3) in the primary's base
    # z of every rim sample at every path pose: R[2, :] · p + t_z.
    z = np.einsum("mj,sj->ms", T_world_primary[:, 2, :3], rim_local) + T_world_primary[:, 2, 3:4]
    row, k = np.unravel_index(int(np.argmin(z)), z.shape)
    T_primary_cframe = _rim_frame(primary, float(s[k]))
    lip_world = T_world_primary[row, :3, :3] @ rim_local[k] + T_world_primary[row, :3, 3]
    # Drop the lip vertically onto the passive's opening plane.
    T_passive_world = invert(T_world_passive)
    lip_in_passive = T_passive_world[:3, :3] @ lip_world + T_passive_world[:3, 3]
    origin = np.array([lip_in_passive[0], lip_in_passive[1], passive.h])
    cr_start_world = (T_world_primary[0] @ T_primary_cframe)[:3, 3]
    cr_start = T_passive_world[:3, :3] @ cr_start_world + T_passive_world[:3, 3]
    T_passive_cframe = frame_from_x(origin, cr_start - origin)
    return DemoCFrames(
        T_primary_cframe=T_primary_cframe,
        T_passive_cframe=T_passive_cframe,
        lowest_row=int(row),
        rim_parameter=float(s[k]),
        lip_world=lip_world,
    )


def primary_cframe(
    primary: Container, T_world_primary: np.ndarray, T_world_passive: np.ndarray
) -> np.ndarray:
    """``Cr^n`` in the primary's base frame, from the start pose of the primary (4, 4)."""
    passive_in_primary = invert(T_world_primary) @ T_world_passive[:, 3]
    point, normal = primary.corner_point(np.asarray(passive_in_primary[:2], dtype=float))
    return frame_from_x(np.array([point[0], point[1], primary.h]), np.r_[normal, 0.0])


def passive_cframe(
    passive: Container,
    T_world_passive: np.ndarray,
    cr_world: np.ndarray,
    origin_xy: np.ndarray | None = None,
) -> np.ndarray:
    """``Cs`` in the passive's base frame: at ``origin_xy`` (default the opening centre) on
    the rim plane, x towards the primary's C-frame at ``cr_world`` (3,)."""
    xy = np.zeros(2) if origin_xy is None else np.asarray(origin_xy, dtype=float)
    origin = np.array([xy[0], xy[1], passive.h])
    cr_local = invert(T_world_passive) @ np.r_[cr_world, 1.0]
    return frame_from_x(origin, cr_local[:3] - origin)
