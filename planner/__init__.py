"""motion-transfer planner library.

The pipeline, one module a step: :mod:`~planner.demonstration` (read a recording) →
:mod:`~planner.segmentation` (guiding poses) → :mod:`~planner.cframes` (motion-transfer
frames) → :mod:`~planner.transfer` (move the guiding poses to a new instance and plan with
:mod:`~planner.motion`) → :mod:`~planner.checks` (collisions, pouring in, tilt) →
:mod:`~planner.export` (JSON and Baxter playback CSV).
"""

from planner.checks import CheckOptions
from planner.containers import Container
from planner.demonstration import Demonstration, read_demonstration
from planner.errors import (
    InvalidInputError,
    JointLimitError,
    PlannerError,
    UnreachableError,
)
from planner.grasp import Grasp
from planner.motion import JointPath, MotionOptions, StopReason, plan_through_poses
from planner.presets import get_preset, load_presets, parse_container
from planner.segmentation import GuidingPoses, SegmentationOptions
from planner.transfer import (
    Method,
    Plan,
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
    prepare_demonstration,
)

__all__ = [
    "CheckOptions",
    "Container",
    "Demonstration",
    "Grasp",
    "GuidingPoses",
    "InvalidInputError",
    "JointLimitError",
    "JointPath",
    "Method",
    "MotionOptions",
    "Plan",
    "PlanReport",
    "PlannerError",
    "PreparedDemonstration",
    "SegmentationOptions",
    "StopReason",
    "TaskInstance",
    "TransferOptions",
    "UnreachableError",
    "get_preset",
    "load_presets",
    "parse_container",
    "plan_through_poses",
    "plan_transfer",
    "prepare_demonstration",
    "read_demonstration",
]
