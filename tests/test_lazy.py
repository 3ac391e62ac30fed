"""Libraries imported on first use (:mod:`planner.lazy`)."""

from __future__ import annotations

import subprocess
import sys
import types
from typing import Any

from planner.lazy import lazy_module


def test_the_stand_in_imports_on_first_read_and_takes_the_modules_place() -> None:
    namespace: dict[str, Any] = {}
    namespace["mod"] = lazy_module("json", namespace)
    namespace["other"] = 1
    stand_in = namespace["mod"]
    assert type(stand_in) is not types.ModuleType
    assert stand_in.dumps([1]) == "[1]"  # the first read imports the module
    import json

    assert namespace["mod"] is json and namespace["other"] == 1
    assert stand_in.loads("2") == 2  # a reference kept to the stand-in still works


def test_reading_the_robots_limits_imports_no_pinocchio_until_the_arm_is_used() -> None:
    code = (
        "import sys\n"
        "import planner.robot as robot\n"
        "print('pinocchio' in sys.modules, type(robot.pin).__name__, robot.JOINT_NAMES[0])\n"
        "robot.load_left_arm().fk(robot.START_CONFIGURATION)\n"
        "print('pinocchio' in sys.modules, robot.pin is sys.modules['pinocchio'])\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["False _LazyModule left_s0", "True True"]
