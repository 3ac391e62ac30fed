"""Scooping (the paper's second task): the tip of a held tool into the passive's contents.

C-frames. On the tool: its tip (the paper: "the tip of the spoon"), the bowl's rim point
farthest from the handle (:attr:`~planner.tools.Tool.T_tool_tip`), the same for the
demonstration and a new instance. On the passive: the **bottom centre of its cavity** (on the
inner floor, z up, x towards the tip's start position as the paper's ``Cs`` points towards
``Cr``): the scoop's depth is kept relative to the floor, so the tip reaches the contents of
a shallower or deeper passive alike; a taller wall is cleared by the candidate search's lift
(:meth:`ScoopRules.clearance_lift`).

Checks of a path, each reported (:class:`ScoopChecks`, :class:`~planner.transfer.PlanReport`):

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

When ``task.json`` gives no tool (the lab's recordings), :func:`estimate_tool` estimates one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from planner.cframes import DemoCFrames, LipCandidate, frame_from_x
from planner.checks import CheckOptions, PathChecks, swept_hits
from planner.collision import PairChecker, swept_samples
from planner.containers import Container
from planner.defaults import CONTENTS_FRACTION
from planner.demonstration import Demonstration
from planner.errors import NotAScoopError, PlannerError, UnclearTaskError
from planner.presets import get_tool_preset
from planner.robot import BaxterLeftArm
from planner.se3 import axis_tilt_rad, invert
from planner.tasks import TaskKind
from planner.tasks.base import Held
from planner.tools import MAX_HANDLE_M, Tool, ToolShape

if TYPE_CHECKING:  # planner.transfer asks these rules; only its types are named here
    from planner.transfer.types import (
        Candidate,
        Plan,
        PlanReport,
        PreparedDemonstration,
        Repair,
        TaskInstance,
        TransferOptions,
        TransferredPoses,
    )

__all__ = [
    "CARRY_MARGIN_M",
    "ESTIMATE_BOWL_PRESET",
    "SCOOP",
    "SCOOP_FIT_FRACTION",
    "TIP_FLOOR_CLEARANCE_M",
    "ScoopChecks",
    "ScoopRules",
    "cavity_cframe",
    "check_scoop",
    "estimate_tool",
    "inside_cavity",
]

# The estimated tip sits this far above the cavity's floor at the deepest point [m]: a tip on
# the floor itself would count as touching it.
TIP_FLOOR_CLEARANCE_M = 0.01
# The estimated tool's bowl is this preset's (the recordings do not say which tool was held).
ESTIMATE_BOWL_PRESET = "spoon"
# The carry (check (c)) starts once the tip, out of the contents, is this far above the rim's
# plane or outside the opening's outline [m].
CARRY_MARGIN_M = 0.01
# The narrowed scoop keeps the tip within this fraction of the cavity's inscribed radius.
SCOOP_FIT_FRACTION = 0.6
# The gripper counts as near the passive (for the deepest point of a scoop) within this
# horizontal distance of its rim [m].
_NEAR_M = 0.15
_ESTIMATE_ROUNDS = 8


def _tool(held: Held) -> Tool:
    assert isinstance(held.body, Tool), "a scoop holds a tool"
    return held.body


def inside_cavity(passive: Container, xy: np.ndarray) -> np.ndarray:
    """Whether points (..., 2) in the passive's frame are inside its cavity (..., ) bool: the
    opening shrunk by the wall on both axes, ``|x/(a−w)|^n + |y/(b−w)|^n < 1`` (the cup
    mesh's cavity is the opening eroded by the wall; this is its super-ellipse stand-in)."""
    pts = np.asarray(xy, dtype=float)
    a, b = passive.a - passive.wall_m, passive.b - passive.wall_m
    level = np.abs(pts[..., 0] / a) ** passive.n + np.abs(pts[..., 1] / b) ** passive.n
    return np.asarray(level < 1.0)


def cavity_cframe(passive: Container, towards_local: np.ndarray) -> np.ndarray:
    """``Cs`` of a scoop in the passive's base frame (4, 4): the bottom centre of the cavity,
    z up, x towards ``towards_local`` (3,) (the tip's start, in the passive's frame)."""
    origin = np.array([0.0, 0.0, passive.wall_m])
    direction = np.asarray(towards_local, dtype=float) - origin
    if float(np.hypot(direction[0], direction[1])) < 1e-9:
        direction = np.array([1.0, 0.0, 0.0])
    return frame_from_x(origin, direction)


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


def estimate_tool(demo: Demonstration, T_world_gripper: np.ndarray) -> Tool:
    """The tool a scoop recording (N, 4, 4) implies, when ``task.json`` declares none.

    * The tip: the point fixed to the gripper that lies :data:`TIP_FLOOR_CLEARANCE_M` above
      the centre of the passive's cavity floor at the deepest point of the scoop — the row
      where that point is lowest, among the rows with the gripper within :data:`_NEAR_M` of
      the passive's rim (found from the row where the gripper is lowest, a few rounds).
    * The bowl's axis: the gripper-frame direction of world up averaged over the carry (the
      rows after the tip, so placed, is back above the rim) — a person carries a scoop level;
      over the rows before the dip if it never gets out.
    * The bowl: the :data:`ESTIMATE_BOWL_PRESET` preset's; the handle: from the bowl's back
      rim towards the gripper's origin, as long as that is (at most the longest handle).

    The tool says ``estimated`` and how, in its ``note``.
    """
    passive = demo.task.passive
    T_W_Bs = np.asarray(demo.T_world_passive, dtype=float)
    T = np.asarray(T_world_gripper, dtype=float)
    g = (T[:, :, 3] @ invert(T_W_Bs).T)[:, :3]  # gripper origin in the passive frame
    near = np.hypot(g[:, 0], g[:, 1]) <= passive.rim_radius_m + _NEAR_M
    rows = np.flatnonzero(near) if near.any() else np.arange(len(T))
    deepest = int(rows[np.argmin(g[rows, 2])])
    target = T_W_Bs @ np.array([0.0, 0.0, passive.wall_m + TIP_FLOOR_CLEARANCE_M, 1.0])
    # The tip is where the target is at the deepest row; the deepest row is where the tip
    # (not the gripper) is lowest: a few rounds of both settle them.
    for _ in range(_ESTIMATE_ROUNDS):
        tip_gripper = (invert(T[deepest]) @ target)[:3]
        tip_local = ((T @ np.r_[tip_gripper, 1.0]) @ invert(T_W_Bs).T)[:, :3]
        lowest = int(rows[np.argmin(tip_local[rows, 2])])
        if lowest == deepest:
            break
        deepest = lowest
    tip_gripper = (invert(T[deepest]) @ target)[:3]
    tip_local = ((T @ np.r_[tip_gripper, 1.0]) @ invert(T_W_Bs).T)[:, :3]
    out = np.flatnonzero(tip_local[deepest:, 2] >= passive.h)
    carry = np.arange(deepest + int(out[0]), len(T)) if len(out) else np.arange(deepest)
    if len(carry) == 0:
        carry = np.arange(len(T))
    up = T[carry, 2, :3]  # world +Z in gripper coordinates: the rows of R_world_gripper's z
    axis = up.mean(axis=0)
    axis /= np.linalg.norm(axis)

    bowl = get_tool_preset(ESTIMATE_BOWL_PRESET).tool.bowl
    x = tip_gripper - float(tip_gripper @ axis) * axis  # from the grip towards the tip
    if float(np.linalg.norm(x)) < 1e-6:
        x = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(axis, x), axis])
    origin = tip_gripper - R @ np.array([bowl.a, 0.0, bowl.h])
    back = origin + R @ np.array([-bowl.a, 0.0, bowl.h])
    handle = float(np.clip(back @ x, 0.0, MAX_HANDLE_M))
    t = np.asarray(demo.recording.time_s, dtype=float)
    note = (
        f"tip {100 * np.linalg.norm(tip_gripper):.1f} cm from the fingers, put "
        f"{100 * TIP_FLOOR_CLEARANCE_M:.0f} cm above the centre of the passive's floor at the "
        f"deepest point ({t[deepest] - t[0]:.1f} s); bowl level as carried after the scoop "
        f"({len(carry)} rows); bowl of the '{ESTIMATE_BOWL_PRESET}' preset"
    )
    rpy = tuple(float(v) for v in pin.rpy.matrixToRpy(R))
    return Tool(
        ToolShape.SPOON,
        bowl,
        handle,
        get_tool_preset(ESTIMATE_BOWL_PRESET).tool.handle_width_m,
        grip_offset_m=tuple(float(v) for v in origin),  # type: ignore[arg-type]
        grip_rpy_rad=rpy,  # type: ignore[arg-type]
        estimated=True,
        note=note,
    )


