"""Which task a recording shows: a pour or a scoop, from the recorded path relative to the
passive, with the evidence in words for people.

The held object is the declared tool when ``task.json`` names one, else the demonstration's
primary container held with its grasp (the lab's recordings declare nothing: the soup can
with the reference grasp stands in for whatever was held). The signatures are read off the
geometry of the passive and of a pouring container, not fitted to recordings:

* **scoop** — the held object goes below the passive's rim inside its opening, by at least
  :func:`scoop_depth_m` (half the cavity's depth, at most :data:`SCOOP_DEPTH_M`): that is
  where contents are, and a pouring container never goes there. Or, when no tool is declared:
  the held container starts tilted past the pouring threshold — it cannot be a container
  carried full to pour, so something else is held — and the gripper comes within one cavity
  depth of the passive's opening (a tool that long reaches the contents).
* **pour** — the held container starts upright (below the pouring threshold), stays above the
  rim inside the opening (it may overhang into it by at most :func:`pour_dip_m`: a quarter of
  the cavity's depth, at most :data:`POUR_DIP_M`), and tilts past the pouring threshold with
  its lowest rim point (the lip) over the opening or within
  :data:`~planner.pour_check.LIP_NEAR_OPENING_M` of it.

A dip between the two limits, or a held container that starts tilted and never comes near
the opening, is ambiguous: the recording says so and asks for the task to be declared. A
recording with neither signature (no dip, no tilt) is taken as a pour, whose own
checks then say why it does not pour (:func:`planner.pour_check.pour_warnings`). A declared
task overrides the detection; a pour declared for a recording with the scoop's dip is kept
with a warning (and planning it is refused unless forced, as for a recording that does not
pour). A scoop declared for a recording with a pour's signature is not contradicted: a tool
longer than the held container reaches the contents while the hand stays high.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.containers import Container
from planner.defaults import TILT_THRESHOLD_DEG
from planner.demonstration import Demonstration
from planner.pour_check import LIP_NEAR_OPENING_M
from planner.se3 import axis_tilt_rad, invert
from planner.tasks import TaskKind

__all__ = [
    "POUR_DIP_M",
    "SCOOP_DEPTH_M",
    "HeldDepth",
    "TaskRecognition",
    "held_depth",
    "pour_dip_m",
    "recognise_task",
    "scoop_depth_m",
]

SCOOP_DEPTH_M = 0.02  # a scoop goes at least this far below the rim (or half the cavity) [m]
POUR_DIP_M = 0.01  # a pouring container overhangs the rim by at most this (or ¼ cavity) [m]
_OUTLINE_POINTS = 64  # per ring of a held container's outline


def scoop_depth_m(passive: Container) -> float:
    """Depth below the rim that counts as reaching the contents [m]."""
    return min(SCOOP_DEPTH_M, 0.5 * (passive.h - passive.wall_m))


def pour_dip_m(passive: Container) -> float:
    """Largest dip below the rim that a pour's held container may make [m]."""
    return min(POUR_DIP_M, 0.25 * (passive.h - passive.wall_m))


@dataclass(frozen=True)
class TaskRecognition:
    """What task a recording shows, and why.

    Attributes:
        kind: The task planned (declared, else detected; a pour when nothing says scoop).
        declared: ``kind`` comes from ``task.json`` or the caller (``--task``, the API), not
            from the recording.
        evidence: What the recording does, one sentence for people.
        ambiguous: The recording does not say which task it is; declare it.
        detected: What the recording alone shows (``None`` when ambiguous).
        warning: A declared kind that contradicts the recording, or the request to declare
            an ambiguous one; empty otherwise.
    """

    kind: TaskKind
    declared: bool
    evidence: str
    ambiguous: bool = False
    detected: TaskKind | None = None
    warning: str = ""

    def describe(self, with_warning: bool = True) -> str:
        """``scoop (detected: …)`` or ``pour (declared; the recording: …)`` for people, and
        the warning if any (``with_warning``)."""
        if self.declared:
            text = f"{self.kind.value} (declared; the recording: {self.evidence})"
        elif self.ambiguous:
            text = f"unclear ({self.evidence})"
        else:
            text = f"{self.kind.value} (detected: {self.evidence})"
        return text + (f" — WARNING: {self.warning}" if self.warning and with_warning else "")


