"""Per-demonstration work done once (REFERENCE §1 Steps 1 and 3 on the demonstration):
forward kinematics, which task it shows, guiding poses, the replay through them,
demonstration C-frames, checks of the recorded path (by the task kind's rules,
:mod:`planner.tasks`). :func:`identify_demonstration` is the first part alone (which task,
which tool), for listings."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.demonstration import Demonstration
from planner.errors import ReplayBudgetError
from planner.motion import MotionOptions, plan_through_poses
from planner.robot import BaxterLeftArm, load_left_arm
from planner.segmentation import guiding_poses, screw_steps
from planner.tasks import TaskKind
from planner.tasks.base import Held
from planner.tasks.recognise import TaskRecognition, recognise_task
from planner.tasks.rules import rules_for
from planner.tools import Tool
from planner.transfer.types import (
    REPLAY_MIN_STEPS,
    REPLAY_STEPS_PER_ROW,
    PreparedDemonstration,
    TransferOptions,
)


def check_replay_budget(
    T_world_start: np.ndarray, T_world_guiding: np.ndarray, rows: int, motion: MotionOptions
) -> float:
    """Nominal steps of the replay through the guiding poses (K, 4, 4), checked against
    ``max(REPLAY_MIN_STEPS, REPLAY_STEPS_PER_ROW · rows)``.

    This keeps preparing a demonstration O(rows) in time and memory: the replay's path, and
    the lip search over it (:func:`planner.cframes.demo_cframes`), grow with its steps.

    Raises:
        ReplayBudgetError: The replay would take more steps.
    """
    steps = screw_steps(T_world_start, T_world_guiding, motion.step_m, motion.step_rad)
    limit = max(REPLAY_MIN_STEPS, REPLAY_STEPS_PER_ROW * rows)
    if steps > limit:
        raise ReplayBudgetError(steps, rows, limit)
    return steps


@dataclass(frozen=True)
class DemonstrationIdentity:
    """Which task a recording shows and what it holds, without the replay.

    Attributes:
        kind: What the demonstration does.
        recognition: How ``kind`` was decided, with the evidence.
        tool: A scoop's tool (declared or estimated); ``None`` for pours.
    """

    kind: TaskKind
    recognition: TaskRecognition | None
    tool: Tool | None


def _identify(
    demo: Demonstration, T_path: np.ndarray, opt: TransferOptions, task: TaskKind | str | None
) -> tuple[TaskRecognition, Held]:
    recognition = recognise_task(
        demo, T_path, declared=task, tilt_threshold_deg=opt.checks.tilt_threshold_deg
    )
    return recognition, rules_for(recognition.kind).demo_held(demo, T_path, opt)


def identify_demonstration(
    demo: Demonstration,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
    task: TaskKind | str | None = None,
) -> DemonstrationIdentity:
    """The task kind, its recognition and the tool of a demonstration, as
    :func:`prepare_demonstration` finds them (forward kinematics and recognition only: no
    guiding poses, replay or C-frames)."""
    opt = options or TransferOptions()
    arm = arm or load_left_arm()
    T_path = arm.fk_batch(np.asarray(demo.recording.q_left, dtype=float))
    recognition, held = _identify(demo, T_path, opt, task)
    return DemonstrationIdentity(recognition.kind, recognition, held.tool)


def prepare_demonstration(
    demo: Demonstration,
    options: TransferOptions | None = None,
    arm: BaxterLeftArm | None = None,
    task: TaskKind | str | None = None,
) -> PreparedDemonstration:
    """Forward kinematics, task recognition, guiding poses, replay, C-frames and checks of a
    demonstration.

    Args:
        task: Declare the task kind (overrides ``task.json`` and the recognition).
    """
    opt = options or TransferOptions()
    arm = arm or load_left_arm()
    Q = np.asarray(demo.recording.q_left, dtype=float)
    T_path = arm.fk_batch(Q)
    T_W_Bs = np.asarray(demo.T_world_passive)
    recognition, held = _identify(demo, T_path, opt, task)
    rules = rules_for(recognition.kind)
    task_rows = rules.task_rows(demo, held, T_path, opt.checks)
    guiding = guiding_poses(
        T_path,
        T_W_Bs,
        opt.segmentation,
        demo.task.passive.h,
        keep_rows=task_rows if opt.roi_keeps_pour else None,
    )
    check_replay_budget(T_path[0], guiding.T_world_gripper, len(Q), opt.motion)
    replay = plan_through_poses(arm, Q[0], guiding.T_world_gripper, opt.motion)
    # The lip is searched on the replay (the reconstruction through Γᵈ, Step 3) and, should
    # that stop early, on the recording itself.
    source = replay.T_world_gripper if replay.converged else T_path
    cframes = rules.demo_cframes(demo, held, source)
    recorded = rules.check(
        T_path, held, cframes.T_primary_cframe, demo.task.passive, T_W_Bs, opt.checks
    )
    task_rows.flags.writeable = False
    warnings = rules.warnings(demo, held, T_path, recorded, opt.checks)
    if recognition.warning:
        warnings = (recognition.warning, *warnings)
    return PreparedDemonstration(
        demo=demo,
        T_world_gripper=T_path,
        guiding=guiding,
        replay=replay,
        cframes=cframes,
        T_gripper_primary=held.T_gripper_held,
        segmentation=opt.segmentation,
        pour_rows=task_rows,
        recorded=recorded,
        warnings=warnings,
        kind=recognition.kind,
        recognition=recognition,
        tool=held.tool,
    )
