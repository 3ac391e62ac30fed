"""The checks of a scoop's path: the tip of a held tool into the passive's contents and out
again, level (:func:`check_scoop`, :class:`ScoopChecks`; the rules of the kind are in
:mod:`planner.tasks.scoop`).

(a) ``tip_enters`` — the tip goes down through the opening (inside the cavity's outline from
    where it crosses the rim's plane) and reaches the contents (below their surface, at
    ``contents_fraction`` of the cavity's depth, inside the wall);
(b) ``collision_free`` — the tool (bowl and handle) never touches the passive's wall or bottom
    (FCL against the hollow cup: the cavity is free space), swept between path steps;
(c) ``carried_level`` — from leaving the contents to the end of the path the bowl's axis stays
    within ``level_tolerance_deg`` of vertical. The carry starts once the tip, after its last
    step in the contents, is :data:`CARRY_MARGIN_M` above the rim or outside the opening's
    outline: what falls from the bowl before that falls back into the passive;
(d) ``table_collision_free`` — the tool never goes into the table.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.checks import CheckOptions, PathChecks, swept_hits
from planner.collision import PairChecker
from planner.containers import Container
from planner.se3 import axis_tilt_rad, invert
from planner.tools import Tool

__all__ = ["CARRY_MARGIN_M", "ScoopChecks", "check_scoop", "inside_cavity"]

# The carry (check (c)) starts once the tip, out of the contents, is this far above the rim's
# plane or outside the opening's outline [m].
CARRY_MARGIN_M = 0.01


def inside_cavity(passive: Container, xy: np.ndarray) -> np.ndarray:
    """Whether points (..., 2) in the passive's frame are inside its cavity (..., ) bool: the
    opening shrunk by the wall on both axes, ``|x/(a−w)|^n + |y/(b−w)|^n < 1`` (the cup
    mesh's cavity is the opening eroded by the wall; this is its super-ellipse stand-in)."""
    pts = np.asarray(xy, dtype=float)
    a, b = passive.a - passive.wall_m, passive.b - passive.wall_m
    level = np.abs(pts[..., 0] / a) ** passive.n + np.abs(pts[..., 1] / b) ** passive.n
    return np.asarray(level < 1.0)


@dataclass(frozen=True)
class ScoopChecks(PathChecks):
    """A scoop's per-step geometry and verdicts; the :class:`PathChecks` fields hold the
    tip (``cframe_xy_passive``, ``inside_rim``), the bowl's tilt (``tilt_deg``) and the tool's
    collisions; ``pours_in`` is False.

    Attributes:
        tip_passive: The tip in the passive's frame at each step (M, 3) [m].
        in_contents: Steps with the tip in the contents (inside the cavity, below their
            surface) (M,).
        tip_enters: Check (a).
        tip_enter_index: First step in the contents, or ``None``.
        tip_depth_m: Deepest the tip goes below the rim inside the cavity [m] (0 if never).
        carry_start_index: First step of the carry (tip :data:`CARRY_MARGIN_M` above the rim
            or outside the opening after its last step in the contents), or ``None`` when it
            never gets out.
        max_carry_tilt_deg: Largest bowl tilt over the carry [deg] (0 without one).
        carried_level: Check (c).
        level_tolerance_deg: Tolerance of (c) [deg].
    """

    tip_passive: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    in_contents: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    tip_enters: bool = False
    tip_enter_index: int | None = None
    tip_depth_m: float = 0.0
    carry_start_index: int | None = None
    max_carry_tilt_deg: float = 0.0
    carried_level: bool = False
    level_tolerance_deg: float = 0.0


def check_scoop(
    T_world_gripper: np.ndarray,
    tool: Tool,
    passive: Container,
    T_world_passive: np.ndarray,
    options: CheckOptions | None = None,
    checker: PairChecker | None = None,
) -> ScoopChecks:
    """The scoop checks (a)–(d) of the module docstring on a tool path (M, 4, 4)."""
    opt = options or CheckOptions()
    T_W_Bs = np.asarray(T_world_passive, dtype=float)
    T_world_tool = np.asarray(T_world_gripper, dtype=float) @ tool.T_gripper_tool
    tilt = np.degrees(axis_tilt_rad(T_world_tool))
    tip_world = T_world_tool @ np.r_[tool.T_tool_tip[:3, 3], 1.0]
    tip = (tip_world @ invert(T_W_Bs).T)[:, :3]
    inside = np.asarray(passive.inside_opening(tip[:, :2]), dtype=bool)
    in_cavity = inside_cavity(passive, tip[:, :2])
    surface_z = passive.wall_m + opt.contents_fraction * (passive.h - passive.wall_m)
    in_contents = in_cavity & (tip[:, 2] < surface_z)
    above_rim = tip[:, 2] >= passive.h

    enter = int(np.argmax(in_contents)) if in_contents.any() else None
    enters = False
    if enter is not None:
        before = np.flatnonzero(above_rim[:enter])
        # Down through the opening: inside the cavity's outline from the last step above
        # the rim's plane to the first in the contents.
        enters = bool(len(before)) and bool(np.all(in_cavity[before[-1] + 1 : enter + 1]))
    below = in_cavity & ~above_rim
    depth = float(np.max(passive.h - tip[below, 2])) if below.any() else 0.0

    carry_start = None
    if enter is not None:
        last = int(np.flatnonzero(in_contents)[-1])
        # Out once over the rim by a margin or outside the opening: a bowl still tilted at
        # the rim's height spills back into the passive.
        clear = ~inside | (tip[:, 2] >= passive.h + CARRY_MARGIN_M)
        out = np.flatnonzero(clear[last + 1 :])
        carry_start = last + 1 + int(out[0]) if len(out) else None
    carry_tilt = float(tilt[carry_start:].max()) if carry_start is not None else 0.0
    level = carry_start is not None and carry_tilt <= opt.level_tolerance_deg

    outside = ~inside
    max_tilt_outside = float(tilt[outside].max()) if outside.any() else 0.0
    pair = checker or PairChecker(tool, passive, T_W_Bs)
    swept = swept_hits(T_world_tool, pair, tool.bounding_radius_m, opt)
    return ScoopChecks(
        tilt_deg=tilt,
        cframe_xy_passive=tip[:, :2],
        inside_rim=inside,
        colliding_steps=swept.colliding_steps,
        table_steps=swept.table_steps,
        pour_start_index=None,
        pours_in=False,
        max_tilt_outside_deg=max_tilt_outside,
        collision_checks=swept.checks,
        tip_passive=tip,
        in_contents=in_contents,
        tip_enters=enters,
        tip_enter_index=enter,
        tip_depth_m=depth,
        carry_start_index=carry_start,
        max_carry_tilt_deg=carry_tilt,
        carried_level=level,
        level_tolerance_deg=opt.level_tolerance_deg,
    )