@dataclass(frozen=True)
class HeldDepth:
    """How far the held object goes below the passive's rim inside its opening.

    Attributes:
        depth_m: Largest depth below the rim plane of a held point over the opening [m]
            (negative: it stays that far above the rim).
        row: Recording row where it is largest.
        tilt_deg: Tilt of the held object's axis from vertical at each row (N,) [deg].
        lip_gap_m: Per row, horizontal distance of the held object's lowest rim point from
            the opening (0 inside it) (N,) [m].
    """

    depth_m: float
    row: int
    tilt_deg: np.ndarray
    lip_gap_m: np.ndarray


def held_depth(
    T_world_held: np.ndarray,
    points_held: np.ndarray,
    rim_held: np.ndarray,
    passive: Container,
    T_world_passive: np.ndarray,
) -> HeldDepth:
    """:class:`HeldDepth` of a held object's path (N, 4, 4).

    Args:
        points_held: Points of the held object in its own frame (P, 3) [m] (its outline).
        rim_held: Its rim (the lip candidates) in its own frame (R, 3) [m].
    """
    T_passive_world = invert(np.asarray(T_world_passive, dtype=float))
    T = T_passive_world[None] @ np.asarray(T_world_held, dtype=float)  # held in passive frame
    local = np.einsum("nij,pj->npi", T[:, :3, :3], points_held) + T[:, None, :3, 3]
    inside = np.asarray(passive.inside_opening(local[..., :2]), dtype=bool)
    depth = np.where(inside, passive.h - local[..., 2], -np.inf).max(axis=1)
    row = int(np.argmax(depth))
    rim = np.einsum("nij,pj->npi", T[:, :3, :3], rim_held) + T[:, None, :3, 3]
    lowest = rim[np.arange(len(rim)), np.argmin(rim[..., 2], axis=1), :2]
    ring = passive.rim_polyline(256)
    gap = np.linalg.norm(lowest[:, None, :] - ring[None], axis=2).min(axis=1)
    gap = np.where(np.asarray(passive.inside_opening(lowest), dtype=bool), 0.0, gap)
    return HeldDepth(
        depth_m=float(depth[row]) if math.isfinite(depth[row]) else -math.inf,
        row=row,
        tilt_deg=np.degrees(axis_tilt_rad(np.asarray(T_world_held))),
        lip_gap_m=gap,
    )


