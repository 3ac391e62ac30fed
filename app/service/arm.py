"""The calling thread's arm model (pinocchio data is not shared between threads)."""

from __future__ import annotations

import threading

from planner.robot import BaxterLeftArm

__all__ = ["thread_arm"]

_local = threading.local()


def thread_arm() -> BaxterLeftArm:
    """This thread's :class:`~planner.robot.BaxterLeftArm`, made on first use."""
    arm: BaxterLeftArm | None = getattr(_local, "arm", None)
    if arm is None:
        arm = BaxterLeftArm()
        _local.arm = arm
    return arm
