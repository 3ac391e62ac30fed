"""Plan export: JSON document and the Baxter playback CSV."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from helpers import PLAYBACK_LIMIT_RTOL, PLAYBACK_STEP_ATOL_S

from planner.defaults import PLAYBACK_SPEED_FRACTION
from planner.demonstration import RECORDER_HEADER, parse_joint_angles
from planner.document import plan_to_dict, report_from_dict
from planner.errors import NotExportableError
from planner.export import export_refusal, plan_recording, plan_to_csv
from planner.robot import ACCELERATION_LIMIT, VELOCITY_LIMIT
from planner.transfer import Method, TaskInstance, plan_transfer


def _own_plan(prepared, method: Method = Method.CFRAME):  # type: ignore[no-untyped-def]
    demo = prepared.demo
    return plan_transfer(
        prepared, TaskInstance(demo.task.primary, demo.task.passive, demo.T_world_passive), method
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


@pytest.mark.parametrize("method", list(Method))
@pytest.mark.parametrize("which", ["prepared1", "prepared2"])
def test_exported_csv_of_a_shipped_demonstration_is_safe_to_play(
    which: str, method: Method, request: pytest.FixtureRequest
) -> None:
    """The CSV as the robot reads it: header, constant 10 ms steps, at rest at both ends,
    velocity and acceleration (differentiated here from the parsed rows) within the limits ×
    the default speed fraction (slack: :data:`PLAYBACK_LIMIT_RTOL`, rounding only)."""
    prepared = request.getfixturevalue(which)
    plan = _own_plan(prepared, method)
    assert export_refusal(plan.report) is None, plan.report
    text = plan_to_csv(plan, prepared.demo.recording)
    assert text.splitlines()[0] == ",".join(RECORDER_HEADER)
    rec = parse_joint_angles(text)
    dt = np.diff(rec.time_s)
    np.testing.assert_allclose(dt, 0.01, rtol=0, atol=PLAYBACK_STEP_ATOL_S)
    v = np.diff(rec.q_left, axis=0) / 0.01
    a = np.diff(v, axis=0) / 0.01
    f = PLAYBACK_SPEED_FRACTION
    assert np.max(np.abs(v) / (f * VELOCITY_LIMIT)) <= 1.0 + PLAYBACK_LIMIT_RTOL
    assert np.max(np.abs(a) / (f * ACCELERATION_LIMIT)) <= 1.0 + PLAYBACK_LIMIT_RTOL
    assert np.all(v[0] == 0.0) and np.all(v[-1] == 0.0)  # first and last rows at rest
    np.testing.assert_array_equal(rec.q_left[0], plan.q[0])
    np.testing.assert_array_equal(rec.q_left[-1], plan.q[-1])
    # The JSON's row times are the CSV's clock: each planned row is where the CSV is then.
    row_t = np.asarray(plan_to_dict(plan)["path"]["time_s"])
    at_rows = np.column_stack([np.interp(row_t, rec.time_s, rec.q_left[:, j]) for j in range(7)])
    np.testing.assert_allclose(at_rows, plan.q, atol=1e-5)


def test_export_refusal_names_each_failed_check(prepared1) -> None:  # type: ignore[no-untyped-def]
    plan = _own_plan(prepared1)
    ok = plan.report
    assert export_refusal(ok) is None
    cases = {
        "did not reach the goal": {"reached_goal": False, "status": "joint_limit"},
        "hits the passive at 2 steps from step 7": {
            "collision_free": False,
            "colliding_steps": (7, 9),
        },
        "into the table": {"table_collision_free": False},
        "does not pour": {"pours_in": False},
    }
    for words, change in cases.items():
        bad = dataclasses.replace(ok, **change)
        reason = export_refusal(bad)
        assert reason is not None and words in reason, (change, reason)
        assert "\n" not in reason
        with pytest.raises(NotExportableError, match=words) as info:
            plan_to_csv(dataclasses.replace(plan, report=bad), prepared1.demo.recording)
        assert info.value.reason == reason
        forced = plan_to_csv(
            dataclasses.replace(plan, report=bad), prepared1.demo.recording, force=True
        )
        assert forced == plan_to_csv(plan, prepared1.demo.recording)
    both = dataclasses.replace(ok, pours_in=False, table_collision_free=False)
    assert (
        export_refusal(both) == "the held container goes into the table; it does not pour "
        "into the passive"
    )


def test_stored_report_gives_the_same_verdict(prepared1) -> None:  # type: ignore[no-untyped-def]
    plan = _own_plan(prepared1)
    doc = json.loads(json.dumps(plan_to_dict(plan)))
    assert report_from_dict(doc["report"]) == plan.report
    assert doc["report"]["export_refusal"] is None
    bad = dataclasses.replace(plan.report, pours_in=False)
    stored = json.loads(json.dumps(plan_to_dict(dataclasses.replace(plan, report=bad))))
    assert stored["report"]["export_refusal"] == export_refusal(bad)
    assert export_refusal(report_from_dict(stored["report"])) == export_refusal(bad)


def test_json_document_has_a_report_and_round_trips(prepared1) -> None:  # type: ignore[no-untyped-def]
    plan = _own_plan(prepared1)
    doc = json.loads(json.dumps(plan_to_dict(plan)))
    for key in ("collision_free", "pours_in", "max_tilt_outside_deg", "status"):
        assert key in doc["report"]
    assert doc["report"]["status"] == "converged"
    peak_v, peak_a = (
        doc["timing"]["peak_velocity_fraction"],
        doc["timing"]["peak_acceleration_fraction"],
    )
    assert 0.0 < peak_v <= 1.0 and 0.0 < peak_a <= 1.0
    assert doc["timing"]["speed_fraction"] == PLAYBACK_SPEED_FRACTION
    assert len(doc["path"]["time_s"]) == len(plan.q)
    assert np.allclose(doc["path"]["q"], plan.q)
    assert len(doc["guiding_poses"]) == len(plan.guiding_T_world_gripper)
