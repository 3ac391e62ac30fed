"""Rigid-transform helpers on 4×4 homogeneous matrices.

Conventions: ``T_a_b`` is the pose of frame b in frame a, ``T_a_c = T_a_b @ T_b_c``;
quaternions are (w, x, y, z); twists are (v, ω) as in pinocchio.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from planner.errors import InvalidInputError

__all__ = [
    "as_pose",
    "as_poses",
    "axis_tilt_rad",
    "exp6",
    "exp6_batch",
    "invert",
    "log6",
    "pose_from_xyz_yaw",
    "quat_chordal_distance",
    "quat_wxyz",
    "rot_z",
    "sclerp",
    "screw_curve",
    "screw_curve_positions",
    "yaw_of",
]


def as_pose(T: object, name: str = "pose") -> np.ndarray:
    """Validate and return ``T`` as a float (4, 4) rigid transform."""
    A = np.asarray(T, dtype=float)
    if A.shape != (4, 4):
        raise InvalidInputError(f"{name} must have shape (4, 4), got {A.shape}")
    if not _plainly_rigid(A):
        _check_rigid(A[None], name)
    return A


def as_poses(T: object, name: str = "poses") -> np.ndarray:
    """Validate and return ``T`` as a float stack (K, 4, 4) of rigid transforms, K ≥ 1; the
    message of a bad one names it ``f"{name} {k}"``."""
    A = np.asarray(T, dtype=float)
    if A.ndim != 3 or A.shape[1:] != (4, 4) or len(A) == 0:
        raise InvalidInputError(f"{name} must have shape (K, 4, 4), got {A.shape}")
    _check_rigid(A, name, stacked=True)
    return A


# Tolerances of the rigidity check: |x − x̂| ≤ atol + 1e-5·|x̂| as numpy.allclose.
_BOTTOM_ATOL = 1e-9
_ORTHO_ATOL = 1e-6
_RTOL = 1e-5


def _plainly_rigid(A: np.ndarray) -> bool:
    """Whether the pose ``A`` (4, 4) passes :func:`_check_rigid` by a wide margin (half its
    tolerances, far beyond any difference of rounding), in Python floats: a third of the
    numpy test's cost for the one pose it is called with per collision object. ``False``
    leaves the decision to that test."""
    (r00, r01, r02, p0), (r10, r11, r12, p1), (r20, r21, r22, p2), bottom = A.tolist()
    if bottom != [0.0, 0.0, 0.0, 1.0] or not math.isfinite(p0 + p1 + p2):
        return False
    tol = 0.5 * _ORTHO_ATOL  # NaN or infinite entries fail every comparison below
    return (
        abs(r00 * r00 + r10 * r10 + r20 * r20 - 1.0) <= tol
        and abs(r01 * r01 + r11 * r11 + r21 * r21 - 1.0) <= tol
        and abs(r02 * r02 + r12 * r12 + r22 * r22 - 1.0) <= tol
        and abs(r00 * r01 + r10 * r11 + r20 * r21) <= tol
        and abs(r00 * r02 + r10 * r12 + r20 * r22) <= tol
        and abs(r01 * r02 + r11 * r12 + r21 * r22) <= tol
    )


def _check_rigid(A: np.ndarray, name: str, stacked: bool = False) -> None:
    """Raise for the first pose of ``A`` (K, 4, 4) that is not finite or not rigid."""
    # One pass over the whole stack with the tightest tolerances (atol alone) passes every
    # stack that passes below (called per plan: half the numpy calls); anything else gets
    # the pose-by-pose test, which decides and names the bad pose.
    if np.isfinite(A).all():
        R = A[:, :3, :3]
        gram = np.swapaxes(R, 1, 2) @ R
        gram -= _EYE3
        if np.abs(gram).max() <= _ORTHO_ATOL and np.abs(A[:, 3] - _BOTTOM).max() <= _BOTTOM_ATOL:
            return
    finite = np.isfinite(A).all(axis=(1, 2))
    R = A[:, :3, :3]
    bottom = (np.abs(A[:, 3] - _BOTTOM) <= _BOTTOM_ATOL + _RTOL * _BOTTOM).all(axis=1)
    gram = np.abs(np.swapaxes(R, 1, 2) @ R - _EYE3)
    ortho = (gram <= _ORTHO_ATOL + _RTOL * _EYE3).all(axis=(1, 2))
    good = finite & bottom & ortho
    if good.all():
        return
    k = int(np.argmin(good))
    label = f"{name} {k}" if stacked else name
    if not finite[k]:
        raise InvalidInputError(f"{label} contains NaN or infinite values")
    raise InvalidInputError(f"{label} is not a rigid transform")


_BOTTOM = np.array([0.0, 0.0, 0.0, 1.0])
_EYE3 = np.eye(3)


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform (4, 4), or of a stack (..., 4, 4)."""
    R = T[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def log6(T: np.ndarray) -> np.ndarray:
    """Twist (v, ω) (6,) with ``exp6(log6(T)) == T``."""
    # pinocchio's log6 of the 4 × 4 matrix is its log6 of the SE3 built from it, to the bit,
    # at a third of the cost (no SE3 object in Python); the swept checks call it per segment.
    return np.asarray(pin.log6(np.asarray(T, dtype=float)).vector)


def exp6(xi: np.ndarray) -> np.ndarray:
    return pin.exp6(pin.Motion(np.asarray(xi, dtype=float))).homogeneous


def sclerp(T0: np.ndarray, T1: np.ndarray, tau: float) -> np.ndarray:
    """Screw linear interpolation ``T(τ) = T0 · exp(τ · log(T0⁻¹ T1))`` for τ in [0, 1]."""
    return T0 @ exp6(tau * log6(invert(T0) @ T1))


def _skew(w: np.ndarray) -> np.ndarray:
    S = np.zeros((*w.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2] = -w[..., 2], w[..., 1]
    S[..., 1, 0], S[..., 1, 2] = w[..., 2], -w[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -w[..., 1], w[..., 0]
    return S


def _exp_coefficients(w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Skew matrices of rotation vectors (K, 3) and the Rodrigues coefficients a, b, c."""
    theta = np.linalg.norm(w, axis=1)
    small = theta < 1e-8
    th = np.where(small, 1.0, theta)
    a = np.where(small, 1.0, np.sin(th) / th)
    b = np.where(small, 0.5, (1.0 - np.cos(th)) / th**2)
    c = np.where(small, 1.0 / 6.0, (th - np.sin(th)) / th**3)
    return _skew(w), a[:, None, None], b[:, None, None], c[:, None, None]


def exp6_batch(xis: np.ndarray) -> np.ndarray:
    """``exp(ξ)`` for many twists (K, 6) at once → (K, 4, 4), the closed form of
    :func:`screw_curve` with one twist per row."""
    xis = np.asarray(xis, dtype=float)
    W, a, b, c = _exp_coefficients(xis[:, 3:])
    W2 = W @ W
    eye = np.eye(3)[None]
    E = np.zeros((len(xis), 4, 4))
    E[:, :3, :3] = eye + a * W + b * W2
    E[:, :3, 3] = np.einsum("kij,kj->ki", eye + b * W + c * W2, xis[:, :3])
    E[:, 3, 3] = 1.0
    return E


def screw_curve(T0: np.ndarray, xi: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """``T0 · exp(τ ξ)`` for many τ at once → (K, 4, 4).

    Vectorised closed form of the SE(3) exponential (the segmenter evaluates thousands of
    curve points; a pinocchio call per point would dominate its run time):
    ``R = I + sin θ/θ [ω]× + (1 − cos θ)/θ² [ω]×²``,
    ``p = (I + (1 − cos θ)/θ² [ω]× + (θ − sin θ)/θ³ [ω]×²) v`` with θ = |τω|.
    """
    taus = np.asarray(taus, dtype=float)
    W, a, b, c = _exp_coefficients(taus[:, None] * xi[None, 3:])
    W2 = W @ W
    eye = np.eye(3)[None]
    E = np.zeros((len(taus), 4, 4))
    E[:, :3, :3] = eye + a * W + b * W2
    E[:, :3, 3] = np.einsum("kij,j->ki", eye + b * W + c * W2, xi[:3]) * taus[:, None]
    E[:, 3, 3] = 1.0
    return T0[None] @ E


def screw_curve_positions(T0: np.ndarray, xi: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """Positions (K, 3) of ``T0 · exp(τ ξ)``: the translation part of :func:`screw_curve`."""
    taus = np.asarray(taus, dtype=float)
    W, _, b, c = _exp_coefficients(taus[:, None] * xi[None, 3:])
    Wv = W @ xi[:3]  # (K, 3)
    WWv = np.einsum("kij,kj->ki", W, Wv)
    p_local = taus[:, None] * (xi[None, :3] + b[:, :, 0] * Wv + c[:, :, 0] * WWv)
    return p_local @ T0[:3, :3].T + T0[:3, 3]


def quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (3, 3) or stack (..., 3, 3), w ≥ 0."""
    R = np.asarray(R, dtype=float)
    flat = R.reshape(-1, 3, 3)
    out = np.empty((len(flat), 4))
    for i, Ri in enumerate(flat):
        q = pin.Quaternion(Ri)  # coeffs() are (x, y, z, w)
        x, y, z, w = q.coeffs()
        out[i] = (w, x, y, z) if w >= 0 else (-w, -x, -y, -z)
    return out.reshape(*R.shape[:-2], 4)


def quat_chordal_distance(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """``min(‖q1 − q2‖, ‖q1 + q2‖)``: the sign-free quaternion distance (REFERENCE §1)."""
    return np.minimum(np.linalg.norm(q1 - q2, axis=-1), np.linalg.norm(q1 + q2, axis=-1))


def axis_tilt_rad(T_world_frame: np.ndarray) -> np.ndarray:
    """Angle between a frame's z axis and world +Z [rad], for (4, 4) or (..., 4, 4)."""
    zz = np.asarray(T_world_frame)[..., 2, 2]
    return np.arccos(np.clip(zz, -1.0, 1.0))


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pose_from_xyz_yaw(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """Upright pose (4, 4) at (x, y, z) [m] turned by ``yaw`` about +Z [rad]."""
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw)
    T[:3, 3] = (x, y, z)
    return T


def yaw_of(T: np.ndarray) -> float:
    """Rotation about +Z [rad] of a pose (4, 4) or rotation (3, 3): the heading of its x axis
    in the world's x-y plane, so ``yaw_of(pose_from_xyz_yaw(x, y, z, a)) == a`` for a in
    (-π, π]."""
    R = np.asarray(T, dtype=float)
    return float(math.atan2(R[1, 0], R[0, 0]))
