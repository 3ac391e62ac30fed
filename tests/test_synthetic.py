"""The shipped synthetic demonstrations: reproducible and realistic (REFERENCE §4)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DEMOS
from helpers import assert_arrays_close

from planner.demonstration import read_demonstration
from planner.robot import BaxterLeftArm
from planner.se3 import axis_tilt_rad, invert
from planner.synthetic import SHIPPED_SPECS, synthesize_demonstration


@pytest.mark.parametrize("name", sorted(SHIPPED_SPECS))
def test_shipped_files_regenerate_from_their_seed(name: str) -> None:
    demo = synthesize_demonstration(SHIPPED_SPECS[name])
    shipped = read_demonstration(DEMOS / name)
    assert shipped.recording.n_rows == demo.recording.n_rows
    # Same seed, same numbers (to rounding: BLAS builds may differ in the last bits).
    assert_arrays_close(shipped.recording.q_left, demo.recording.q_left, atol=1e-9)
    assert_arrays_close(shipped.recording.time_s, demo.recording.time_s, atol=1e-9)
    assert_arrays_close(shipped.T_world_passive, demo.T_world_passive, atol=1e-12)
    assert shipped.task.primary == demo.task.primary and shipped.task.passive == demo.task.passive


@pytest.mark.parametrize("which", ["demo1", "demo2"])
def test_demonstration_looks_like_a_real_pour(
    which: str, arm: BaxterLeftArm, request: pytest.FixtureRequest
) -> None:
    demo = request.getfixturevalue(which)
    rec = demo.recording
    assert abs(rec.rate_hz - 100.0) < 0.5
    assert 14.0 <= rec.duration_s <= 22.0
    assert rec.time_s[0] > 0.0  # the recorder's clock does not start at 0
    assert np.ptp(rec.gripper_left) == 0 and np.ptp(rec.gripper_right) == 0
    assert all(arm.within_limits(q) for q in rec.q_left)
    T_tool = arm.fk_batch(rec.q_left)
    assert abs(T_tool[0, 2, 2]) < 0.15  # side grasp: tool z horizontal at the start
    T_primary = T_tool @ demo.task.grasp.T_gripper_base(demo.task.primary)
    tilt = np.degrees(axis_tilt_rad(T_primary))
    assert 95.0 <= tilt.max() <= 118.0
    # At the deepest tilt the lowest rim point hangs over the passive's opening.
    k = int(tilt.argmax())
    s = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    rim = np.c_[
        demo.task.primary.rim_point(s), np.full(len(s), demo.task.primary.h), np.ones(len(s))
    ]
    rim_world = (T_primary[k] @ rim.T).T
    lip = rim_world[np.argmin(rim_world[:, 2])]
    lip_passive = invert(np.asarray(demo.T_world_passive)) @ lip
    assert demo.task.passive.inside_opening(lip_passive[:2])
    assert lip_passive[2] > demo.task.passive.h  # above the rim
    # and it returns near the start
    assert np.linalg.norm(T_tool[-1, :3, 3] - T_tool[0, :3, 3]) < 0.05
    # a human pace: the hand is never faster than 1 m/s
    speed = np.linalg.norm(np.diff(T_tool[:, :3, 3], axis=0), axis=1) / np.diff(rec.time_s)
    assert speed.max() < 1.0
