"""Fixtures of the task-kind tests: a scoop made in the tests, prepared once."""

from __future__ import annotations

import pytest

from planner.demonstration import Demonstration
from planner.robot import BaxterLeftArm
from planner.transfer import PreparedDemonstration, prepare_demonstration
from tasks.scoop_fixture import make_scoop


@pytest.fixture(scope="session")
def scoop_demo(arm: BaxterLeftArm) -> Demonstration:
    """A spoon scooping from the default bowl, the tool declared in its task (not the task)."""
    return make_scoop(arm)


@pytest.fixture(scope="session")
def scoop(scoop_demo: Demonstration) -> PreparedDemonstration:
    return prepare_demonstration(scoop_demo)
