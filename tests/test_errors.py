"""The errors: one root for planner and app, picklable across worker processes with their
attributes."""

from __future__ import annotations

import errno
import pickle

import pytest

from app.errors import (
    AppError,
    CliError,
    Conflict,
    NotFound,
    Overloaded,
    PlanTimeout,
    ScenePortInUseError,
    ServiceError,
    StorageError,
)
from planner.errors import (
    DemonstrationFormatError,
    InvalidInputError,
    JointLimitError,
    PlannerError,
    UnknownPresetError,
    UnreachableError,
)


@pytest.mark.parametrize(
    "error",
    [
        DemonstrationFormatError("a/joint_angles.csv", "ragged row", 7),
        DemonstrationFormatError("a/object_poses.csv", "not a rigid transform"),
        UnknownPresetError("soup", ["bowl", "plate"]),
        InvalidInputError("bad"),
        UnreachableError("goal pose 1: no progress", [1, 2]),
        JointLimitError("goal pose 2: stuck", None),
        JointLimitError("stuck", None, "left_w2", 3.05, (-3.059, 3.059), ("left_w2", "left_w0")),
        NotFound("plan 3 not found"),
        Conflict("name taken"),
        Overloaded("busy", 2),
        PlanTimeout("too slow", 5),
        StorageError("storage is closed"),
        ScenePortInUseError(errno.EADDRINUSE, "port 8080 is in use"),
        CliError("--method must be cframe, baseline or both"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_errors_survive_pickling_with_their_attributes(error: PlannerError) -> None:
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error) and str(copy) == str(error)
    assert vars(copy) == vars(error)
    assert isinstance(copy, PlannerError)


def test_app_errors_share_the_planner_root() -> None:
    for cls in (ServiceError, NotFound, Conflict, Overloaded, StorageError, CliError):
        assert issubclass(cls, AppError) and issubclass(cls, PlannerError)
    assert issubclass(ScenePortInUseError, OSError)  # callers that catch OSError still do
    assert ScenePortInUseError(errno.EADDRINUSE, "x").errno == errno.EADDRINUSE


def test_joint_limit_error_names_the_joints_at_their_limits() -> None:
    names = [f"j{i}" for i in range(4)]
    q = [0.0, 0.95, -0.9504, 0.5]
    error = JointLimitError.at_limits("stuck", q, names, [-1] * 4, [1] * 4)
    assert (error.joint, error.value, error.limits) == ("j1", 0.95, (-1.0, 1.0))
    assert error.joints == ("j1", "j2")
    assert str(error) == (
        "stuck (j1 = 0.950 rad is at its limit [-1.000, 1.000] rad; "
        "j2 = -0.950 rad is at its limit [-1.000, 1.000] rad)"
    )
