"""Plan export: JSON document and the Baxter playback CSV."""

from __future__ import annotations

import json

import numpy as np

from planner.demonstration import RECORDER_HEADER, parse_joint_angles
from planner.export import plan_recording, plan_to_csv, plan_to_dict, time_parametrize
from planner.robot import VELOCITY_LIMIT
from planner.transfer import TaskInstance, plan_transfer


def _own_plan(prepared):  # type: ignore[no-untyped-def]
    demo = prepared.demo
    return plan_transfer(
        prepared, TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive)
    )


def test_csv_reads_back_through_the_recorder_reader_unchanged(prepared1) -> None:  # type: ignore[no-untyped-def]
    plan = _own_plan(prepared1)
    text = plan_to_csv(plan, prepared1.demo.recording)
    assert text.splitlines()[0] == ",".join(RECORDER_HEADER)
    parsed = parse_joint_angles(text)
    expected = plan_recording(plan, prepared1.demo.recording)
    for field in ("time_s", "q_left", "q_right", "gripper_left", "gripper_right"):
        assert np.array_equal(getattr(parsed, field), getattr(expected, field)), field
    # the right arm and both grippers hold the demonstration's first recorded values
    assert np.all(parsed.q_right == prepared1.demo.recording.q_right[0])
    assert np.all(parsed.gripper_left == prepared1.demo.recording.gripper_left[0])
    assert parsed.rate_hz == np.float64(parsed.rate_hz) and abs(parsed.rate_hz - 100.0) < 1.0


def test_time_parametrisation_respects_velocity_limits() -> None:
    q = np.cumsum(np.random.default_rng(0).normal(0, 0.05, (50, 7)), axis=0)
    t, Q = time_parametrize(q, speed_fraction=0.3)
    speed = np.abs(np.diff(Q, axis=0)) / np.diff(t)[:, None]
    assert np.all(speed <= 0.3 * VELOCITY_LIMIT + 1e-6)
    assert np.allclose(Q[0], q[0]) and np.allclose(Q[-1], q[-1])


def test_json_document_has_a_report_and_round_trips(prepared1) -> None:  # type: ignore[no-untyped-def]
    plan = _own_plan(prepared1)
    doc = json.loads(json.dumps(plan_to_dict(plan)))
    for key in ("collision_free", "pours_in", "max_tilt_outside_deg", "status"):
        assert key in doc["report"]
    assert doc["report"]["status"] == "converged"
    assert np.allclose(doc["path"]["q"], plan.q)
    assert len(doc["guiding_poses"]) == len(plan.guiding_T_world_gripper)
