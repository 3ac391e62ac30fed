"""Time parametrisation for the robot: limits, rest at both ends, 100 Hz, the planned path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import PLAYBACK_LIMIT_RTOL, PLAYBACK_STEP_ATOL_S, python_output
from scipy.interpolate import CubicSpline

from planner.errors import InvalidInputError
from planner.robot import ACCELERATION_LIMIT, JOINT_UPPER, START_CONFIGURATION, VELOCITY_LIMIT
from planner.timing import SAMPLE_PERIOD_S, scaled_limits, time_parametrize


def _wandering_path(seed: int, rows: int = 120, step_rad: float = 0.01) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return START_CONFIGURATION + np.cumsum(rng.normal(0.0, step_rad, (rows, 7)), axis=0)


def _peaks(q: np.ndarray, speed_fraction: float) -> tuple[float, float]:
    """Peak |Δq/Δt| and |Δ²q/Δt²| over the scaled limits, differentiated here (not by the
    module under test)."""
    v = np.diff(q, axis=0) / SAMPLE_PERIOD_S
    a = np.diff(v, axis=0) / SAMPLE_PERIOD_S
    return (
        float(np.max(np.abs(v) / (speed_fraction * VELOCITY_LIMIT))),
        float(np.max(np.abs(a) / (speed_fraction * ACCELERATION_LIMIT))),
    )


@pytest.mark.parametrize("speed_fraction", [0.1, 0.3, 1.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_samples_stay_within_the_scaled_limits(seed: int, speed_fraction: float) -> None:
    q = _wandering_path(seed)
    timing = time_parametrize(q, speed_fraction)
    peak_v, peak_a = _peaks(timing.q, speed_fraction)
    assert peak_v <= 1.0 + PLAYBACK_LIMIT_RTOL and peak_a <= 1.0 + PLAYBACK_LIMIT_RTOL
    # … and not far below them: the parametrisation is time-optimal, not just slow.
    assert max(peak_v, peak_a) > 0.9
    assert np.allclose(np.diff(timing.time_s), SAMPLE_PERIOD_S, rtol=0, atol=PLAYBACK_STEP_ATOL_S)
    assert timing.time_s[0] == 0.0


def test_slower_speed_takes_longer() -> None:
    q = _wandering_path(2)
    durations = [time_parametrize(q, f).duration_s for f in (1.0, 0.3, 0.1)]
    assert durations[0] < durations[1] < durations[2]


def test_starts_and_ends_at_rest_on_the_path_ends() -> None:
    q = _wandering_path(3)
    timing = time_parametrize(q)
    np.testing.assert_array_equal(timing.q[0], q[0])
    np.testing.assert_array_equal(timing.q[1], q[0])
    np.testing.assert_array_equal(timing.q[-1], q[-1])
    np.testing.assert_array_equal(timing.q[-2], q[-1])


def test_playback_passes_through_every_planned_row_at_its_time() -> None:
    q = _wandering_path(4)
    timing = time_parametrize(q)
    assert np.all(np.diff(timing.row_time_s) > 0)
    at_rows = np.column_stack(
        [np.interp(timing.row_time_s, timing.time_s, timing.q[:, j]) for j in range(7)]
    )
    # Linear interpolation between 10 ms samples: error ≤ a·dt²/8 ≈ 4e-6 rad at 30 % speed.
    np.testing.assert_allclose(at_rows, q, atol=1e-5)


def test_repeated_rows_and_a_still_path() -> None:
    q = _wandering_path(5, rows=30)
    doubled = np.repeat(q, 2, axis=0)  # every row twice, as a settling planner may give
    timing = time_parametrize(doubled)
    assert _peaks(timing.q, 0.3)[1] <= 1.0 + PLAYBACK_LIMIT_RTOL
    assert timing.row_time_s.shape == (60,)
    still = time_parametrize(np.repeat(q[:1], 5, axis=0))
    assert len(still.q) == 2 and np.all(still.q == q[0]) and still.duration_s == SAMPLE_PERIOD_S


@pytest.mark.parametrize(
    ("q", "speed", "message"),
    [
        (np.zeros((5, 6)), 0.3, "shape"),
        (np.full((5, 7), np.nan), 0.3, "NaN"),
        (np.zeros((5, 7)), 0.0, "speed fraction"),
        (np.zeros((5, 7)), 1.5, "speed fraction"),
    ],
)
def test_bad_input_is_rejected(q: np.ndarray, speed: float, message: str) -> None:
    with pytest.raises(InvalidInputError, match=message):
        time_parametrize(q, speed)


def test_limits_scale_with_the_speed_fraction() -> None:
    v, a = scaled_limits(0.3)
    np.testing.assert_allclose(v, 0.3 * VELOCITY_LIMIT)
    np.testing.assert_allclose(a, 0.3 * ACCELERATION_LIMIT)


def test_a_joint_saturated_at_its_limit_stays_within_it() -> None:
    """The planner holds a joint at its limit (minus a margin) after ramping it there in big
    steps while the others keep moving: a cubic spline through such a corner overshoots the
    limit; the playback must not."""
    rows = 40
    q = np.tile(START_CONFIGURATION, (rows, 1))
    top = JOINT_UPPER[1] - 0.001
    q[:, 1] = np.minimum(START_CONFIGURATION[1] + 0.08 * np.arange(rows), top)
    q[:, 0] += 0.03 * np.arange(rows)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))]
    dense = CubicSpline(s, q)(np.linspace(0.0, s[-1], 20_000))
    assert dense[:, 1].max() > JOINT_UPPER[1]  # the corner a plain spline cannot take
    timing = time_parametrize(q)
    assert timing.q[:, 1].max() <= top
    peak_v, peak_a = _peaks(timing.q, 0.3)
    assert peak_v <= 1.0 + PLAYBACK_LIMIT_RTOL and peak_a <= 1.0 + PLAYBACK_LIMIT_RTOL


def test_a_path_timed_again_at_the_same_speed_is_read_from_the_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import planner.timing as timing

    q = _wandering_path(3)
    first = timing.time_parametrize_cached(q, 0.5, directory=tmp_path)
    direct = time_parametrize(q, 0.5)
    for name in ("time_s", "q", "row_time_s", "velocity_limit", "acceleration_limit"):
        assert np.array_equal(getattr(first, name), getattr(direct, name))
    assert len(list(tmp_path.glob("*.pickle"))) == 1

    def fail(*_: object) -> None:
        raise AssertionError("timed again")

    monkeypatch.setattr(timing, "time_parametrize", fail)
    again = timing.time_parametrize_cached(q.copy(), 0.5, directory=tmp_path)  # same content
    assert np.array_equal(again.q, first.q) and again.speed_fraction == 0.5
    with pytest.raises(AssertionError, match="timed again"):  # another speed, another entry
        timing.time_parametrize_cached(q, 0.6, directory=tmp_path)
    with pytest.raises(AssertionError, match="timed again"):  # another path
        timing.time_parametrize_cached(q + 1e-9, 0.5, directory=tmp_path)


def test_importing_the_timing_loads_no_toppra() -> None:
    code = "import sys, planner.timing; print(sorted({'toppra', 'scipy'} & set(sys.modules)))"
    assert python_output(code) == "[]"
