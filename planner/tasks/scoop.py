"""Scooping (the paper's second task): the tip of a held tool into the passive's contents.

C-frames. On the tool: its tip (the paper: "the tip of the spoon"), the bowl's rim point
farthest from the handle (:attr:`~planner.tools.Tool.T_tool_tip`), the same for the
demonstration and a new instance. On the passive: the **bottom centre of its cavity** (on the
inner floor, z up, x towards the tip's start position as the paper's ``Cs`` points towards
``Cr``): the scoop's depth is kept relative to the floor, so the tip reaches the contents of
a shallower or deeper passive alike; a taller wall is cleared by the candidate search's lift
(:meth:`ScoopRules.clearance_lift`).

Checks of a path, each reported (:class:`ScoopChecks`, :class:`~planner.transfer.PlanReport`):
the tip enters the contents, the tool clears the walls and bottom, the bowl is carried
level, the tool clears the table (:mod:`planner.tasks.scoop_checks`). When ``task.json``
gives no tool (the lab's recordings), :func:`estimate_tool` estimates one
(:mod:`planner.tasks.scoop_tool`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import pinocchio as pin

from planner.cframes import DemoCFrames, LipCandidate, frame_from_x
from planner.checks import CheckOptions, PathChecks
from planner.collision import PairChecker, swept_samples
from planner.containers import Container
from planner.defaults import CONTENTS_FRACTION
from planner.demonstration import Demonstration
from planner.errors import NotAScoopError, WrongTaskError
from planner.robot import BaxterLeftArm
from planner.se3 import invert
from planner.tasks import TaskKind
from planner.tasks.base import Held, TaskRules, wander_scale
from planner.tasks.scoop_checks import CARRY_MARGIN_M, ScoopChecks, check_scoop, inside_cavity
from planner.tasks.scoop_tool import ESTIMATE_BOWL_PRESET, TIP_FLOOR_CLEARANCE_M, estimate_tool
from planner.tools import Tool, held_like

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

# The narrowed scoop keeps the tip within this fraction of the cavity's inscribed radius.
SCOOP_FIT_FRACTION = 0.6


def _tool(held: Held) -> Tool:
    assert isinstance(held.body, Tool), "a scoop holds a tool"
    return held.body


def cavity_cframe(passive: Container, towards_local: np.ndarray) -> np.ndarray:
    """``Cs`` of a scoop in the passive's base frame (4, 4): the bottom centre of the cavity,
    z up, x towards ``towards_local`` (3,) (the tip's start, in the passive's frame)."""
    origin = np.array([0.0, 0.0, passive.wall_m])
    direction = np.asarray(towards_local, dtype=float) - origin
    if float(np.hypot(direction[0], direction[1])) < 1e-9:
        direction = np.array([1.0, 0.0, 0.0])
    return frame_from_x(origin, direction)


@dataclass(frozen=True)
class ScoopRules(TaskRules):
    """The rules of scooping. No approach poses: the first guiding pose is where the tool
    starts down into the passive; its approach is vetted by :meth:`approach_check`
    (re-routed) and the checks (clearances)."""

    kind: TaskKind = TaskKind.SCOOP
    wrong_task: ClassVar[type[WrongTaskError]] = NotAScoopError
    held_words: ClassVar[str] = "the tool"
    hit_words: ClassVar[str] = "the passive's wall or bottom"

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

    # ------------------------------------------------------------------ the new instance

    def instance_held(self, prepared: PreparedDemonstration, instance: TaskInstance) -> Held:
        """The instance's tool, or the demonstration's. One given with the default grip
        (a preset; no grip declared) is held as the demonstration holds its tool
        (:func:`~planner.tools.held_like`): the default grip is the pours' start's, which
        holds the bowl on its side at the lab's scoops' start."""
        assert prepared.tool is not None, "a prepared scoop has its tool"
        tool = instance.tool or prepared.tool
        if instance.tool is not None and tool.has_default_grip:
            tool = held_like(tool, prepared.tool)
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
        to the tip as nearly as it can (the lips' "demonstration" rule, for tools). When the
        new tool's handle would run into the new rim at the demonstrated tilt, the tip turned
        to raise it (:meth:`_raised_tip`): first with the candidate search, last without."""
        tool = _tool(self.instance_held(prepared, instance))
        own = LipCandidate(tool.T_tool_tip, f"tip of the {tool.shape.value}", 0.0)
        # Tried first by the candidate search (the tip is predicted to hit), after the tip
        # without it: the paper's planner plans the tip.
        raised = self._raised_tip(prepared, instance, tool, options.checks)
        first, last = (raised, []) if options.candidate_search else ([], raised)
        # θ maximising trace(R_E_Cr^dᵀ · R_E_tip^n · Rz(θ)): M = R_E_Cr^dᵀ R_E_tip^n,
        # trace(M Rz(θ)) = (M00 + M11) cos θ + (M01 − M10) sin θ + M22.
        R_demo = (prepared.T_gripper_primary @ prepared.cframes.T_primary_cframe)[:3, :3]
        M = R_demo.T @ tool.T_gripper_tip[:3, :3]
        turn = float(np.arctan2(M[0, 1] - M[1, 0], M[0, 0] + M[1, 1]))
        if abs(turn) < np.radians(1.0):
            return [*first, own, *last]
        c, s = np.cos(turn), np.sin(turn)
        T = tool.T_tool_tip.copy()
        T[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        label = f"tip of the {tool.shape.value}, turned {np.degrees(turn):.0f}° to keep the grip"
        return [*first, own, LipCandidate(T, label, float(np.degrees(turn))), *last]

    def _raised_tip(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        tool: Tool,
        options: CheckOptions,
    ) -> list[LipCandidate]:
        """A handle longer than the way out of the new cavity, at the demonstrated tilt, runs
        into its rim (a long spoon in a tall narrow passive): the tip frame turned about the
        tip so that the tool rises by the angle the handle lacks at the deepest point to pass
        :data:`~planner.tasks.scoop_tool.TIP_FLOOR_CLEARANCE_M` over the rim — at most what
        the carry's level tolerance leaves over the demonstrated carry's tilt (the turn holds
        for the whole path). None when the handle already clears it."""
        deepest = _deepest_dip(prepared)
        recorded = prepared.recorded
        if deepest is None or tool.handle_length_m == 0.0 or not isinstance(recorded, ScoopChecks):
            return []
        demo, new = prepared.demo.task.passive, instance.passive
        R = deepest[:3, :3]
        handle = -R[:, 0]  # from the tip along the handle, world
        flat = np.array([handle[0], handle[1], 0.0])
        if float(np.linalg.norm(flat)) < 1e-6:
            return []  # the handle stands vertical: it cannot go higher
        flat /= np.linalg.norm(flat)
        # the tip in the new cavity's frame at that point, heading as the demonstration's
        T_W_Bs = np.asarray(prepared.demo.T_world_passive)
        tip = (invert(T_W_Bs) @ deepest[:, 3])[:3]
        height = tip[2] - demo.wall_m + new.wall_m + self.dip_height(prepared, instance)
        ray = invert(T_W_Bs)[:3, :3] @ flat
        ring = new.rim_polyline(256)
        along = ring @ ray[:2] - float(tip[:2] @ ray[:2])
        across = np.abs(ring @ np.array([-ray[1], ray[0]]) - float(tip[:2] @ [-ray[1], ray[0]]))
        out = along[across <= 0.5 * tool.handle_width_m + 0.005]
        reach = float(out.max()) if len(out) else float(new.rim_radius_m)
        if reach <= 0.0 or reach >= tool.length_m:
            return []
        rise = new.h + 0.5 * tool.handle_width_m + TIP_FLOOR_CLEARANCE_M - height
        needed = np.arctan2(rise, reach) - np.arcsin(np.clip(handle[2], -1.0, 1.0))
        room = np.radians(options.level_tolerance_deg - recorded.max_carry_tilt_deg)
        angle = float(min(needed, room))
        if angle < np.radians(1.0):
            return []
        axis = invert(deepest)[:3, :3] @ np.cross(flat, [0.0, 0.0, 1.0])  # in the tip frame
        T = tool.T_tool_tip.copy()
        T[:3, :3] = T[:3, :3] @ pin.exp3(-angle * axis / np.linalg.norm(axis))
        label = (
            f"tip of the {tool.shape.value}, handle raised {np.degrees(angle):.0f}° over the rim"
        )
        return [LipCandidate(T, label, 0.0)]

    def passive_cframe(
        self,
        prepared: PreparedDemonstration,
        instance: TaskInstance,
        held_cframe_world0: np.ndarray,
        same_passive: bool,
    ) -> np.ndarray:
        """The cavity's bottom centre (:func:`cavity_cframe`), raised or lowered by
        :meth:`dip_height` so the dip keeps its depth in proportion and the new tool clears
        the floor, and moved by :meth:`bowl_shift` so the new tool's bowl dips where the
        demonstrated one did (none of it for the demonstration's own passive and tool)."""
        T_W_Bs = np.asarray(instance.T_world_passive)
        towards = (invert(T_W_Bs) @ np.r_[held_cframe_world0, 1.0])[:3]
        T = cavity_cframe(instance.passive, towards)
        T[:3, 3] += T[:3, :3] @ self.bowl_shift(prepared, instance)
        T[2, 3] += self.dip_height(prepared, instance)
        return T

    def bowl_shift(self, prepared: PreparedDemonstration, instance: TaskInstance) -> np.ndarray:
        """Horizontal move of the dip in the passive C-frame (3,) [m] (z 0) that puts the new
        tool's bowl centre where the demonstrated bowl's centre was at the deepest point.

        The tip is the bowl's front rim point, so a bigger bowl than the demonstration's
        reaches farther behind its tip: kept on the tip's path, a ladle's or a mug's back
        goes into the wall while the demonstrated spoon's stayed clear of it. With ``R`` the
        tip's orientation there and ``c = (−a, 0, −h/2)`` a bowl's centre in its tip frame,
        the tip moves by the horizontal part of ``R (cᵈ − cⁿ)`` (the tip's own frame: a tip
        turned about the bowl's axis is not accounted for)."""
        deepest = _deepest_dip(prepared)
        if deepest is None:
            return np.zeros(3)
        demo_tool = prepared.tool
        assert demo_tool is not None, "a prepared scoop has its tool"
        tool = _tool(self.instance_held(prepared, instance))
        R_world_tip = deepest[:3, :3]
        move = R_world_tip @ (_bowl_centre_from_tip(demo_tool) - _bowl_centre_from_tip(tool))
        T_W_Cs = np.asarray(prepared.demo.T_world_passive) @ prepared.cframes.T_passive_cframe
        local = T_W_Cs[:3, :3].T @ move
        return np.array([local[0], local[1], 0.0])

    def dip_height(self, prepared: PreparedDemonstration, instance: TaskInstance) -> float:
        """How far above the demonstrated height over the floor the tip's deepest point
        goes in the new passive [m] (negative: below it).

        With ``h0`` the demonstration's deepest tip over its cavity floor and ``D`` a
        cavity's depth (rim to floor), the tip's deepest point goes to the larger of

        * ``h0 · Dⁿ / Dᵈ`` — the dip's height over the floor scaled with the cavity's depth,
          so a shallow passive's contents (half its cavity) are still reached;
        * what keeps the new tool's lowest point (its bowl's mesh, at the demonstrated tip
          orientations) no lower over the floor than ``c``, the demonstration tool's least
          clearance in the cavity scaled down (never up) with the depth, at the poses with
          the tip in the contents (:meth:`_floor_needs`): a deep bowl tilted on its side
          hangs below its tip. The poses going in and coming out, held more upright, are
          raised on their own instead (:meth:`pose_lifts`), so the dip keeps its depth.
        """
        needs = self._floor_needs(prepared, instance)
        if needs is None:
            return 0.0
        h0, scaled, need, in_contents = needs
        return max(scaled - h0, float(need[in_contents].max()))

    def pose_lifts(self, prepared: PreparedDemonstration, instance: TaskInstance) -> np.ndarray:
        """Per guiding pose, the lift [m] (K,) that keeps the new tool's lowest point ``c``
        over the floor (:meth:`dip_height`) at the poses with the tip in the cavity above
        the contents (going in, coming out), beyond what the dip's own height gives."""
        lifts = np.zeros(len(prepared.guiding.T_world_gripper))
        needs = self._floor_needs(prepared, instance)
        if needs is not None:
            lifts = np.maximum(needs[2] - self.dip_height(prepared, instance), 0.0)
        return lifts

    def _floor_needs(
        self, prepared: PreparedDemonstration, instance: TaskInstance
    ) -> tuple[float, float, np.ndarray, np.ndarray] | None:
        """``h0``, ``h0 · Dⁿ / Dᵈ`` [m] (:meth:`dip_height`), per guiding pose the rise the
        new tool needs to keep ``c`` over the floor (K,) [m] (−inf where the tip is not in
        the cavity below its rim), and the poses with the tip in the contents (K,) bool
        (the deepest always); ``None`` when the tip never goes below the rim inside it."""
        demo_tool = prepared.tool
        tool = _tool(self.instance_held(prepared, instance))
        assert demo_tool is not None, "a prepared scoop has its tool"
        demo, new = prepared.demo.task.passive, instance.passive
        T_W_E = np.asarray(prepared.guiding.T_world_gripper)
        T_W_tip = T_W_E @ demo_tool.T_gripper_tip
        tip = (T_W_tip[:, :, 3] @ invert(np.asarray(prepared.demo.T_world_passive)).T)[:, :3]
        rows = inside_cavity(demo, tip[:, :2]) & (tip[:, 2] < demo.h)
        if not rows.any():
            return None
        over_floor = tip[:, 2] - demo.wall_m
        h0 = float(over_floor[rows].min())
        depth_ratio = (new.h - new.wall_m) / (demo.h - demo.wall_m)
        R = T_W_tip[rows, :3, :3]
        clearance = float(np.min(over_floor[rows] + _lowest_below_tip(demo_tool, R)))
        c = max(clearance, 0.0) * min(1.0, depth_ratio)
        need = np.full(len(tip), -np.inf)
        need[rows] = c - (over_floor[rows] + _lowest_below_tip(tool, R))
        surface = max(CONTENTS_FRACTION * (demo.h - demo.wall_m), h0)
        return h0, h0 * depth_ratio, need, rows & (over_floor <= surface)

    def instance_variants(
        self, prepared: PreparedDemonstration, instance: TaskInstance
    ) -> list[TaskInstance]:
        """A tool given with the default grip: held as the demonstration holds its tool
        (:meth:`instance_held`), then in its own default grip — neither wins everywhere
        (the arm's joint limits meet one or the other depending on where the passive
        stands). One variant when the two grips are the same."""
        tool = instance.tool
        if tool is None or not tool.has_default_grip:
            return [instance]
        own = replace(instance, tool=replace(tool, grip_declared=True))
        held = self.instance_held(prepared, instance).T_gripper_held
        if np.allclose(held, tool.T_gripper_tool, atol=1e-9):
            return [instance]  # the demonstration holds its tool in the default grip too
        return [instance, own]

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
        return wander_scale(prepared, passive.cavity_polyline, SCOOP_FIT_FRACTION)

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

    def task_refusal(self, report: PlanReport) -> list[str]:
        reasons = []
        if not report.tip_enters:
            reasons.append("its tip does not reach the contents through the opening")
        if not report.carried_level:
            reasons.append(_level_words(report))
        return reasons

    def task_failures(self, report: PlanReport) -> list[str]:
        reasons = []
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


def _deepest_dip(prepared: PreparedDemonstration) -> np.ndarray | None:
    """The demonstrated tip's pose (4, 4) at the guiding pose where it is deepest in the
    cavity, or ``None`` when it never goes below the rim inside it."""
    tool = prepared.tool
    assert tool is not None, "a prepared scoop has its tool"
    passive = prepared.demo.task.passive
    T_W_tip = np.asarray(prepared.guiding.T_world_gripper) @ tool.T_gripper_tip
    tip = (T_W_tip[:, :, 3] @ invert(np.asarray(prepared.demo.T_world_passive)).T)[:, :3]
    rows = np.flatnonzero(inside_cavity(passive, tip[:, :2]) & (tip[:, 2] < passive.h))
    if len(rows) == 0:
        return None
    return np.asarray(T_W_tip[rows[np.argmin(tip[rows, 2])]])


def _bowl_centre_from_tip(tool: Tool) -> np.ndarray:
    """The centre of the tool's bowl (half its depth on its axis) in the tip frame (3,) [m]:
    ``(−a, 0, −h/2)`` (the tip frame's axes are the tool's)."""
    return np.array([-tool.bowl.a, 0.0, -0.5 * tool.bowl.h])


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