def recognise_task(
    demo: Demonstration,
    T_world_gripper: np.ndarray,
    T_gripper_held: np.ndarray | None = None,
    points_held: np.ndarray | None = None,
    rim_held: np.ndarray | None = None,
    declared: TaskKind | str | None = None,
    tilt_threshold_deg: float = TILT_THRESHOLD_DEG,
) -> TaskRecognition:
    """Recognise the task of a recording from its tool path (N, 4, 4).

    Args:
        demo: The demonstration (its passive, pose, recording times, declared task).
        T_gripper_held: The held object's frame in the gripper (4, 4); default the declared
            tool's, else the demonstration's primary with its grasp.
        points_held: The held object's outline in its frame (P, 3); default the tool's mesh
            or the primary's outline.
        rim_held: Its rim in its frame (R, 3); default the tool's tip or the primary's rim.
        declared: The caller's declaration, overriding ``task.json``'s ``"task"``.
        tilt_threshold_deg: Tilt at which contents pour [deg].
    """
    task = demo.task
    if task.tool is not None:  # the declared tool: its mesh, its tip as the "lip"
        T_gripper_held = task.tool.T_gripper_tool if T_gripper_held is None else T_gripper_held
        points_held = task.tool.mesh_arrays()[0] if points_held is None else points_held
        rim_held = task.tool.T_tool_tip[None, :3, 3] if rim_held is None else rim_held
    if T_gripper_held is None:
        T_gripper_held = task.grasp.T_gripper_base(task.primary)
    if points_held is None:
        points_held = task.primary.outline_points(_OUTLINE_POINTS)
    if rim_held is None:
        ring = task.primary.rim_polyline(_OUTLINE_POINTS)
        rim_held = np.c_[ring, np.full(len(ring), task.primary.h)]
    passive = task.passive
    T_world_held = np.asarray(T_world_gripper) @ T_gripper_held
    found = held_depth(T_world_held, points_held, rim_held, passive, demo.T_world_passive)
    time_s = np.asarray(demo.recording.time_s, dtype=float)
    t = time_s - time_s[0]

    scoop_limit, pour_limit = scoop_depth_m(passive), pour_dip_m(passive)
    tilted = found.tilt_deg >= tilt_threshold_deg
    over = tilted & (found.lip_gap_m <= LIP_NEAR_OPENING_M)
    starts_tilted = bool(tilted[0]) and task.tool is None
    gap, gap_row, rise = _gripper_gap(np.asarray(T_world_gripper), passive, demo.T_world_passive)
    cavity = passive.h - passive.wall_m
    if found.depth_m >= scoop_limit:
        detected: TaskKind | None = TaskKind.SCOOP
        evidence = (
            f"the held tool went {100 * found.depth_m:.1f} cm below the passive's rim inside "
            f"its opening at {t[found.row]:.1f} s (a scoop reaches {100 * scoop_limit:.1f} cm)"
        )
    elif starts_tilted and gap <= cavity:
        detected = TaskKind.SCOOP
        where = (
            f"down to {100 * abs(rise):.1f} cm {'below' if rise < 0 else 'above'} the "
            "passive's rim over its opening"
            if gap == 0.0
            else f"within {100 * gap:.1f} cm of the passive's opening"
        )
        evidence = (
            f"the held object starts tilted {found.tilt_deg[0]:.0f}°, so it is no container "
            f"carried full to pour, and the gripper comes {where} at {t[gap_row]:.1f} s (a "
            f"tool {100 * cavity:.1f} cm long reaches the passive's floor from there)"
        )
    elif starts_tilted:
        detected = None
        evidence = (
            f"the held object starts tilted {found.tilt_deg[0]:.0f}°, so it is no container "
            f"carried full to pour, but the gripper stays {100 * gap:.1f} cm from the "
            "passive's opening"
        )
    elif found.depth_m <= pour_limit:
        detected = TaskKind.POUR
        above = (
            f"it stays {100 * -found.depth_m:.1f} cm above the passive's rim over its opening"
            if math.isfinite(found.depth_m) and found.depth_m <= 0.0
            else (
                f"it dips only {100 * found.depth_m:.1f} cm below the passive's rim"
                if math.isfinite(found.depth_m)
                else "it never passes over the passive's opening"
            )
        )
        if over.any():
            i = int(np.flatnonzero(over)[np.argmax(found.tilt_deg[over])])
            where = "over the opening" if found.lip_gap_m[i] == 0.0 else "beside the opening"
            evidence = (
                f"tilted {found.tilt_deg[i]:.0f}° with the lip {where} at {t[i]:.1f} s; {above}"
            )
        else:
            evidence = f"{above}, and it never tilts past {tilt_threshold_deg:g}° near it"
    else:
        detected = None
        evidence = (
            f"the held object dips {100 * found.depth_m:.1f} cm below the passive's rim at "
            f"{t[found.row]:.1f} s: more than a pour's lip overhangs ({100 * pour_limit:.1f} "
            f"cm), less than a scoop reaches ({100 * scoop_limit:.1f} cm)"
        )

    kind_declared = TaskKind.parse(declared) if declared is not None else task.kind
    if kind_declared is not None:
        warning = ""
        # Only a dip into the contents rules a task out (a pour never goes there); a pour's
        # signature does not rule out a scoop with a tool longer than the held container.
        if detected is TaskKind.SCOOP and kind_declared is not TaskKind.SCOOP:
            warning = (
                f"declared a {kind_declared.value}, but the recording looks like a "
                f"{detected.value}: {evidence}"
            )
        return TaskRecognition(kind_declared, True, evidence, False, detected, warning)
    if detected is None:
        warning = (
            "the recording does not show whether it pours or scoops; declare the task "
            '("task": "pour" or "scoop" in task.json, or --task)'
        )
        return TaskRecognition(TaskKind.POUR, False, evidence, True, None, warning)
    return TaskRecognition(detected, False, evidence, False, detected)


def _gripper_gap(
    T_world_gripper: np.ndarray, passive: Container, T_world_passive: np.ndarray
) -> tuple[float, int, float]:
    """Least distance of the gripper's origin from the passive's opening (the rim plane's
    region inside the rim) over a path (N, 4, 4) [m], the row where it is least (the lowest
    such row when it is 0), and the gripper's height above the rim there [m]."""
    local = (T_world_gripper[:, :, 3] @ invert(np.asarray(T_world_passive)).T)[:, :3]
    ring = passive.rim_polyline(256)
    inside = np.asarray(passive.inside_opening(local[:, :2]), dtype=bool)
    sideways = np.linalg.norm(local[:, None, :2] - ring[None], axis=2).min(axis=1)
    sideways = np.where(inside, 0.0, sideways)
    above = np.maximum(local[:, 2] - passive.h, 0.0)
    gap = np.hypot(sideways, above)
    row = int(np.argmin(gap))
    if gap[row] == 0.0:
        zero = np.flatnonzero(gap == 0.0)
        row = int(zero[np.argmin(local[zero, 2])])
    return float(gap[row]), row, float(local[row, 2] - passive.h)
