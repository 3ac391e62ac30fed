"""planner.options: the plan options and the passive's placement, checked when built."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from planner.cframes import LipRule
from planner.errors import InvalidInputError
from planner.options import (
    TILT_THRESHOLD_RANGE_DEG,
    YAW_RANGE_RAD,
    InvalidOptionError,
    PassivePlacement,
    PlanningOptions,
    motion_options,
)
from planner.presets import get_preset
from planner.robot import PASSIVE_WORKSPACE_X_M, PASSIVE_WORKSPACE_Y_M, TABLE_Z_M
from planner.workspace import OffTableError

X_MID, Y_MID = float(np.mean(PASSIVE_WORKSPACE_X_M)), float(np.mean(PASSIVE_WORKSPACE_Y_M))


@pytest.mark.parametrize("tilt", [0.0, 180.0, -5.0, 200.0, math.nan, math.inf, "40", None, True])
def test_a_tilt_outside_the_open_range_is_refused_naming_the_option(tilt: object) -> None:
    match = r"tilt_threshold_deg must be .* in \(0, 180\)"
    with pytest.raises(InvalidOptionError, match=match) as e:
        PlanningOptions(tilt_threshold_deg=tilt)  # type: ignore[arg-type]
    assert e.value.option == "tilt_threshold_deg"
    assert isinstance(e.value, InvalidInputError)  # a 4xx for the API, exit 2 for the CLI


def test_the_tilt_range_is_open_and_its_inside_is_accepted() -> None:
    lo, hi = TILT_THRESHOLD_RANGE_DEG
    for tilt in (math.nextafter(lo, hi), 40, np.float64(90.0), math.nextafter(hi, lo)):
        assert PlanningOptions(tilt_threshold_deg=tilt).tilt_threshold_deg == float(tilt)
    assert type(PlanningOptions(tilt_threshold_deg=40).tilt_threshold_deg) is float


@pytest.mark.parametrize("flag", ["reroute", "candidate_search", "allow_non_pour"])
def test_a_flag_must_be_a_bool(flag: str) -> None:
    with pytest.raises(InvalidOptionError, match=f"{flag} must be true or false"):
        PlanningOptions(**{flag: "yes"})  # type: ignore[arg-type]


def test_the_lip_rule_is_parsed_and_an_unknown_one_lists_the_choices() -> None:
    assert PlanningOptions(lip_rule="paper").lip_rule is LipRule.PAPER  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="unknown lip rule 'best'; choose one of: "):
        PlanningOptions(lip_rule="best")  # type: ignore[arg-type]


def test_reroute_off_is_no_reroute_attempts_and_on_keeps_the_default() -> None:
    assert motion_options(False).reroute_attempts == 0
    assert motion_options(True).reroute_attempts > 0
    off = PlanningOptions(reroute=False, tilt_threshold_deg=55.0).transfer_options()
    assert off.motion.reroute_attempts == 0 and off.checks.tilt_threshold_deg == 55.0


def test_the_options_round_trip_through_json_and_a_bad_stored_value_is_refused() -> None:
    opts = PlanningOptions(70.0, False, LipRule.PAPER, False, True)
    assert PlanningOptions.from_json(opts.to_json()) == opts
    assert PlanningOptions.from_json({}) == PlanningOptions()
    with pytest.raises(InvalidOptionError):
        PlanningOptions.from_json({"tilt_threshold_deg": -1.0})


def test_the_option_error_survives_a_process_pool() -> None:
    with pytest.raises(InvalidOptionError) as e:
        PlanningOptions(tilt_threshold_deg=math.inf)
    again = pickle.loads(pickle.dumps(e.value))
    assert (again.option, again.value, str(again)) == ("tilt_threshold_deg", math.inf, str(e.value))


def test_a_placement_in_the_workspace_builds_the_instance_on_the_table() -> None:
    placement = PassivePlacement(X_MID, Y_MID, 0.5)
    can, bowl = get_preset("tomato_soup_can").container, get_preset("bowl").container
    T = placement.instance(can, bowl).T_world_passive
    np.testing.assert_allclose(T[:3, 3], [X_MID, Y_MID, TABLE_Z_M])
    assert math.atan2(T[1, 0], T[0, 0]) == pytest.approx(0.5)


@pytest.mark.parametrize("xy", [(X_MID, 0.9), (0.5, Y_MID), (X_MID, -0.3)])
def test_a_placement_off_the_workspace_is_refused(xy: tuple[float, float]) -> None:
    with pytest.raises(OffTableError, match="off the table workspace"):
        PassivePlacement(*xy)


@pytest.mark.parametrize("field", ["x_m", "y_m", "yaw_rad"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, "0.9", None])
def test_a_placement_number_must_be_finite(field: str, bad: object) -> None:
    values = {"x_m": X_MID, "y_m": Y_MID, "yaw_rad": 0.0, field: bad}
    with pytest.raises(InvalidOptionError, match=f"{field} must be a finite number"):
        PassivePlacement(**values)  # type: ignore[arg-type]


def test_the_yaw_is_bounded_to_a_turn_either_way_not_wrapped() -> None:
    lo, hi = YAW_RANGE_RAD
    assert (lo, hi) == (-2 * math.pi, 2 * math.pi)
    assert PassivePlacement(X_MID, Y_MID, hi).yaw_rad == hi  # bounds included
    assert PassivePlacement(X_MID, Y_MID, lo).yaw_rad == lo
    for yaw in (7.0, -7.0, 90.0):
        with pytest.raises(InvalidOptionError, match="yaw_rad must be in") as e:
            PassivePlacement(X_MID, Y_MID, yaw)
        assert e.value.value == yaw
