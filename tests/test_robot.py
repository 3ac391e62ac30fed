"""The Baxter left-arm model: joints, limits, FK and its Jacobian."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import JACOBIAN_FD_ATOL, assert_arrays_close

from planner.errors import InvalidInputError
from planner.robot import (
    JOINT_LOWER,
    JOINT_NAMES,
    JOINT_UPPER,
    START_CONFIGURATION,
    BaxterLeftArm,
)


def test_reduced_model_has_the_seven_left_arm_joints(arm: BaxterLeftArm) -> None:
    assert tuple(arm.model.names[1:]) == JOINT_NAMES
    assert_arrays_close(arm.lower, JOINT_LOWER, atol=1e-3)
    assert_arrays_close(arm.upper, JOINT_UPPER, atol=1e-3)


def test_start_configuration_holds_the_tool_sideways(arm: BaxterLeftArm) -> None:
    T = arm.fk(START_CONFIGURATION)
    assert abs(T[2, 2]) < 0.1  # tool z horizontal
    assert T[2, 0] < -0.99  # tool -x is world up


def test_gripper_is_0_1577_m_beyond_the_hand(arm: BaxterLeftArm) -> None:
    T_hand, T_tool = arm.fk_hand(START_CONFIGURATION), arm.fk(START_CONFIGURATION)
    offset = np.linalg.inv(T_hand) @ T_tool
    assert_arrays_close(offset[:3, 3], [0, 0, 0.1577], atol=1e-4)


@pytest.mark.parametrize("seed", range(4))
def test_jacobian_matches_finite_differences(arm: BaxterLeftArm, seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.lower * 0.8, arm.upper * 0.8)
    J = arm.jacobian(q)
    h = 1e-6
    J_fd = np.zeros((6, 7))
    T0 = arm.fk(q).copy()
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        Tp, Tm = arm.fk(q + dq).copy(), arm.fk(q - dq).copy()
        J_fd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        # world-aligned angular velocity: log3(R(q+h) R(q-h)^T) / 2h
        J_fd[3:, j] = pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
    assert_arrays_close(J, J_fd, atol=JACOBIAN_FD_ATOL)
    assert_arrays_close(arm.fk(q), T0)  # FK unaffected by the Jacobian call


def test_fk_batch_equals_single_calls(arm: BaxterLeftArm) -> None:
    Q = np.array([START_CONFIGURATION, START_CONFIGURATION * 0.5])
    batch = arm.fk_batch(Q)
    for q, T in zip(Q, batch, strict=True):
        assert_arrays_close(T, arm.fk(q))


@pytest.mark.parametrize("q", [np.zeros(6), np.full(7, np.nan)])
def test_bad_joint_vectors_are_rejected(arm: BaxterLeftArm, q: np.ndarray) -> None:
    with pytest.raises(InvalidInputError):
        arm.check_q(q)
