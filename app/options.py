"""What a planning request may tune, as the service and its workers take it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from planner.checks import CheckOptions
from planner.defaults import TILT_THRESHOLD_DEG
from planner.motion import MotionOptions
from planner.transfer import TransferOptions

__all__ = ["PlanningOptions"]


@dataclass(frozen=True)
class PlanningOptions:
    """The API's ``options`` of a plan request.

    Attributes:
        tilt_threshold_deg: Tilt from vertical at which the primary pours [deg].
        reroute: Let the planner re-route the approach to the first guiding pose through
            another arm configuration when joint limits stop the screws.
    """

    tilt_threshold_deg: float = TILT_THRESHOLD_DEG
    reroute: bool = True

    def transfer_options(self) -> TransferOptions:
        return TransferOptions(
            motion=MotionOptions() if self.reroute else MotionOptions(reroute_attempts=0),
            checks=CheckOptions(tilt_threshold_deg=float(self.tilt_threshold_deg)),
        )

    def to_json(self) -> dict[str, Any]:
        return {"tilt_threshold_deg": float(self.tilt_threshold_deg), "reroute": self.reroute}
