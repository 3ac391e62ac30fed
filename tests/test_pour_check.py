"""Is the demonstration a pour into its passive? Warnings, refusal and the override."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from planner.demonstration import Demonstration, JointRecording
from planner.errors import NotAPourError
from planner.robot import BaxterLeftArm
from planner.tasks import TaskKind
from planner.transfer import TaskInstance, TransferOptions, plan_transfer, prepare_demonstration


def _first_rows(demo: Demonstration, rows: int) -> JointRecording:
    r = demo.recording
    return JointRecording(
        r.time_s[:rows],
        r.q_left[:rows],
        r.q_right[:rows],
        r.gripper_left[:rows],
        r.gripper_right[:rows],
    )


def test_shipped_demonstrations_are_pours(prepared1, prepared2, prepared3, prepared4) -> None:  # type: ignore[no-untyped-def]
    for prepared in (prepared1, prepared2, prepared3, prepared4):
        assert prepared.warnings == ()


def test_passive_a_metre_from_the_pour_is_refused_unless_allowed(demo1: Demonstration) -> None:
    T = np.array(demo1.T_world_passive)
    T[0, 3] -= 0.1
    T[1, 3] -= 0.99  # 1 m from where the pour happened, still within reach
    moved = dataclasses.replace(demo1, T_world_passive=T)
    prepared = prepare_demonstration(moved)
    assert len(prepared.warnings) == 1
    assert "outside the passive's rim" in prepared.warnings[0]
    assert "object_poses.csv" in prepared.warnings[0]
    instance = TaskInstance(moved.task.primary, moved.task.passive, moved.T_world_passive)
    with pytest.raises(NotAPourError, match="allow_non_pour") as caught:
        plan_transfer(prepared, instance, "cframe")
    assert caught.value.warnings == prepared.warnings
    plan = plan_transfer(prepared, instance, "cframe", TransferOptions(allow_non_pour=True))
    assert plan.report.path_steps > 0


def test_recording_that_never_tilts_is_not_a_pour(demo1: Demonstration) -> None:
    still = dataclasses.replace(demo1, recording=_first_rows(demo1, 300))
    prepared = prepare_demonstration(still)
    assert len(prepared.warnings) == 1
    assert "never tilts past 40°" in prepared.warnings[0]
    assert "scooping" not in prepared.warnings[0]
    instance = TaskInstance(still.task.primary, still.task.passive, still.T_world_passive)
    with pytest.raises(NotAPourError, match="never tilts"):
        plan_transfer(prepared, instance, "baseline")


def test_dipping_into_the_passive_is_called_scooping(
    demo1: Demonstration, arm: BaxterLeftArm
) -> None:
    """An upright container lowered into the passive: recognised as a scoop; declared a pour,
    it is not one and is said to be scooping."""
    upright = _first_rows(demo1, 300)
    T_primary = arm.fk_batch(upright.q_left) @ demo1.task.grasp.T_gripper_base(demo1.task.primary)
    k = int(np.argmin(T_primary[:, 2, 3]))
    T = np.eye(4)
    # The passive's rim 2 cm above the primary's rim at its lowest, centred under it.
    T[:3, 3] = [
        *T_primary[k, :2, 3],
        T_primary[k, 2, 3] + demo1.task.primary.h + 0.02 - demo1.task.passive.h,
    ]
    scoop = dataclasses.replace(demo1, recording=upright, T_world_passive=T)
    recognised = prepare_demonstration(scoop)
    assert recognised.kind is TaskKind.SCOOP and not recognised.recognition.declared  # type: ignore[union-attr]
    assert "below the passive's rim" in recognised.recognition.evidence  # type: ignore[union-attr]
    warnings = prepare_demonstration(scoop, task="pour").warnings
    assert len(warnings) == 2 and "looks like a scoop" in warnings[0]
    assert "like scooping" in warnings[1]
    # it crosses process pools with its attributes, like every planner error
    again = pickle.loads(pickle.dumps(NotAPourError("scoop", warnings)))
    assert again.warnings == warnings and again.demonstration == "scoop"
