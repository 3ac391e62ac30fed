"""Constant-screw segmentation of a demonstrated tool path into guiding poses.

REFERENCE §1 Step 1 (Mahalingam et al., ICRA 2023): drop poses closer than 5 mm to the last
kept one, then grow a segment from its start pose; a candidate end is accepted while every
intermediate pose lies within 1.5 cm and a quaternion chordal distance of 0.15 of the ScLERP
curve from start to candidate end (nearest curve point by a 1-D search over τ). The segment
closes at the last accepted end, which starts the next segment, so every segment provably
satisfies the tolerance. Candidate ends grow by doubling and the boundary is bisected (see
:func:`_longest_fit`): O(log L) curve fits per segment instead of L. The first pose plus
every segment end are the guiding poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidInputError
from planner.se3 import invert, log6, screw_curve, screw_curve_positions

__all__ = [
    "GuidingPoses",
    "SegmentationOptions",
    "guiding_poses",
    "region_of_interest",
    "screw_steps",
    "segment_screws",
    "thin_path",
]


@dataclass(frozen=True)
class SegmentationOptions:
    """Thresholds of the segmenter.

    Attributes:
        min_spacing_m: Poses closer than this to the last kept one are dropped [m].
        position_tol_m: Largest distance of an intermediate pose from the screw curve [m].
        rotation_tol: Largest quaternion chordal distance (≈ 0.3 rad for 0.15) [unitless].
        curve_step_m: Spacing of the 1-D search grid over τ along the curve [m].
        roi_factor: When set, keep only the guiding poses from the first to the last one
            within ``roi_factor`` × the closest approach of the tool to the centre of the
            passive's opening (the lab's region of interest); ``None`` keeps every one.
    """

    min_spacing_m: float = 0.005
    position_tol_m: float = 0.015
    rotation_tol: float = 0.15
    curve_step_m: float = 0.004
    roi_factor: float | None = None

    def __post_init__(self) -> None:
        for name in ("min_spacing_m", "position_tol_m", "rotation_tol", "curve_step_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"segmentation option {name} must be > 0, got {value}")
        if self.roi_factor is not None and not (
            math.isfinite(self.roi_factor) and self.roi_factor >= 1.0
        ):
            raise InvalidInputError(f"roi_factor must be ≥ 1 or None, got {self.roi_factor}")

    @property
    def rotation_tol_rad(self) -> float:
        # ‖q1 − q2‖ = 2 sin(θ/4) for unit quaternions on the same hemisphere.
        return 4.0 * math.asin(min(1.0, self.rotation_tol / 2.0))


@dataclass(frozen=True)
class GuidingPoses:
    """Guiding poses Γ of a demonstration.

    Attributes:
        rows: Row of the recording each guiding pose comes from (K,).
        T_world_gripper: Tool poses (K, 4, 4).
        T_passive_gripper: The same relative to the passive's base frame (K, 4, 4).
        n_segments: Constant-screw segments found (before any region-of-interest filter).
    """

    rows: np.ndarray
    T_world_gripper: np.ndarray
    T_passive_gripper: np.ndarray
    n_segments: int

    def __len__(self) -> int:
        return len(self.rows)


def thin_path(positions: np.ndarray, min_spacing_m: float) -> np.ndarray:
    """Indices of the poses kept when dropping those within ``min_spacing_m`` of the last kept.

    The last pose is always kept so that the path ends where the recording ends.
    """
    keep = [0]
    last = positions[0]
    limit2 = min_spacing_m**2
    for i in range(1, len(positions)):
        d = positions[i] - last
        if d @ d >= limit2:
            keep.append(i)
            last = positions[i]
    if keep[-1] != len(positions) - 1:
        keep.append(len(positions) - 1)
    return np.asarray(keep)


def _fits_screw(T: np.ndarray, s: int, e: int, opt: SegmentationOptions) -> bool:
    """Whether the poses strictly between ``s`` and ``e`` lie near the screw from s to e."""
    if e - s < 2:
        return True
    T_s, T_e = T[s], T[e]
    xi = log6(invert(T_s) @ T_e)
    length = float(np.linalg.norm(T_e[:3, 3] - T_s[:3, 3])) + 0.05 * float(np.linalg.norm(xi[3:]))
    count = int(min(256, max(16, math.ceil(length / opt.curve_step_m) + 1)))
    taus = np.linspace(0.0, 1.0, count)
    curve_p = screw_curve_positions(T_s, xi, taus)
    mid = T[s + 1 : e]
    # Nearest grid point by position; at the tolerance the grid error is ≈ step²/(8·tol).
    cross = mid[:, :3, 3] @ curve_p.T
    dist2 = (
        np.einsum("mc,mc->m", mid[:, :3, 3], mid[:, :3, 3])[:, None]
        - 2.0 * cross
        + np.einsum("kc,kc->k", curve_p, curve_p)[None, :]
    )
    nearest = np.argmin(dist2, axis=1)
    rows = np.arange(len(mid))
    if np.any(dist2[rows, nearest] > opt.position_tol_m**2):
        return False
    # Rotation angle between each pose and its nearest curve point, from the trace.
    R_near = screw_curve(T_s, xi, taus[nearest])[:, :3, :3]
    trace = np.einsum("mij,mij->m", mid[:, :3, :3], R_near)
    cos_angle = np.clip(0.5 * (trace - 1.0), -1.0, 1.0)
    return bool(np.all(cos_angle >= math.cos(opt.rotation_tol_rad)))


def segment_screws(
    T_world_gripper: np.ndarray, options: SegmentationOptions | None = None
) -> np.ndarray:
    """Greedy constant-screw segmentation of a pose sequence (N, 4, 4).

    Returns:
        Indices into the input of the guiding poses: 0, then every segment end (the last
        index always among them).
    """
    opt = options or SegmentationOptions()
    T = np.asarray(T_world_gripper, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or len(T) < 2:
        raise InvalidInputError(f"pose sequence must have shape (N ≥ 2, 4, 4), got {T.shape}")
    kept = thin_path(T[:, :3, 3], opt.min_spacing_m)
    Tk = T[kept]
    last = len(Tk) - 1
    ends = [0]
    s = 0
    while s < last:
        e = _longest_fit(Tk, s, last, opt)
        ends.append(e)
        s = e
    return kept[np.asarray(ends)]


def _longest_fit(T: np.ndarray, s: int, last: int, opt: SegmentationOptions) -> int:
    """Largest end index ``e`` ≤ ``last`` whose segment from ``s`` fits one screw.

    Growing pose by pose costs one curve fit per pose; instead the end is grown with
    doubling steps until a fit fails and the boundary is then bisected. Every accepted end
    has been checked, so each segment satisfies the tolerance; the end found equals the
    pose-by-pose one whenever fitting is monotone in the end index, as it is on recordings.
    """
    good, step = min(s + 1, last), 1
    bad = None
    while bad is None:
        candidate = min(good + step, last)
        if candidate == good:
            return good
        if _fits_screw(T, s, candidate, opt):
            good = candidate
            step *= 2
        else:
            bad = candidate
    while bad - good > 1:
        middle = (good + bad) // 2
        if _fits_screw(T, s, middle, opt):
            good = middle
        else:
            bad = middle
    return good


def guiding_poses(
    T_world_gripper: np.ndarray,
    T_world_passive: np.ndarray,
    options: SegmentationOptions | None = None,
    opening_height_m: float = 0.0,
    keep_rows: np.ndarray | None = None,
) -> GuidingPoses:
    """Guiding poses of a tool path, also expressed relative to the passive (Step 1).

    Args:
        T_world_gripper: Demonstrated tool path (N, 4, 4).
        T_world_passive: Passive container's base frame (4, 4).
        options: Segmenter thresholds and the optional region of interest.
        opening_height_m: Height of the passive's rim, the centre of the region of interest [m].
        keep_rows: Recording rows the region of interest must cover (N,) bool, e.g. the
            pour (:func:`planner.checks.pour_rows`); ``None`` covers no rows in particular.
    """
    opt = options or SegmentationOptions()
    rows = segment_screws(T_world_gripper, opt)
    n_segments = len(rows) - 1
    if opt.roi_factor is not None:
        rows = region_of_interest(
            rows, T_world_gripper, T_world_passive, opt.roi_factor, opening_height_m, keep_rows
        )
    T_sel = np.asarray(T_world_gripper[rows], dtype=float)
    return GuidingPoses(
        rows=rows,
        T_world_gripper=T_sel,
        T_passive_gripper=invert(T_world_passive)[None] @ T_sel,
        n_segments=n_segments,
    )


def region_of_interest(
    rows: np.ndarray,
    T_world_gripper: np.ndarray,
    T_world_passive: np.ndarray,
    roi_factor: float,
    opening_height_m: float = 0.0,
    keep_rows: np.ndarray | None = None,
) -> np.ndarray:
    """The guiding-pose rows from the first to the last one within ``roi_factor`` × the
    tool's closest approach to the centre of the passive's opening (all rows if none is),
    widened so that the segments covering every row flagged in ``keep_rows`` (N,) stay.

    A pose that briefly strays outside between two inside ones is part of the interaction
    and stays. The lab's rule alone can cut a quick approach into the pour out, since the
    radius comes from the closest approach of the tool, not from where the pour starts;
    ``keep_rows`` (the pour) is what must never be dropped.
    """
    centre = T_world_passive[:3, :3] @ np.array([0.0, 0.0, opening_height_m])
    centre = centre + T_world_passive[:3, 3]
    d_path = np.linalg.norm(T_world_gripper[:, :3, 3] - centre, axis=1)
    radius = roi_factor * float(d_path.min())
    inside = np.flatnonzero(np.linalg.norm(T_world_gripper[rows, :3, 3] - centre, axis=1) <= radius)
    bounds = [(int(inside[0]), int(inside[-1]))] if len(inside) else []
    if keep_rows is not None:
        flagged = np.flatnonzero(np.asarray(keep_rows, dtype=bool))
        if len(flagged):
            # The guiding pose at or before the first flagged row starts the segment into
            # it; the one at or after the last flagged row ends the segment out of it.
            lo = int(np.searchsorted(rows, flagged[0], side="right")) - 1
            hi = int(np.searchsorted(rows, flagged[-1], side="left"))
            bounds.append((max(lo, 0), min(hi, len(rows) - 1)))
    if not bounds:
        return rows
    lo, hi = min(b[0] for b in bounds), max(b[1] for b in bounds)
    return rows[lo : hi + 1]


def screw_steps(
    T_world_start: np.ndarray, T_world_goals: np.ndarray, step_m: float, step_rad: float
) -> float:
    """Nominal tracker steps along the screws from ``T_world_start`` (4, 4) through the goal
    poses (K, 4, 4): Σ max(|Δp| / step_m, |Δθ| / step_rad, 1) over the segments.

    It is the count :func:`planner.motion.plan_through_poses` sizes each segment's reference
    by (its iteration budget is a fixed multiple of it), so it bounds the replay's length
    before the replay is computed. Δθ is the rotation angle between consecutive poses [rad].
    """
    T = np.concatenate([np.asarray(T_world_start, dtype=float)[None], T_world_goals], axis=0)
    length_m = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)
    # Angle of R_k^T R_{k+1}: trace = 1 + 2 cos θ.
    trace = np.einsum("kij,kij->k", T[:-1, :3, :3], T[1:, :3, :3])
    angle_rad = np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))
    steps = np.maximum(np.maximum(length_m / step_m, angle_rad / step_rad), 1.0)
    return float(np.sum(steps))
