"""Time parametrisation of a joint path for the robot: velocity and acceleration limits.

The planner's joint rows are a geometric path. The playback that leaves for a Baxter is that
path in time, computed with TOPP-RA (``toppra``, time-optimal path parametrisation by
reachability analysis) under the joint velocity limits of the URDF and the acceleration
limits of Rethink's MoveIt configuration (:data:`planner.robot.ACCELERATION_LIMIT`), both
scaled by a speed fraction (default :data:`~planner.defaults.PLAYBACK_SPEED_FRACTION`):

- the path is the cubic spline through the joint rows (repeated rows dropped) over their
  cumulative joint-space distance ``s`` [rad], so it passes through every planned row; where
  it would overshoot a joint limit (at a corner where the planner saturated a joint), a
  shape-preserving (PCHIP) interpolant is used instead, which per joint never goes beyond
  the rows it joins;
- TOPP-RA finds the fastest ``ṡ(s)`` from rest to rest on a grid of the rows and
  :data:`_GRID_POINTS` evenly spaced points (its constraints hold at the grid points);
- the trajectory is sampled every :data:`SAMPLE_PERIOD_S` (exactly 100 Hz), with one extra
  row held at each end so that the playback starts and ends at rest;
- the samples are then differentiated by finite differences, as a reader of the CSV would,
  and the clock is stretched (uniformly) until the peak velocity and acceleration are at most
  :data:`_TARGET_FRACTION` of the scaled limits. What leaves is checked, not assumed.

The same :class:`Timing` gives the plan document's row times (the scene's replay clock) and
the CSV rows, so the JSON, the CSV, the API and the scene share one clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planner.defaults import PLAYBACK_RATE_HZ, PLAYBACK_SPEED_FRACTION
from planner.errors import InvalidInputError, PlannerError
from planner.robot import ACCELERATION_LIMIT, JOINT_LOWER, JOINT_UPPER, VELOCITY_LIMIT

if TYPE_CHECKING:  # planner.topp imports toppra (~0.05 s, planner.topp says why): on first use
    from pathlib import Path

    from toppra.interpolator import AbstractGeometricPath


__all__ = [
    "MIN_SPEED_FRACTION",
    "SAMPLE_PERIOD_S",
    "SAMPLE_RATE_HZ",
    "Timing",
    "TimingError",
    "finite_difference_peaks",
    "scaled_limits",
    "time_parametrize",
    "time_parametrize_cached",
]

# Slowest playback: the samples grow as 1 / speed fraction (0.01 plays a 10 s plan in ~17 min,
# 10⁵ rows); a tiny fraction would ask for an endless recording.
MIN_SPEED_FRACTION = 0.01
SAMPLE_RATE_HZ = int(PLAYBACK_RATE_HZ)  # rows per second, as Rethink's recorder writes them
SAMPLE_PERIOD_S = 1.0 / SAMPLE_RATE_HZ
_REPEAT_RAD = 1e-6  # rows closer than this (largest joint) to the last kept one are dropped
# Evenly spaced TOPP-RA grid points, on top of the rows themselves. Measured on 12 C-frame
# plans of the four shipped demonstrations: 1500 points took 84 ms a plan, 600 took 21 ms
# for playbacks 0.4–12 % (median 3 %) longer; 300 took 14 ms but up to 30 % longer. The
# limits hold at any grid: the 100 Hz samples are checked and the clock stretched.
_GRID_POINTS = 600
# The sampled playback must stay within this fraction of the scaled limits (a margin for the
# reader's own rounding); the clock is stretched until it does.
_TARGET_FRACTION = 0.995
_STRETCH_ROUNDS = 8


class TimingError(PlannerError):
    """TOPP-RA found no parametrisation (a bug: rest-to-rest under box limits is feasible)."""


@dataclass(frozen=True)
class Timing:
    """A joint path in time, sampled for playback.

    Attributes:
        time_s: Sample times (T,) [s], ``k / 100`` for k = 0 … T − 1.
        q: Joint rows (T, 7) [rad] at those times; the first two and the last two are equal
            (the playback starts and ends at rest).
        row_time_s: Time at which the trajectory passes each row of the planned path (M,)
            [s], on the clock of ``time_s`` (the scene's replay clock).
        speed_fraction: Fraction of the joint limits the timing was computed for.
        velocity_limit: Scaled velocity limits (7,) [rad/s].
        acceleration_limit: Scaled acceleration limits (7,) [rad/s²].
    """

    time_s: np.ndarray
    q: np.ndarray
    row_time_s: np.ndarray
    speed_fraction: float
    velocity_limit: np.ndarray
    acceleration_limit: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def peak_fractions(self) -> tuple[float, float]:
        """Peak |q̇| and |q̈| of the samples (finite differences) over the scaled limits."""
        return finite_difference_peaks(
            self.q, SAMPLE_PERIOD_S, self.velocity_limit, self.acceleration_limit
        )


def scaled_limits(speed_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity [rad/s] and acceleration [rad/s²] limits (7,) × ``speed_fraction``.

    Raises:
        InvalidInputError: ``speed_fraction`` not in [MIN_SPEED_FRACTION, 1].
    """
    f = speed_fraction
    if not (isinstance(f, int | float) and math.isfinite(f) and MIN_SPEED_FRACTION <= f <= 1.0):
        raise InvalidInputError(f"speed fraction must be in [{MIN_SPEED_FRACTION:g}, 1], got {f!r}")
    return f * VELOCITY_LIMIT, f * ACCELERATION_LIMIT


def finite_difference_peaks(
    q: np.ndarray, dt_s: float, velocity_limit: np.ndarray, acceleration_limit: np.ndarray
) -> tuple[float, float]:
    """Largest ``|Δq/Δt| / v_max`` and ``|Δ²q/Δt²| / a_max`` over joints and rows.

    ``q`` (T, 7) [rad] sampled every ``dt_s`` [s]; the limits (7,) in rad/s and rad/s².
    """
    q = np.asarray(q, dtype=float)
    v = np.abs(np.diff(q, axis=0)) / dt_s / velocity_limit if len(q) > 1 else np.zeros(1)
    a = np.abs(np.diff(q, 2, axis=0)) / dt_s**2 / acceleration_limit if len(q) > 2 else v * 0
    return float(np.max(v, initial=0.0)), float(np.max(a, initial=0.0))


def _thin(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows kept for the spline (always the first and the last) and, for every row, its
    path parameter ``s`` [rad] (the cumulative distance of the kept rows)."""
    keep = [0]
    for i in range(1, len(q)):
        if np.max(np.abs(q[i] - q[keep[-1]])) >= _REPEAT_RAD:
            keep.append(i)
    if keep[-1] != len(q) - 1:
        keep[-1] = len(q) - 1  # the last row ends the path (within _REPEAT_RAD of it)
    kept = np.array(keep)
    s_kept = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q[kept], axis=0), axis=1))]
    # A dropped row is within _REPEAT_RAD of the kept row before it: it takes that s.
    owner = np.searchsorted(kept, np.arange(len(q)), side="right") - 1
    return kept, s_kept[owner]


def time_parametrize(q: np.ndarray, speed_fraction: float = PLAYBACK_SPEED_FRACTION) -> Timing:
    """Time-parametrise a joint path (M, 7) [rad] from rest to rest, sampled at 100 Hz.

    Raises:
        InvalidInputError: Not an (M, 7) array of finite values, or a bad speed fraction.
        TimingError: TOPP-RA failed (should not happen).
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 7 or len(q) == 0:
        raise InvalidInputError(f"joint path must have shape (M, 7), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidInputError("joint path contains NaN or infinite values")
    v_max, a_max = scaled_limits(speed_fraction)
    kept, s_rows = _thin(q)
    if len(kept) < 2:  # nothing moves: hold the row (the recorder layout needs two samples)
        rows = np.repeat(q[:1], 2, axis=0)
        return Timing(
            np.arange(2) / SAMPLE_RATE_HZ, rows, np.zeros(len(q)), speed_fraction, v_max, a_max
        )
    s_kept = s_rows[kept]
    # Joint range the playback must keep: the URDF limits (or the rows, if they are outside).
    lo = np.minimum(JOINT_LOWER, q.min(axis=0))
    hi = np.maximum(JOINT_UPPER, q.max(axis=0))
    from planner import topp

    rows, t_rows = _sampled(topp.spline_path(s_kept, q[kept]), s_rows, v_max, a_max)
    if np.any(rows < lo) or np.any(rows > hi):
        # The cubic spline overshoots a corner where the planner saturated a joint at its
        # limit: use the shape-preserving path (slower, but never beyond the rows).
        shape_preserving = topp.shape_preserving_path(s_kept, q[kept])
        rows, t_rows = _sampled(shape_preserving, s_rows, v_max, a_max)
    rows[[0, 1]], rows[[-2, -1]] = q[0], q[-1]  # the path's ends exactly
    return Timing(
        time_s=np.arange(len(rows)) / SAMPLE_RATE_HZ,
        q=rows,
        row_time_s=t_rows,
        speed_fraction=float(speed_fraction),
        velocity_limit=v_max,
        acceleration_limit=a_max,
    )


def time_parametrize_cached(
    q: np.ndarray,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
    *,
    directory: Path | bool | None = True,
) -> Timing:
    """:func:`time_parametrize`, from the disk cache of :mod:`planner.prepared_cache` when
    the same path was timed at the same speed by the same code (a command line planning the
    same instance again then needs no TOPP-RA: ~0.05 s of imports and ~0.05 s a path). For one-off
    callers: every distinct path is an entry of the cache (~0.1 MB for a 20 s playback)."""
    from planner.prepared_cache import value_cached

    rows = np.ascontiguousarray(q, dtype=float)
    return value_cached(
        "timing",
        Timing,
        lambda: time_parametrize(rows, speed_fraction),
        (rows, speed_fraction),
        directory=directory,
    )


def _sampled(
    path: AbstractGeometricPath, s_rows: np.ndarray, v_max: np.ndarray, a_max: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """TOPP-RA along ``path``, sampled at 100 Hz with a held row at each end and the clock
    stretched until the finite differences are within the limits; the rows (T, 7) [rad] and
    the time of the path parameters ``s_rows`` (M,) [s] on the same clock.

    Raises:
        TimingError: TOPP-RA failed, or stretching did not bring the samples within limits.
    """
    from planner import topp

    s_end = float(path.path_interval[1])
    grid = np.union1d(np.unique(s_rows), np.linspace(0.0, s_end, _GRID_POINTS))
    solved = topp.rest_to_rest(path, grid, v_max, a_max)
    if solved is None:
        raise TimingError(f"TOPP-RA found no time parametrisation of a {len(s_rows)}-row path")
    trajectory, sd = solved
    # Time at each grid point under constant path acceleration between them (the
    # parametrizer's own rule): Δt = 2 Δs / (ṡ_i + ṡ_i+1).
    t_grid = np.r_[0.0, np.cumsum(2.0 * np.diff(grid) / (sd[:-1] + sd[1:]))]
    duration = float(trajectory.duration)
    stretch = 1.0
    for _ in range(_STRETCH_ROUNDS):
        samples = math.ceil(stretch * duration * SAMPLE_RATE_HZ - 1e-9)
        t_motion = np.minimum(np.arange(samples + 1) / SAMPLE_RATE_HZ / stretch, duration)
        moving = np.asarray(trajectory(t_motion), dtype=float)
        # One row held before and after the motion: the playback starts and ends at rest.
        rows = np.vstack([moving[:1], moving, moving[-1:]])
        peak_v, peak_a = finite_difference_peaks(rows, SAMPLE_PERIOD_S, v_max, a_max)
        worst = max(peak_v, math.sqrt(peak_a))
        if worst <= _TARGET_FRACTION:
            return rows, SAMPLE_PERIOD_S + stretch * np.interp(s_rows, grid, t_grid)
        stretch *= worst / _TARGET_FRACTION * (1.0 + 1e-3)
    raise TimingError(f"the sampled playback stays above the limits ({worst:.3f})")
