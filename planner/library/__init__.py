"""Plan from a library of demonstrations and say where on the table the library works.

One concept per module, imported in this order (none imports a later one;
``tests/library/test_layout.py`` holds it): :mod:`~planner.library.errors`,
:mod:`~planner.library.library` (the recordings, one task kind),
:mod:`~planner.library.regions` (the workspace's regions), :mod:`~planner.library.outcomes`
(what became of one recording on one instance), :mod:`~planner.library.ranking` (the order to
try them), :mod:`~planner.library.plan` (:func:`plan_from_library`),
:mod:`~planner.library.document` (a library plan as JSON), :mod:`~planner.library.bounds`
(one-sided lower confidence bounds), :mod:`~planner.library.sampling` (the seeded instances
of a region), :mod:`~planner.library.config` (what an evaluation runs, its digest),
:mod:`~planner.library.results` (the resumable rows), :mod:`~planner.library.coverage`
(regions, bounds, recordings, the next demonstration), :mod:`~planner.library.selection` (how
many recordings a workspace needs), :mod:`~planner.library.figures`,
:mod:`~planner.library.report` (``coverage.json``, ``REPORT.md``),
:mod:`~planner.library.evaluate` (an evaluation on the study's backends).
"""

from planner.library.errors import LibraryError, MixedTaskKindsError, NoLibraryPlanError
from planner.library.library import DemonstrationLibrary, find_demonstration_folders
from planner.library.outcomes import AttemptOutcome, FailureKind, failure_kind, plan_quality
from planner.library.plan import LibraryAttempt, LibraryBudget, LibraryPlan, plan_from_library
from planner.library.ranking import (
    RankedDemonstration,
    SuccessPrior,
    pose_distance,
    rank_demonstrations,
    recorded_pose,
)
from planner.library.regions import DEFAULT_REGIONS, Region, RegionGrid

__all__ = [
    "DEFAULT_REGIONS",
    "AttemptOutcome",
    "DemonstrationLibrary",
    "FailureKind",
    "LibraryAttempt",
    "LibraryBudget",
    "LibraryError",
    "LibraryPlan",
    "MixedTaskKindsError",
    "NoLibraryPlanError",
    "RankedDemonstration",
    "Region",
    "RegionGrid",
    "SuccessPrior",
    "failure_kind",
    "find_demonstration_folders",
    "plan_from_library",
    "plan_quality",
    "pose_distance",
    "rank_demonstrations",
    "recorded_pose",
]
