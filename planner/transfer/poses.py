"""The paper's Step 4: guiding poses moved to a new instance, between C-frames or (the
baseline) relative to the passive's base. The C-frames and the held object's grasp come
from the task kind's rules (:mod:`planner.tasks`); the formula is the same for every kind."""

from __future__ import annotations

import math

import numpy as np

from planner.cframes import LipCandidate, LipRule, PassiveHeading
from planner.checks import CheckOptions
from planner.defaults import TILT_THRESHOLD_DEG
from planner.robot import BaxterLeftArm, load_left_arm
from planner.se3 import invert, rot_z
from planner.tasks.rules import rules_for
from planner.transfer.types import (
    Method,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    TransferredPoses,
)

__all__ = ["transfer_guiding_poses"]


def _shoulder_bearing(arm: BaxterLeftArm, T_world_frame: np.ndarray) -> float:
    """Bearing of a frame's origin (4, 4) about the shoulder's vertical axis (the first
    joint's, ``left_s0``) [rad]."""
    shoulder = arm.model.jointPlacements[1].translation
    d = T_world_frame[:2, 3] - shoulder[:2]
    return math.atan2(float(d[1]), float(d[0]))


def transfer_guiding_poses(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    method: Method,
    arm: BaxterLeftArm | None = None,
    reuse_demo_cframes: bool = True,
    lip: LipCandidate | None = None,
    lift_m: float | np.ndarray = 0.0,
    lip_rule: LipRule | str = LipRule.DEMONSTRATION,
    pour_scale: float = 1.0,
    tilt_threshold_deg: float = TILT_THRESHOLD_DEG,
    passive_heading: PassiveHeading | str = PassiveHeading.TOWARDS_PRIMARY,
) -> TransferredPoses:
    """Map Γᵈ to the instance (REFERENCE Step 4, or the baseline).

    Args:
        lip: The new held object's C-frame (a pour's lip, a scoop's tip); ``None`` takes the
            first of the kind's :meth:`~planner.tasks.base.TaskRules.held_cframes` under
            ``lip_rule``.
        lift_m: Raise the transferred poses by this much [m] (collision repair): one value
            for all, or one per guiding pose (K,).
        pour_scale: C-frames only: scale the held C-frame's horizontal offset from ``Cs`` at
            the guiding poses of the task (:meth:`~planner.tasks.base.TaskRules.narrowing_weights`:
            a pour's poses tilted past ``tilt_threshold_deg``, blended in from half of it).
        passive_heading: Where ``Cs^n``'s x axis points (:class:`PassiveHeading`).
    """
    arm = arm or load_left_arm()
    rules = rules_for(prepared.kind)
    demo = prepared.demo
    held = rules.instance_held(prepared, instance)
    T_grip_primary = held.T_gripper_held
    q_start = prepared.q_start if instance.q_start is None else instance.q_start
    T_world_primary0 = arm.fk(arm.check_q(q_start)) @ T_grip_primary
    T_W_Bs = np.asarray(instance.T_world_passive)
    T_Bs_E = prepared.guiding.T_passive_gripper

    if lip is None:
        options = TransferOptions(lip_rule=LipRule(lip_rule), reuse_demo_cframes=reuse_demo_cframes)
        lip = rules.held_cframes(prepared, instance, arm, options)[0]
    T_Br_Cr = lip.T_primary_cframe
    same_passive = reuse_demo_cframes and instance.passive == demo.task.passive
    cr_world0 = (T_world_primary0 @ T_Br_Cr)[:3, 3]
    T_W_Cs = T_W_Bs @ rules.passive_cframe(prepared, instance, cr_world0, same_passive)
    heading = PassiveHeading(passive_heading)
    if heading is not PassiveHeading.TOWARDS_PRIMARY:
        # Keep the demonstrated task's heading in the world (turned by the shoulder's
        # bearing) instead of turning it towards where the new held object starts (the
        # paper's x towards Crⁿ).
        T_W_Cs_demo = np.asarray(demo.T_world_passive) @ prepared.cframes.T_passive_cframe
        T_W_Cs = T_W_Cs.copy()
        T_W_Cs[:3, :3] = T_W_Cs_demo[:3, :3]
        if heading is PassiveHeading.FROM_SHOULDER:
            turn = _shoulder_bearing(arm, T_W_Cs) - _shoulder_bearing(arm, T_W_Cs_demo)
            T_W_Cs[:3, :3] = rot_z(turn) @ T_W_Cs[:3, :3]

    if method is Method.BASELINE:
        T_new = T_W_Bs[None] @ T_Bs_E
    else:
        # T_Cs_Cr(i) = inv(T_Bs_Cs^d) T_Bs_E^d(i) T_E_Br^d T_Br_Cr^d
        T_Cs_Cr = prepared.T_passive_cframe_held_cframe
        if pour_scale != 1.0:
            T_Cs_Cr = T_Cs_Cr.copy()
            checks = CheckOptions(tilt_threshold_deg=tilt_threshold_deg)
            weight = rules.narrowing_weights(prepared, checks)
            T_Cs_Cr[:, :2, 3] *= (1.0 - weight * (1.0 - pour_scale))[:, None]
        # T_W_E^n(i) = T_W_Cs^n T_Cs_Cr(i) inv(T_E_Br^n T_Br_Cr^n)
        T_new = T_W_Cs[None] @ T_Cs_Cr @ invert(T_grip_primary @ T_Br_Cr)[None]
        # the kind's own per-pose lift (a scoop's deep tool going in and out; a pour: none)
        lift_m = lift_m + rules.pose_lifts(prepared, instance)
    if np.any(lift_m):
        T_new = T_new.copy()
        T_new[:, 2, 3] += lift_m
    return TransferredPoses(
        T_world_gripper=T_new,
        T_primary_cframe=T_Br_Cr,
        T_world_passive_cframe=T_W_Cs,
        T_gripper_primary=T_grip_primary,
    )
