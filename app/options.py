"""What a planning request may tune, as the service and its workers take it."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from planner.cframes import LipRule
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
        lip_rule: How the new primary's lip is chosen (:class:`~planner.cframes.LipRule`).
        candidate_search: Try other lips, headings, lifts and a narrowed pour when the first
            C-frame plan fails a check.
        allow_non_pour: Plan even if the demonstration does not look like a pour into its
            passive.
    """

    tilt_threshold_deg: float = TILT_THRESHOLD_DEG
    reroute: bool = True
    lip_rule: LipRule = LipRule.DEMONSTRATION
    candidate_search: bool = True
    allow_non_pour: bool = False

    def transfer_options(self) -> TransferOptions:
        return TransferOptions(
            motion=MotionOptions() if self.reroute else MotionOptions(reroute_attempts=0),
            checks=CheckOptions(tilt_threshold_deg=float(self.tilt_threshold_deg)),
            lip_rule=LipRule(self.lip_rule),
            candidate_search=self.candidate_search,
            allow_non_pour=self.allow_non_pour,
        )

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> PlanningOptions:
        """The options of :meth:`to_json`'s layout (missing keys take their defaults)."""
        fields = {k: obj[k] for k in cls.__dataclass_fields__ if k in obj}
        if "lip_rule" in fields:
            fields["lip_rule"] = LipRule(fields["lip_rule"])
        return cls(**fields)

    def to_json(self) -> dict[str, Any]:
        return {
            "tilt_threshold_deg": float(self.tilt_threshold_deg),
            "reroute": self.reroute,
            "lip_rule": LipRule(self.lip_rule).value,
            "candidate_search": self.candidate_search,
            "allow_non_pour": self.allow_non_pour,
        }
