"""motion-transfer planner library.

The pipeline, one module a step: :mod:`~planner.demonstration` (read a recording) →
:mod:`~planner.tasks.recognise` (pour or scoop?) → :mod:`~planner.segmentation` (guiding
poses) → :mod:`~planner.cframes` (motion-transfer frames) → :mod:`~planner.transfer` (move the
guiding poses to a new instance and plan with :mod:`~planner.motion`) →
:mod:`~planner.checks` (collisions, pouring in, tilt) → :mod:`~planner.export` (JSON and
Baxter playback CSV). What differs between task kinds — the held object, its C-frames, its
checks and words — is in :mod:`~planner.tasks` (``pour``, ``scoop``); the scooping tools in
:mod:`~planner.tools`.

The names below are imported on first use (PEP 562), so that ``import planner.errors`` (the
command line's ``--help``, the server's error mapping) does not load pinocchio, FCL and the
compiled kernels.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from planner.checks import CheckOptions
    from planner.containers import Container
    from planner.demonstration import Demonstration, read_demonstration
    from planner.errors import InvalidInputError, JointLimitError, PlannerError, UnreachableError
    from planner.grasp import Grasp
    from planner.motion import JointPath, MotionOptions, StopReason, plan_through_poses
    from planner.presets import get_preset, load_presets, parse_container
    from planner.segmentation import GuidingPoses, SegmentationOptions
    from planner.tasks import TaskKind
    from planner.tools import Tool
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

# Public name → module that defines it.
_EXPORTS: dict[str, str] = {
    "CheckOptions": "planner.checks",
    "Container": "planner.containers",
    "Demonstration": "planner.demonstration",
    "Grasp": "planner.grasp",
    "GuidingPoses": "planner.segmentation",
    "InvalidInputError": "planner.errors",
    "JointLimitError": "planner.errors",
    "JointPath": "planner.motion",
    "Method": "planner.transfer",
    "MotionOptions": "planner.motion",
    "Plan": "planner.transfer",
    "PlanReport": "planner.transfer",
    "PlannerError": "planner.errors",
    "PreparedDemonstration": "planner.transfer",
    "SegmentationOptions": "planner.segmentation",
    "StopReason": "planner.motion",
    "TaskInstance": "planner.transfer",
    "TaskKind": "planner.tasks",
    "Tool": "planner.tools",
    "TransferOptions": "planner.transfer",
    "UnreachableError": "planner.errors",
    "get_preset": "planner.presets",
    "load_presets": "planner.presets",
    "parse_container": "planner.presets",
    "plan_through_poses": "planner.motion",
    "plan_transfer": "planner.transfer",
    "prepare_demonstration": "planner.transfer",
    "read_demonstration": "planner.demonstration",
}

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
    "TaskKind",
    "Tool",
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


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'planner' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
