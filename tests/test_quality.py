"""The quality grade of a recording: a probe of transfers, graded, with reasons for people."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import Demonstration, JointRecording, read_demonstration
from planner.quality import (
    MAX_PROBE_REPLAY_ITERATIONS,
    PROBE_COUNT,
    Grade,
    ProbeGroup,
    RecordingQuality,
    probe_instances,
    recording_quality,
)
from planner.robot import JOINT_UPPER, PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, BaxterLeftArm
from planner.tasks import TaskKind
from planner.transfer import PreparedDemonstration, prepare_demonstration


def _start_with_wrist_at_limit(demo: Demonstration, seconds: float = 3.0) -> Demonstration:
    """``demo`` with a smooth lead-in from the wrist roll (w2) at its upper limit to the
    recorded start: the transfers start there, and the arm cannot follow the first screw."""
    r = demo.recording
    q0 = r.q_left[0]
    q_far = q0.copy()
    q_far[6] = JOINT_UPPER[6] - 0.011
    n = round(seconds * r.rate_hz)
    s = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
    lead = q_far + (q0 - q_far) * (3 * s**2 - 2 * s**3)
    dt = 1.0 / r.rate_hz

    def ahead(column: np.ndarray) -> np.ndarray:
        return np.concatenate([np.repeat(column[:1], n, axis=0), column])

    recording = JointRecording(
        time_s=np.r_[r.time_s[0] - dt * np.arange(n, 0, -1), r.time_s],
        q_left=np.vstack([lead, r.q_left]),
        q_right=ahead(r.q_right),
        gripper_left=ahead(r.gripper_left),
        gripper_right=ahead(r.gripper_right),
    )
    # The lead-in rolls the container: declare the pour rather than have it recognised.
    return replace(demo, recording=recording, task=replace(demo.task, kind=TaskKind.POUR))


def test_the_probe_spreads_over_the_workspace_and_sizes(prepared1: PreparedDemonstration) -> None:
    probes = probe_instances(prepared1)
    assert len(probes) == PROBE_COUNT
    first = probes[0]
    assert first.group is ProbeGroup.RECORDED
    assert np.allclose(first.T_world_passive, prepared1.demo.T_world_passive)
    assert first.primary == prepared1.demo.task.primary
    moved = [p for p in probes if p.group is ProbeGroup.MOVED]
    xy = np.array([p.T_world_passive[:2, 3] for p in moved])
    assert np.all((xy[:, 0] > PASSIVE_WORKSPACE_X_M[0]) & (xy[:, 0] < PASSIVE_WORKSPACE_X_M[1]))
    assert np.all((xy[:, 1] > PASSIVE_WORKSPACE_Y_M[0]) & (xy[:, 1] < PASSIVE_WORKSPACE_Y_M[1]))
    # Spread: the moved poses span most of the workspace both ways.
    assert np.ptp(xy[:, 0]) > 0.5 * np.diff(PASSIVE_WORKSPACE_X_M)[0]
    assert np.ptp(xy[:, 1]) > 0.5 * np.diff(PASSIVE_WORKSPACE_Y_M)[0]
    sizes = {p.passive.a for p in probes if p.group is ProbeGroup.RESIZED}
    assert len(sizes) == 2 and prepared1.demo.task.passive.a not in sizes


def test_a_shipped_demonstration_grades_good(
    prepared1: PreparedDemonstration, arm: BaxterLeftArm
) -> None:
    q = recording_quality(prepared1, arm=arm)
    assert q.grade is Grade.GOOD
    assert q.probes == PROBE_COUNT and q.passed >= 0.75 * PROBE_COUNT
    assert len(q.outcomes) == PROBE_COUNT and q.outcomes[0].passed  # the identity transfer
    assert q.summary.startswith(f"good: {q.passed} of {PROBE_COUNT} probe transfers pass")
    assert q.probe_time_s > 0.0


def test_a_recording_the_arm_cannot_follow_grades_poor_with_a_reason(
    demo1: Demonstration, arm: BaxterLeftArm
) -> None:
    prepared = prepare_demonstration(_start_with_wrist_at_limit(demo1), arm=arm)
    assert not prepared.warnings
    q = recording_quality(prepared, arm=arm)
    assert q.grade is Grade.POOR
    assert q.passed < 0.4 * q.probes
    assert q.reasons and "probe transfers fail" in q.reasons[0]
    assert "cannot reach" in q.reasons[0] or "spill" in q.reasons[0]
    assert "iteration" not in q.reasons[0] and "goal pose" not in q.reasons[0]
    assert q.reasons[0] in q.summary


def test_a_recording_refused_by_the_planner_grades_poor_without_probing(
    prepared1: PreparedDemonstration,
) -> None:
    refused = replace(prepared1, warnings=("the recording never tilts the primary",))
    q = recording_quality(refused)
    assert q.grade is Grade.POOR and q.probes == 0 and not q.outcomes
    assert q.reasons == ("plans from it are refused: the recording never tilts the primary",)
    assert q.summary == "poor: plans from it are refused: the recording never tilts the primary"


def test_a_recording_too_costly_to_probe_is_ungraded(prepared1: PreparedDemonstration) -> None:
    slow = replace(
        prepared1, replay=replace(prepared1.replay, iterations=MAX_PROBE_REPLAY_ITERATIONS + 1)
    )
    q = recording_quality(slow)
    assert q.grade is Grade.UNGRADED and q.probes == 0
    assert q.summary.startswith("ungraded: not probed: its replay takes 1001 tracker iterations")


def test_a_scoop_is_probed_with_its_own_rules(arm: BaxterLeftArm) -> None:
    demo = read_demonstration(DEMONSTRATIONS_DIR / "demo5_spoon_bowl_scoop")
    q = recording_quality(prepare_demonstration(demo, arm=arm), arm=arm)
    assert q.probes == PROBE_COUNT
    assert q.grade is Grade.GOOD


@pytest.mark.parametrize("grade", list(Grade))
def test_the_quality_round_trips_through_its_dict(
    prepared1: PreparedDemonstration, grade: Grade
) -> None:
    q = replace(recording_quality(prepared1), grade=grade, reasons=("a", "b"))
    assert RecordingQuality.from_dict(q.to_dict()) == q
