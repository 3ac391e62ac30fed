"""How well a recording is likely to transfer, and why: a small probe of transfers, graded.

The probe plans the recording with the default planner (C-frames, the candidate search) onto

* its own objects at its recorded pose (the identity transfer),
* its own objects at :data:`MOVED_CELLS` of the lab's 4 × 4 grid over the passive's
  workspace (the region centres of its ``config.json``: the four corners and two inner ones),
  the passive turned as recorded,
* its own objects scaled by each of :data:`RESIZE_FACTORS` (every size of both containers; a
  scoop keeps its tool) at the recorded pose and at the workspace's centre,

:data:`PROBE_COUNT` plans in all, and grades the share that passes every check of its task
(:attr:`~planner.transfer.PlanReport.passed`): :attr:`Grade.GOOD` from :data:`GOOD_SHARE`,
:attr:`Grade.FAIR` from :data:`FAIR_SHARE`, else :attr:`Grade.POOR`. The reasons are the
failed probes' words for people (:func:`planner.explain.failure_reasons`), grouped and
counted, most frequent first, then the segmentation's (very few guiding poses). A recording
that does not look like its task is refused by the planner: it grades poor with its warnings
and no probe runs.

Cost: a plan costs about as many tracker iterations as the recording's replay (~100 for the
shipped and the real recordings, ~50–90 µs each with the checks): one that passes at once
takes ~5–10 ms of CPU, one that fails tries every candidate (~10–30 ms). The probe of the
shipped and real recordings takes 0.05–0.2 s of CPU (:attr:`RecordingQuality.probe_time_s`,
this thread's CPU time). A recording whose replay needs more than
:data:`MAX_PROBE_REPLAY_ITERATIONS` (a jerky or very long one: its plans are that much
slower) is not probed: :attr:`Grade.UNGRADED`, with the reason.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Any

import numpy as np

from planner.containers import MAX_SIZE_M, MIN_SIZE_M, Container
from planner.errors import PlannerError, parse_choice
from planner.explain import failure_reasons
from planner.feasibility import grid_positions
from planner.robot import BaxterLeftArm, load_left_arm
from planner.transfer import (
    Method,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
)

__all__ = [
    "FAIR_SHARE",
    "FEW_GUIDING_POSES",
    "GOOD_SHARE",
    "MAX_PROBE_REPLAY_ITERATIONS",
    "MOVED_CELLS",
    "PROBE_COUNT",
    "RESIZE_FACTORS",
    "Grade",
    "Probe",
    "ProbeGroup",
    "ProbeOutcome",
    "RecordingQuality",
    "probe_instances",
    "recording_quality",
]

# Cells (ix, iy) of the lab's 4 × 4 grid over the passive's workspace (x fastest).
MOVED_CELLS = ((0, 0), (3, 0), (0, 3), (3, 3), (1, 1), (2, 2))
RESIZE_FACTORS = (0.8, 1.25)
PROBE_COUNT = 1 + len(MOVED_CELLS) + 2 * len(RESIZE_FACTORS)
# Pass shares of the grades. On 29 real pours the 28-transfer robustness bench passes 22–28
# (≥ 79 %) for most recordings and 2–5 (≤ 18 %) for the few that barely transfer.
GOOD_SHARE = 0.75
FAIR_SHARE = 0.4
# The probe's plans each cost about the replay's iterations: past this many, PROBE_COUNT plans
# would take over ~1 s of CPU, so the recording is not probed (10× the shipped ones' ~100).
MAX_PROBE_REPLAY_ITERATIONS = 1000
# At most this many transferred guiding poses: the transfer has little of the person's
# motion to follow (ScLERP between them is a straight screw).
FEW_GUIDING_POSES = 2


class Grade(StrEnum):
    """How well a recording is likely to transfer."""

    GOOD = "good"
    FAIR = "fair"
    POOR = "poor"
    UNGRADED = "ungraded"  # too costly to probe (MAX_PROBE_REPLAY_ITERATIONS)

    @classmethod
    def parse(cls, value: Grade | str) -> Grade:
        return parse_choice(cls, value, "grade")


class ProbeGroup(StrEnum):
    """What a probe changes from the recording."""

    RECORDED = "recorded"  # nothing: the identity transfer
    MOVED = "moved"  # the passive's position
    RESIZED = "resized"  # the containers' sizes


@dataclass(frozen=True)
class Probe:
    """One probe transfer.

    Attributes:
        group: What it changes from the recording.
        label: For people (``"bowl at (0.752, -0.109) m"``).
        primary: Held container.
        passive: Receiving container.
        T_world_passive: Passive's base frame (4, 4).
    """

    group: ProbeGroup
    label: str
    primary: Container
    passive: Container
    T_world_passive: np.ndarray


@dataclass(frozen=True)
class ProbeOutcome:
    """A planned probe.

    Attributes:
        group: What it changes from the recording.
        label: For people.
        passed: Every check of its task passed.
        reason: Its first failure for people; empty when it passed.
    """

    group: ProbeGroup
    label: str
    passed: bool
    reason: str = ""


@dataclass(frozen=True)
class RecordingQuality:
    """The grade of a recording (module docstring).

    Attributes:
        grade: Good, fair or poor (or ungraded: too costly to probe).
        passed: Probe transfers that passed every check.
        probes: Probe transfers planned (0 when the planner refuses the recording).
        reasons: Why, for people, most important first (empty when nothing failed).
        probe_time_s: CPU time of the probe in the thread that ran it [s].
        outcomes: Each probe, in order.
    """

    grade: Grade
    passed: int
    probes: int
    reasons: tuple[str, ...]
    probe_time_s: float
    outcomes: tuple[ProbeOutcome, ...] = ()

    @property
    def pass_share(self) -> float:
        """Share of the probes that passed (0 when none ran)."""
        return self.passed / self.probes if self.probes else 0.0

    @property
    def summary(self) -> str:
        """One line for people: the grade, the count and the first reason."""
        if not self.probes:  # refused by the planner: the reason is the whole story
            return f"{self.grade.value}: {self.reasons[0] if self.reasons else 'no probe ran'}"
        head = f"{self.grade.value}: {self.passed} of {self.probes} probe transfers pass"
        return f"{head}; {self.reasons[0]}" if self.reasons else head

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (read back by :meth:`from_dict`)."""
        return {
            "grade": self.grade.value,
            "passed": self.passed,
            "probes": self.probes,
            "reasons": list(self.reasons),
            "probe_time_s": self.probe_time_s,
            "outcomes": [
                {"group": o.group.value, "label": o.label, "passed": o.passed, "reason": o.reason}
                for o in self.outcomes
            ],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RecordingQuality:
        """The quality :meth:`to_dict` wrote.

        Raises:
            KeyError, TypeError, ValueError: Not such a dict.
        """
        return cls(
            grade=Grade.parse(data["grade"]),
            passed=int(data["passed"]),
            probes=int(data["probes"]),
            reasons=tuple(str(r) for r in data["reasons"]),
            probe_time_s=float(data["probe_time_s"]),
            outcomes=tuple(
                ProbeOutcome(
                    ProbeGroup(o["group"]), str(o["label"]), bool(o["passed"]), str(o["reason"])
                )
                for o in data["outcomes"]
            ),
        )


def _scaled(c: Container, factor: float) -> Container:
    def size(v: float) -> float:
        return min(max(v * factor, MIN_SIZE_M), MAX_SIZE_M)

    return replace(c, a=size(c.a), b=size(c.b), h=size(c.h))


def _moved(T_world_passive: np.ndarray, x: float, y: float) -> np.ndarray:
    T = np.array(T_world_passive, dtype=float)
    T[:2, 3] = (x, y)
    return T


def probe_instances(prepared: PreparedDemonstration) -> list[Probe]:
    """The :data:`PROBE_COUNT` probes of a recording (module docstring), in order."""
    task = prepared.demo.task
    T = np.asarray(prepared.demo.T_world_passive)
    p, s = task.primary, task.passive
    cells = grid_positions(4, 4)
    probes = [Probe(ProbeGroup.RECORDED, "the recorded pose", p, s, T)]
    for ix, iy in MOVED_CELLS:
        x, y = cells[4 * iy + ix]
        label = f"the passive at ({x:.3f}, {y:.3f}) m"
        probes.append(Probe(ProbeGroup.MOVED, label, p, s, _moved(T, x, y)))
    centre = grid_positions(1, 1)[0]
    for factor in RESIZE_FACTORS:
        for where, T_passive in (
            ("at the recorded pose", T),
            ("at the workspace's centre", _moved(T, *centre)),
        ):
            label = f"both containers {factor:g}× the size, {where}"
            probes.append(
                Probe(ProbeGroup.RESIZED, label, _scaled(p, factor), _scaled(s, factor), T_passive)
            )
    return probes


def _plan_probe(
    prepared: PreparedDemonstration,
    probe: Probe,
    options: TransferOptions,
    arm: BaxterLeftArm,
) -> ProbeOutcome:
    try:
        instance = TaskInstance(probe.primary, probe.passive, probe.T_world_passive)
        plan = plan_transfer(prepared, instance, Method.CFRAME, options, arm=arm)
    except PlannerError as exc:  # refused: a result of the probe, not a crash
        return ProbeOutcome(probe.group, probe.label, False, str(exc))
    if plan.report.passed:
        return ProbeOutcome(probe.group, probe.label, True)
    words = failure_reasons(
        plan.report,
        plan.q[-1] if len(plan.q) else None,
        int(plan.segment[-1]) if len(plan.segment) else None,
        len(plan.guiding_T_world_gripper),
    )
    # Said of many probes at once, "from here" would point nowhere.
    reason = words[0].replace(" from here", "") if words else plan.report.message
    return ProbeOutcome(probe.group, probe.label, False, reason)


_GROUP_WORDS = {
    ProbeGroup.RECORDED: "at the recorded pose",
    ProbeGroup.MOVED: "with the passive moved",
    ProbeGroup.RESIZED: "with other container sizes",
}


def _failure_reasons(outcomes: list[ProbeOutcome]) -> list[str]:
    """One sentence per distinct failure: how many probes, where, and why."""
    totals = Counter(o.group for o in outcomes)
    failed = [o for o in outcomes if not o.passed]
    counts = Counter(o.reason for o in failed)
    lines = []
    for reason, count in sorted(counts.items(), key=lambda kv: -kv[1]):
        groups = Counter(o.group for o in failed if o.reason == reason)
        where = ", ".join(
            _GROUP_WORDS[g] if totals[g] == 1 else f"{groups[g]} of {totals[g]} {_GROUP_WORDS[g]}"
            for g in ProbeGroup
            if groups[g]
        )
        lines.append(f"{count} of {len(outcomes)} probe transfers fail ({where}): {reason}")
    return lines


def recording_quality(
    prepared: PreparedDemonstration,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
) -> RecordingQuality:
    """Probe and grade a prepared recording (module docstring).

    Args:
        prepared: The recording, prepared with ``options``.
        options: The planner's options (default: the product's).
        arm: The arm model of the calling thread (default: the process's).
    """
    options = options or TransferOptions()
    arm = arm or load_left_arm()
    started = time.thread_time()
    if prepared.warnings and not options.allow_non_pour:
        refused = tuple(f"plans from it are refused: {w}" for w in prepared.warnings)
        return RecordingQuality(Grade.POOR, 0, 0, refused, time.thread_time() - started)
    if prepared.replay.iterations > MAX_PROBE_REPLAY_ITERATIONS:
        costly = (
            f"not probed: its replay takes {prepared.replay.iterations} tracker iterations "
            f"(over {MAX_PROBE_REPLAY_ITERATIONS}; smooth recordings take ~100), through "
            f"{len(prepared.guiding)} guiding poses, so every plan from it is that much slower",
        )
        return RecordingQuality(Grade.UNGRADED, 0, 0, costly, time.thread_time() - started)
    outcomes = [_plan_probe(prepared, p, options, arm) for p in probe_instances(prepared)]
    passed = sum(o.passed for o in outcomes)
    reasons = _failure_reasons(outcomes)
    guiding = prepared.guiding
    skipped = options.skip_start_pose and guiding.rows[0] == 0 and len(guiding) > 1
    transferred = len(guiding) - int(skipped)
    if transferred <= FEW_GUIDING_POSES:
        reasons.append(
            f"only {transferred} guiding pose{'s' if transferred != 1 else ''} near the passive "
            f"({guiding.n_segments} constant-screw segments): a transfer moves along "
            "straight screws between them, not along the recorded motion"
        )
    share = passed / len(outcomes)
    grade = Grade.GOOD if share >= GOOD_SHARE else Grade.FAIR if share >= FAIR_SHARE else Grade.POOR
    return RecordingQuality(
        grade, passed, len(outcomes), tuple(reasons), time.thread_time() - started, tuple(outcomes)
    )