@dataclass(frozen=True)
class ScoopRules:
    """The rules of scooping (:class:`~planner.tasks.base.TaskRules`)."""

    kind: TaskKind = TaskKind.SCOOP

    # ------------------------------------------------------------------ the demonstration

    def demo_held(
        self, demo: Demonstration, T_world_gripper: np.ndarray, options: TransferOptions
    ) -> Held:
        tool = demo.task.tool or estimate_tool(demo, T_world_gripper)
        return Held(tool, tool.T_gripper_tool)

    def task_rows(
        self, demo: Demonstration, held: Held, T_world_gripper: np.ndarray, options: CheckOptions
    ) -> np.ndarray:
        # The dip and the lift: the tip over the opening, up to one cavity depth above the
        # rim, so the plan comes down onto the passive from above it and carries out of it.
        tip = self._tip_local(T_world_gripper, _tool(held), np.asarray(demo.T_world_passive))
        passive = demo.task.passive
        inside = np.asarray(passive.inside_opening(tip[:, :2]), dtype=bool)
        return np.asarray(inside & (tip[:, 2] < 2.0 * passive.h - passive.wall_m))

    def demo_cframes(
        self, demo: Demonstration, held: Held, T_world_gripper: np.ndarray
    ) -> DemoCFrames:
        tool = _tool(held)
        T_W_Bs = np.asarray(demo.T_world_passive)
        tip = self._tip_local(T_world_gripper, tool, T_W_Bs)
        row = int(np.argmin(tip[:, 2]))
        return DemoCFrames(
            T_primary_cframe=tool.T_tool_tip,
            T_passive_cframe=cavity_cframe(demo.task.passive, tip[0]),
            lowest_row=row,
            rim_parameter=0.0,
            lip_world=(T_W_Bs @ np.r_[tip[row], 1.0])[:3],
        )

    def check(
        self,
        T_world_gripper: np.ndarray,
        held: Held,
        T_held_cframe: np.ndarray,
        passive: Container,
        T_world_passive: np.ndarray,
        options: CheckOptions,
    ) -> PathChecks:
        return check_scoop(T_world_gripper, _tool(held), passive, T_world_passive, options)

    def warnings(
        self,
        demo: Demonstration,
        held: Held,
        T_world_gripper: np.ndarray,
        recorded: PathChecks,
        options: CheckOptions,
    ) -> tuple[str, ...]:
        assert isinstance(recorded, ScoopChecks)
        if not recorded.in_contents.any():
            return (
                "the tool's tip never reaches the passive's contents (deepest "
                f"{100 * recorded.tip_depth_m:.1f} cm below its rim), so nothing is scooped.",
            )
        return ()

    def refusal_error(self, prepared: PreparedDemonstration) -> PlannerError:
        if prepared.recognition is not None and prepared.recognition.ambiguous:
            return UnclearTaskError(prepared.demo.name, prepared.warnings)
        return NotAScoopError(prepared.demo.name, prepared.warnings)

    # ------------------------------------------------------------------ the new instance

    def instance_held(self, prepared: PreparedDemonstration, instance: TaskInstance) -> Held:
        tool = instance.tool or prepared.tool
        assert tool is not None, "a prepared scoop has its tool"
        return Held(tool, tool.T_gripper_tool)

    def held_cframes(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        arm: BaxterLeftArm,
        options: TransferOptions,
    ) -> list[LipCandidate]:
        """The tip; for a tool held otherwise than the demonstration's, then the tip turned
        about the bowl's axis so that the gripper keeps the demonstrated orientation relative
        to the tip as nearly as it can (the lips' "demonstration" rule, for tools)."""
        tool = _tool(self.instance_held(prepared, instance))
        own = LipCandidate(tool.T_tool_tip, f"tip of the {tool.shape.value}", 0.0)
        # θ maximising trace(R_E_Cr^dᵀ · R_E_tip^n · Rz(θ)): M = R_E_Cr^dᵀ R_E_tip^n,
        # trace(M Rz(θ)) = (M00 + M11) cos θ + (M01 − M10) sin θ + M22.
        R_demo = (prepared.T_gripper_primary @ prepared.cframes.T_primary_cframe)[:3, :3]
        M = R_demo.T @ tool.T_gripper_tip[:3, :3]
        turn = float(np.arctan2(M[0, 1] - M[1, 0], M[0, 0] + M[1, 1]))
        if abs(turn) < np.radians(1.0):
            return [own]
        c, s = np.cos(turn), np.sin(turn)
        T = tool.T_tool_tip.copy()
        T[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        label = f"tip of the {tool.shape.value}, turned {np.degrees(turn):.0f}° to keep the grip"
        return [own, LipCandidate(T, label, float(np.degrees(turn)))]

    def passive_cframe(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        held_cframe_world0: np.ndarray,
        same_passive: bool,
    ) -> np.ndarray:
        """The cavity's bottom centre (:func:`cavity_cframe`), raised or lowered by
        :meth:`dip_height` so the dip keeps its depth in proportion and the new tool clears
        the floor (none of it for the demonstration's own passive and tool)."""
        T_W_Bs = np.asarray(instance.T_world_passive)
        towards = (invert(T_W_Bs) @ np.r_[held_cframe_world0, 1.0])[:3]
        T = cavity_cframe(instance.passive, towards)
        T[2, 3] += self.dip_height(prepared, instance)
        return T

    def dip_height(self, prepared: PreparedDemonstration, instance: TaskInstance) -> float:
        """How far above the demonstrated height over the floor the tip's deepest point
        goes in the new passive [m] (negative: below it).

        With ``h0`` the demonstration's deepest tip over its cavity floor and ``D`` a
        cavity's depth (rim to floor), the tip's deepest point goes to the larger of

        * ``h0 · Dⁿ / Dᵈ`` — the dip's height over the floor scaled with the cavity's depth,
          so a shallow passive's contents (half its cavity) are still reached;
        * ``c − Lⁿ`` — the new tool's lowest point (its bowl's mesh, at the demonstrated tip
          orientations of the poses with the tip in the cavity) no lower over the floor than
          ``c``, the demonstration tool's least clearance there scaled down (never up) with
          the depth: a deep bowl tilted on its side hangs below its tip.
        """
        demo_tool = prepared.tool
        tool = _tool(self.instance_held(prepared, instance))
        assert demo_tool is not None, "a prepared scoop has its tool"
        demo, new = prepared.demo.task.passive, instance.passive
        T_W_E = np.asarray(prepared.guiding.T_world_gripper)
        T_W_tip = T_W_E @ demo_tool.T_gripper_tip
        tip = (T_W_tip[:, :, 3] @ invert(np.asarray(prepared.demo.T_world_passive)).T)[:, :3]
        rows = inside_cavity(demo, tip[:, :2]) & (tip[:, 2] < demo.h)
        if not rows.any():
            return 0.0
        deepest = float(tip[rows, 2].min())
        h0 = deepest - demo.wall_m
        depth_ratio = (new.h - new.wall_m) / (demo.h - demo.wall_m)
        R = T_W_tip[rows, :3, :3]
        low_demo = _lowest_below_tip(demo_tool, R)
        low_new = _lowest_below_tip(tool, R)
        clearance = float(np.min(tip[rows, 2] - demo.wall_m + low_demo))
        reach_new = float(np.min(tip[rows, 2] - deepest + low_new))
        target = max(h0 * depth_ratio, max(clearance, 0.0) * min(1.0, depth_ratio) - reach_new)
        return target - h0

    def narrowing_weights(
        self, prepared: PreparedDemonstration, options: CheckOptions
    ) -> np.ndarray:
        # Fully at the guiding poses with the tip below the rim, blended in from half the
        # passive's height above it.
        passive = prepared.demo.task.passive
        tip = self._tip_local(
            prepared.guiding.T_world_gripper,
            _tool(Held(prepared.tool, prepared.T_gripper_primary)),  # type: ignore[arg-type]
            np.asarray(prepared.demo.T_world_passive),
        )
        ramp = 0.5 * passive.h
        return np.asarray(np.clip((passive.h + ramp - tip[:, 2]) / ramp, 0.0, 1.0))

    def narrowing_scale(self, prepared: PreparedDemonstration, passive: Container) -> float:
        rows = np.asarray(prepared.pour_rows, dtype=bool)
        if not rows.any():
            return 1.0
        offsets = (
            prepared.recorded.cframe_xy_passive[rows] - prepared.cframes.T_passive_cframe[:2, 3]
        )
        wander = float(np.max(np.hypot(offsets[:, 0], offsets[:, 1])))
        inscribed = float(np.min(np.hypot(*passive.cavity_polyline(256).T)))
        return min(1.0, SCOOP_FIT_FRACTION * inscribed / max(wander, 1e-9))

    def clearance_lift(
        self, prepared: PreparedDemonstration, instance: TaskInstance, moved: TransferredPoses
    ) -> np.ndarray:
        """A taller cavity than the demonstration's: the guiding poses with the tip above the
        demonstration's rim are raised by the difference, so the tip clears the new wall as
        high above it as it cleared the old one; those in the contents keep their depth, and
        those between the contents' surface and the rim (going in, coming out) are raised in
        proportion to their height between the two."""
        demo = prepared.demo.task.passive
        tip = self._tip_local(
            prepared.guiding.T_world_gripper,
            _tool(Held(prepared.tool, prepared.T_gripper_primary)),  # type: ignore[arg-type]
            np.asarray(prepared.demo.T_world_passive),
        )
        taller = (instance.passive.h - instance.passive.wall_m) - (demo.h - demo.wall_m)
        surface = demo.wall_m + CONTENTS_FRACTION * (demo.h - demo.wall_m)
        weight = np.clip((tip[:, 2] - surface) / (demo.h - surface), 0.0, 1.0)
        return np.asarray(max(taller, 0.0) * weight)

    def collision_repairs(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        candidate: Candidate,
        options: TransferOptions,
    ) -> list[Repair]:
        """For the first candidate only: the clearance lift of a taller wall; the tip's wander
        drawn towards the cavity's centre; then the whole scoop raised by a third and two
        thirds of the room left between the tip's lowest point and the contents' surface (a
        uniform lift of a pour's size would take the tip out of the contents)."""
        first = candidate.repair
        if first.lifted or first.pour_scale != 1.0:
            return []
        clearance = self.clearance_lift(prepared, instance, candidate.moved)
        repairs = [replace(first, lift_m=clearance)] if clearance.max() > 1e-3 else []
        scale = self.narrowing_scale(prepared, instance.passive)
        if scale < 1.0:
            repairs.append(replace(first, pour_scale=scale))
        passive = instance.passive
        tip = self._tip_local(
            candidate.moved.T_world_gripper,
            _tool(self.instance_held(prepared, instance)),
            np.asarray(instance.T_world_passive),
        )
        surface = passive.wall_m + options.checks.contents_fraction * (passive.h - passive.wall_m)
        room = surface - float(tip[:, 2].min())
        if room > 1e-3:
            repairs += [replace(first, lift_m=clearance + f * room) for f in (1.0 / 3.0, 2.0 / 3.0)]
        return repairs

    def task_repairs(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        candidate: Candidate,
        plan: Plan,
        options: TransferOptions,
    ) -> list[Repair]:
        """The tip misses the contents (a shallower passive leaves less room above the
        floor than the replay's error): once, its wander drawn towards the centre, and the
        poses in the passive lowered so that the tip's lowest point is half-way between
        :data:`TIP_FLOOR_CLEARANCE_M` above the floor and the contents' surface."""
        first = candidate.repair
        if first.pour_scale != 1.0 or np.min(first.lift_m) < 0.0:
            return []
        repairs = []
        scale = self.narrowing_scale(prepared, instance.passive)
        if scale < 1.0:
            repairs.append(replace(first, pour_scale=scale))
        checks = plan.checks
        assert isinstance(checks, ScoopChecks)
        passive = instance.passive
        surface = passive.wall_m + options.checks.contents_fraction * (passive.h - passive.wall_m)
        target = 0.5 * (passive.wall_m + TIP_FLOOR_CLEARANCE_M + surface)
        inside = inside_cavity(passive, checks.tip_passive[:, :2])
        if inside.any():
            drop = float(checks.tip_passive[inside, 2].min()) - target
            if drop > 1e-3:
                weight = self.narrowing_weights(prepared, options.checks)
                repairs.append(replace(first, lift_m=first.lift_m - drop * weight))
        return repairs

    def approach_check(
        self, instance: TaskInstance, held: Held, options: CheckOptions
    ) -> Callable[[np.ndarray], str | None]:
        tool = _tool(held)
        pairs: list[PairChecker] = []  # built on first use: most plans are never re-routed

        def check(T_world_gripper: np.ndarray) -> str | None:
            if float(np.min(T_world_gripper[:, 2, 3])) < options.table_z_m:
                return "the gripper goes below the table top"
            T_world_tool = T_world_gripper @ tool.T_gripper_tool
            dense, _ = swept_samples(
                T_world_tool,
                max_point_step_m=options.max_point_step_m,
                radius_m=tool.bounding_radius_m,
            )
            if not pairs:
                pairs.append(PairChecker(tool, instance.passive, instance.T_world_passive))
            if pairs[0].table_hits(dense, table_z=options.table_z_m).any():
                return "the tool goes into the table"
            if np.any(pairs[0].first_hits(dense)):
                return "the tool runs into the passive"
            return None

        return check

    def fill_report(
        self, report: PlanReport, checks: PathChecks, held: Held, options: CheckOptions
    ) -> PlanReport:
        assert isinstance(checks, ScoopChecks)
        tool = _tool(held)
        return replace(
            report,
            tool=tool.describe(),
            tool_estimated=tool.estimated,
            tip_enters=checks.tip_enters,
            tip_enter_index=checks.tip_enter_index,
            tip_depth_m=checks.tip_depth_m,
            carried_level=checks.carried_level,
            max_carry_tilt_deg=checks.max_carry_tilt_deg,
            level_tolerance_deg=checks.level_tolerance_deg,
        )

    # ------------------------------------------------------------------ words

    def refusal(self, report: PlanReport) -> list[str]:
        reasons = []
        if not report.collision_free:
            steps = report.colliding_steps
            where = f" from step {steps[0]}" if steps else ""
            reasons.append(
                f"the tool hits the passive's wall or bottom at {len(steps)} steps{where}"
            )
        if not report.table_collision_free:
            reasons.append("the tool goes into the table")
        if not report.tip_enters:
            reasons.append("its tip does not reach the contents through the opening")
        if not report.carried_level:
            reasons.append(_level_words(report))
        return reasons

    def failure_reasons(self, report: PlanReport) -> list[str]:
        reasons = []
        if not report.collision_free:
            n = len(report.colliding_steps)
            reasons.append(
                f"the tool hits the passive's wall or bottom ({n} of {report.path_steps} steps)"
            )
        if not report.table_collision_free:
            reasons.append("the tool goes into the table")
        if not report.tip_enters:
            reasons.append(
                "the tip never reaches the contents through the opening"
                + (
                    f" (at most {100 * report.tip_depth_m:.1f} cm below the rim)"
                    if report.tip_depth_m > 0.0
                    else ""
                )
            )
        if not report.carried_level:
            reasons.append(f"it would spill: {_level_words(report)}")
        return reasons

    # ------------------------------------------------------------------ internals

    @staticmethod
    def _tip_local(
        T_world_gripper: np.ndarray, tool: Tool, T_world_passive: np.ndarray
    ) -> np.ndarray:
        """The tip in the passive's frame along a tool path (M, 4, 4) → (M, 3) [m]."""
        tip_world = np.asarray(T_world_gripper) @ np.r_[tool.tip_gripper_m, 1.0]
        return np.asarray((tip_world @ invert(np.asarray(T_world_passive)).T)[:, :3])


def _lowest_below_tip(tool: Tool, R_world_tip: np.ndarray) -> np.ndarray:
    """The lowest point of the tool's bowl relative to its tip's height, with the tip frame
    at each orientation (K, 3, 3) → (K,) [m] (≤ 0). The bowl only: it is what goes down into
    the cavity; the handle rises out of it towards the gripper."""
    vertices = tool.bowl.cup_mesh_arrays(48)[0] - tool.T_tool_tip[:3, 3]  # about the tip
    in_tip = vertices @ tool.T_tool_tip[:3, :3]  # the tip frame's axes are the tool's
    z = np.einsum("kj,vj->kv", np.asarray(R_world_tip)[:, 2, :], in_tip)
    return np.asarray(np.minimum(z.min(axis=1), 0.0))


def _level_words(report: PlanReport) -> str:
    if report.tip_enters and report.max_carry_tilt_deg > report.level_tolerance_deg:
        return (
            f"the bowl tilts {report.max_carry_tilt_deg:.0f}° while carried out "
            f"(level within {report.level_tolerance_deg:.0f}°)"
        )
    if report.tip_enters:
        return "the tool is never lifted out of the passive"
    return "nothing is carried out of the passive"


SCOOP = ScoopRules()
