"""The planner's errors: one root, picklable across worker processes."""

from __future__ import annotations

import pickle

import pytest

from planner.errors import (
    DemonstrationFormatError,
    InvalidInputError,
    JointLimitError,
    PlannerError,
    UnknownPresetError,
)


@pytest.mark.parametrize(
    "error",
    [
        DemonstrationFormatError("a/joint_angles.csv", "ragged row", 7),
        DemonstrationFormatError("a/object_poses.csv", "not a rigid transform"),
        UnknownPresetError("soup", ["bowl", "plate"]),
        InvalidInputError("bad"),
        JointLimitError("goal pose 2: stuck", None),
    ],
)
def test_errors_survive_pickling(error: PlannerError) -> None:
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error) and str(copy) == str(error)
    assert isinstance(copy, PlannerError)
