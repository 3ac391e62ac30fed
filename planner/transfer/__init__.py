"""Transfer a demonstration to a new task instance and plan it (REFERENCE §1 Steps 1–4).

One module a step:

- :mod:`~planner.transfer.types` — the method, the new task instance, the options, the
  prepared demonstration, the plan and its report;
- :mod:`~planner.transfer.prepare` — the per-demonstration work done once (forward
  kinematics, segmentation into guiding poses, replay through them, demonstration C-frames,
  checks of the recorded path);
- :mod:`~planner.transfer.poses` — the paper's Step 4: the guiding poses moved to the
  instance between C-frames, or relative to the passive's base (the baseline of Mahalingam
  et al.), with the repairs of the candidate search;
- :mod:`~planner.transfer.search` — :func:`plan_transfer`: candidates transferred, planned
  with ScLERP and checked until one passes every check.

What a task kind decides (its held object, C-frames, checks and words) comes from its rules in
:mod:`planner.tasks` (``pour``, ``scoop``); this package does not branch on the kind.
"""

from __future__ import annotations

from planner.tasks.pour import POUR_FIT_FRACTION, clearance_lift, lip_options, pour_scale
from planner.transfer.poses import transfer_guiding_poses
from planner.transfer.prepare import (
    DemonstrationIdentity,
    check_replay_budget,
    identify_demonstration,
    prepare_demonstration,
)
from planner.transfer.search import plan_transfer
from planner.transfer.types import (
    CLEARANCE_RETRY_M,
    LIFTS_M,
    MAX_CANDIDATES,
    MAX_PASSIVE_DISTANCE_M,
    REPLAY_MIN_STEPS,
    REPLAY_STEPS_PER_ROW,
    ROI_FACTOR,
    Method,
    Plan,
    PlanReport,
    PreparedDemonstration,
    Repair,
    TaskInstance,
    TransferOptions,
    TransferredPoses,
)

__all__ = [
    "CLEARANCE_RETRY_M",
    "LIFTS_M",
    "MAX_CANDIDATES",
    "MAX_PASSIVE_DISTANCE_M",
    "POUR_FIT_FRACTION",
    "REPLAY_MIN_STEPS",
    "REPLAY_STEPS_PER_ROW",
    "ROI_FACTOR",
    "DemonstrationIdentity",
    "Method",
    "Plan",
    "PlanReport",
    "PreparedDemonstration",
    "Repair",
    "TaskInstance",
    "TransferOptions",
    "TransferredPoses",
    "check_replay_budget",
    "clearance_lift",
    "identify_demonstration",
    "lip_options",
    "plan_transfer",
    "pour_scale",
    "prepare_demonstration",
    "transfer_guiding_poses",
]
