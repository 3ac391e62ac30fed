"""What a plan request may choose, each option with its default and bounds written once.

:class:`PlanningOptions` holds what a person tunes (the tilt threshold, re-routing, the lip
rule, the candidate search, planning a recording that does not look like its task) and
:class:`PassivePlacement` where the passive stands on the table; both are checked when they
are built, so a value that exists is a valid one. Every front end builds them: the REST API's
request models (``app/api/schemas/requests.py``, whose fields, defaults and bounds
``tests/api/test_schemas.py`` holds equal to these), the command line (``app/cli/plan.py``:
one line on stderr and exit status 2 for a bad value) and the study's variants
(``planner/study/worker.py``).

Rules stated once:

- the tilt threshold is a finite number of degrees in the open range
  :data:`TILT_THRESHOLD_RANGE_DEG`: 0° would pour upright, 180° never;
- the passive's base (x, y) lies in the table's workspace
  (:func:`planner.workspace.check_passive_xy`);
- the passive's yaw lies in :data:`YAW_RANGE_RAD`, one turn either way; it is not wrapped,
  since a yaw past a turn is most likely degrees typed as radians.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from planner.cframes import LipRule
from planner.checks import CheckOptions
from planner.containers import Container
from planner.defaults import TILT_THRESHOLD_DEG
from planner.errors import InvalidInputError, parse_choice
from planner.motion import MotionOptions
from planner.segmentation import SegmentationOptions
from planner.tools import Tool
from planner.transfer import TaskInstance, TransferOptions
from planner.workspace import check_passive_xy

__all__ = [
    "TILT_THRESHOLD_RANGE_DEG",
    "YAW_RANGE_RAD",
    "InvalidOptionError",
    "PassivePlacement",
    "PlanningOptions",
    "check_tilt_threshold",
    "motion_options",
]

# A pouring tilt from vertical lies strictly inside this range [deg].
TILT_THRESHOLD_RANGE_DEG: tuple[float, float] = (0.0, 180.0)
# The passive's yaw about +Z lies in this range, bounds included [rad].
YAW_RANGE_RAD: tuple[float, float] = (-2 * math.pi, 2 * math.pi)


class InvalidOptionError(InvalidInputError):
    """One option of a plan request has a value it may not take.

    Attributes:
        option: The option's field name (``tilt_threshold_deg``), so a front end can name its
            own spelling of it (``--tilt-threshold``).
        value: The value given.
        problem: What it must be, in words (``must be a finite number of degrees in (0, 180)``).
    """

    def __init__(self, option: str, value: object, problem: str) -> None:
        self.option = option
        self.value = value
        self.problem = problem
        super().__init__(f"{option} {problem}, got {value!r}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.option, self.value, self.problem))


def _is_number(value: object) -> bool:
    return isinstance(value, int | float | np.floating | np.integer) and not isinstance(value, bool)


def check_tilt_threshold(tilt_threshold_deg: object) -> float:
    """The tilt threshold as a float [deg].

    Raises:
        InvalidOptionError: Not a finite number inside :data:`TILT_THRESHOLD_RANGE_DEG`.
    """
    lo, hi = TILT_THRESHOLD_RANGE_DEG
    tilt = tilt_threshold_deg
    if not (_is_number(tilt) and math.isfinite(tilt) and lo < tilt < hi):  # type: ignore[arg-type, operator]
        raise InvalidOptionError(
            "tilt_threshold_deg", tilt, f"must be a finite number of degrees in ({lo:g}, {hi:g})"
        )
    return float(tilt)  # type: ignore[arg-type]


def _check_flag(option: str, value: object) -> None:
    if not isinstance(value, bool | np.bool_):
        raise InvalidOptionError(option, value, "must be true or false")


def motion_options(reroute: bool) -> MotionOptions:
    """The tracker's options: its defaults, with re-routing of the first approach turned off
    unless ``reroute``."""
    return MotionOptions() if reroute else MotionOptions(reroute_attempts=0)


@dataclass(frozen=True)
class PlanningOptions:
    """What a plan request may tune (the API's ``options``, the CLI's flags, a study variant).

    Attributes:
        tilt_threshold_deg: Tilt from vertical at which the primary pours [deg], in
            :data:`TILT_THRESHOLD_RANGE_DEG` (bounds excluded).
        reroute: Let the planner re-route the approach to the first guiding pose through
            another arm configuration when joint limits stop the screws.
        lip_rule: How the new primary's lip is chosen (:class:`~planner.cframes.LipRule`, or
            its value).
        candidate_search: Try other lips, headings, lifts and a narrowed pour when the first
            C-frame plan fails a check.
        allow_non_pour: Plan even if the demonstration does not look like its task (a pour
            into its passive, a scoop from it).

    Raises:
        InvalidOptionError: A value out of its range, or a flag that is not a bool.
        InvalidInputError: An unknown lip rule (the message lists the valid ones).
    """

    tilt_threshold_deg: float = TILT_THRESHOLD_DEG
    reroute: bool = True
    lip_rule: LipRule = LipRule.DEMONSTRATION
    candidate_search: bool = True
    allow_non_pour: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "tilt_threshold_deg", check_tilt_threshold(self.tilt_threshold_deg)
        )
        object.__setattr__(self, "lip_rule", parse_choice(LipRule, self.lip_rule, "lip rule"))
        for name in ("reroute", "candidate_search", "allow_non_pour"):
            _check_flag(name, getattr(self, name))
            object.__setattr__(self, name, bool(getattr(self, name)))

    def transfer_options(self, segmentation: SegmentationOptions | None = None) -> TransferOptions:
        """The planner's options of these choices (``segmentation``: the transfer's default
        region of interest unless given)."""
        options = TransferOptions(
            motion=motion_options(self.reroute),
            checks=CheckOptions(tilt_threshold_deg=self.tilt_threshold_deg),
            lip_rule=self.lip_rule,
            candidate_search=self.candidate_search,
            allow_non_pour=self.allow_non_pour,
        )
        return options if segmentation is None else replace(options, segmentation=segmentation)

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> PlanningOptions:
        """The options of :meth:`to_json`'s layout (missing keys take their defaults).

        Raises:
            InvalidOptionError: A bad value (unknown keys are ignored).
        """
        return cls(**{f.name: obj[f.name] for f in fields(cls) if f.name in obj})

    def to_json(self) -> dict[str, Any]:
        return {
            "tilt_threshold_deg": self.tilt_threshold_deg,
            "reroute": self.reroute,
            "lip_rule": self.lip_rule.value,
            "candidate_search": self.candidate_search,
            "allow_non_pour": self.allow_non_pour,
        }


@dataclass(frozen=True)
class PassivePlacement:
    """Where a request puts the passive: its base on the table at (x, y), turned about +Z.

    Attributes:
        x_m: Base x in Baxter's base frame [m], in the workspace.
        y_m: Base y [m], in the workspace.
        yaw_rad: Rotation about +Z [rad], in :data:`YAW_RANGE_RAD`.

    Raises:
        InvalidOptionError: A number that is not finite, or a yaw out of its range.
        OffTableError: (x, y) off the table's workspace.
    """

    x_m: float
    y_m: float
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "yaw_rad"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value)):
                raise InvalidOptionError(name, value, "must be a finite number")
            object.__setattr__(self, name, float(value))
        check_passive_xy(self.x_m, self.y_m)
        lo, hi = YAW_RANGE_RAD
        if not lo <= self.yaw_rad <= hi:
            raise InvalidOptionError(
                "yaw_rad",
                self.yaw_rad,
                f"must be in [{lo:.4f}, {hi:.4f}] rad (one turn either way; degrees given?)",
            )

    def instance(
        self,
        primary: Container,
        passive: Container,
        q_start: np.ndarray | None = None,
        tool: Tool | None = None,
    ) -> TaskInstance:
        """The task instance with the passive standing here."""
        return TaskInstance.on_table(
            primary, passive, self.x_m, self.y_m, self.yaw_rad, q_start=q_start, tool=tool
        )
