"""Recognition of the task from the recording: pours as pours, scoops as scoops, with the
evidence; a declared kind overrides; an unclear recording asks to be declared."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from planner.checks import lowest_point_z
from planner.containers import Container
from planner.data import DEMONSTRATIONS_DIR
from planner.demonstration import Demonstration, read_demonstration
from planner.errors import NotAPourError, UnclearTaskError
from planner.grasp import Grasp
from planner.robot import BaxterLeftArm
from planner.tasks import TaskKind
from planner.tasks.recognise import pour_dip_m, recognise_task, scoop_depth_m
from planner.transfer import TaskInstance, TransferOptions, plan_transfer, prepare_demonstration

SHIPPED = sorted(p.name for p in DEMONSTRATIONS_DIR.iterdir() if p.is_dir())
# The shipped pours are every shipped folder whose task.json does not declare a scoop.
SHIPPED_POURS = [
    n for n in SHIPPED if '"scoop"' not in (DEMONSTRATIONS_DIR / n / "task.json").read_text()
]


@pytest.mark.parametrize("name", SHIPPED_POURS)
def test_every_shipped_pour_is_recognised_as_a_pour(name: str, arm: BaxterLeftArm) -> None:
    assert len(SHIPPED_POURS) == 4 and len(SHIPPED) == 5  # four pours and one scoop shipped
    demo = read_demonstration(DEMONSTRATIONS_DIR / name)
    found = recognise_task(demo, arm.fk_batch(demo.recording.q_left))
    assert found.kind is TaskKind.POUR and found.detected is TaskKind.POUR
    assert not found.declared and not found.ambiguous and not found.warning
    assert "with the lip over the opening" in found.evidence
    assert "above the passive's rim" in found.evidence


def test_a_scoop_is_recognised_with_its_evidence(
    scoop_demo: Demonstration, arm: BaxterLeftArm
) -> None:
    found = recognise_task(scoop_demo, arm.fk_batch(scoop_demo.recording.q_left))
    assert found.kind is TaskKind.SCOOP and not found.declared and not found.ambiguous
    assert "below the passive's rim inside its opening at" in found.evidence
    assert "scoop (detected: " in found.describe()


def test_the_prepared_scoop_carries_its_kind_and_tool(scoop) -> None:  # type: ignore[no-untyped-def]
    assert scoop.kind is TaskKind.SCOOP and scoop.tool == scoop.demo.task.tool
    assert scoop.warnings == ()


def test_a_declared_kind_overrides_and_a_contradiction_warns(
    scoop_demo: Demonstration, arm: BaxterLeftArm
) -> None:
    T = arm.fk_batch(scoop_demo.recording.q_left)
    declared = recognise_task(scoop_demo, T, declared="pour")
    assert declared.kind is TaskKind.POUR and declared.declared
    assert declared.detected is TaskKind.SCOOP and "looks like a scoop" in declared.warning
    # task.json's "task" is a declaration too
    in_file = dataclasses.replace(
        scoop_demo, task=dataclasses.replace(scoop_demo.task, kind=TaskKind.SCOOP)
    )
    agreed = recognise_task(in_file, T)
    assert agreed.kind is TaskKind.SCOOP and agreed.declared and not agreed.warning
    # planning the contradicted declaration is refused unless forced
    prepared = prepare_demonstration(scoop_demo, task="pour")
    assert prepared.kind is TaskKind.POUR and "looks like a scoop" in prepared.warnings[0]
    instance = TaskInstance(
        scoop_demo.task.primary, scoop_demo.task.passive, scoop_demo.T_world_passive
    )
    with pytest.raises(NotAPourError, match="looks like a scoop"):
        plan_transfer(prepared, instance)


def _lowered(demo1: Demonstration, arm: BaxterLeftArm, depth_m: float) -> Demonstration:
    """The first 300 rows of demo1 (upright) with the passive raised under the primary so
    that its lowest point (its base) goes ``depth_m`` below the passive's rim."""
    rows = 300
    rec = demo1.recording
    upright = dataclasses.replace(
        rec,
        time_s=rec.time_s[:rows],
        q_left=rec.q_left[:rows],
        q_right=rec.q_right[:rows],
        gripper_left=rec.gripper_left[:rows],
        gripper_right=rec.gripper_right[:rows],
    )
    T_primary = arm.fk_batch(upright.q_left) @ demo1.task.grasp.T_gripper_base(demo1.task.primary)
    k = int(np.argmin(T_primary[:, 2, 3]))
    T = np.eye(4)
    lowest = float(lowest_point_z(demo1.task.primary, T_primary[k : k + 1])[0])
    T[:3, 3] = [*T_primary[k, :2, 3], lowest + depth_m - demo1.task.passive.h]
    return dataclasses.replace(demo1, recording=upright, T_world_passive=T)


def test_a_dip_between_a_pour_and_a_scoop_is_unclear_and_asks(
    demo1: Demonstration, arm: BaxterLeftArm
) -> None:
    passive = demo1.task.passive
    depth = 0.5 * (pour_dip_m(passive) + scoop_depth_m(passive))
    unclear = _lowered(demo1, arm, depth)
    found = recognise_task(unclear, arm.fk_batch(unclear.recording.q_left))
    assert found.ambiguous and found.detected is None and "declare the task" in found.warning
    prepared = prepare_demonstration(unclear)
    assert "declare the task" in prepared.warnings[0]
    instance = TaskInstance(
        passive=passive, primary=demo1.task.primary, T_world_passive=unclear.T_world_passive
    )
    with pytest.raises(UnclearTaskError, match="neither clearly a pour nor a scoop"):
        plan_transfer(prepared, instance)
    # declared, it is planned as declared (a dip of 1.5 cm does not contradict a scoop)
    declared = prepare_demonstration(unclear, task="scoop")
    assert declared.kind is TaskKind.SCOOP and declared.recognition.declared  # type: ignore[union-attr]
    assert plan_transfer(declared, instance, options=TransferOptions()).report.task == "scoop"


def test_a_held_container_that_starts_tilted_is_no_pour(
    demo1: Demonstration, arm: BaxterLeftArm
) -> None:
    """Held on its side from the first row (the wrist rolled a quarter turn), the container
    cannot be carried full to a pour: with the gripper near the opening it is a scoop (the
    tool unknown), far from it unclear."""
    rolled = Grasp(rpy_rad=(np.pi / 2, -np.pi / 2, 0.0))
    small = Container(0.01, 0.01, 2, 0.01)  # the held object barely reaches past the fingers
    task = dataclasses.replace(demo1.task, grasp=rolled, primary=small)
    T = arm.fk_batch(demo1.recording.q_left)
    local = (T[:, :, 3] @ np.linalg.inv(demo1.T_world_passive).T)[:, :3]
    over = np.hypot(local[:, 0], local[:, 1]) < demo1.task.passive.a
    T_passive = np.array(demo1.T_world_passive, dtype=float)
    # the passive raised to 2 cm below the gripper's lowest point over it: within reach
    T_passive[2, 3] += float(local[over, 2].min()) - demo1.task.passive.h - 0.02
    near = dataclasses.replace(demo1, task=task, T_world_passive=T_passive)
    found = recognise_task(near, T)
    assert found.kind is TaskKind.SCOOP and "starts tilted" in found.evidence
    assert "the gripper comes within 2.0 cm of the passive's opening" in found.evidence
    far_pose = T_passive.copy()
    far_pose[0, 3] += 0.4
    far = recognise_task(dataclasses.replace(near, T_world_passive=far_pose), T)
    assert far.ambiguous and "starts tilted" in far.evidence and "declare" in far.warning
