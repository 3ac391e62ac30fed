"""The Baxter left arm as a pinocchio model: forward kinematics, Jacobian, joint limits.

The model comes from example-robot-data's ``baxter.urdf`` and is reduced to the seven
left-arm joints. The world frame is Baxter's ``base`` link (pinocchio's universe).
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from planner.errors import InvalidInputError
from planner.lazy import lazy_module

if TYPE_CHECKING:
    import pinocchio as pin
else:  # reading a recording needs none of it (planner.lazy)
    pin = lazy_module("pinocchio", globals())

__all__ = [
    "ACCELERATION_LIMIT",
    "JOINT_LOWER",
    "JOINT_NAMES",
    "JOINT_UPPER",
    "PASSIVE_WORKSPACE_X_M",
    "PASSIVE_WORKSPACE_Y_M",
    "START_CONFIGURATION",
    "TABLE_Z_M",
    "VELOCITY_LIMIT",
    "BaxterLeftArm",
    "SerialChain",
    "baxter_share_dir",
    "baxter_urdf_path",
    "load_left_arm",
    "serial_chain",
]

JOINT_NAMES: tuple[str, ...] = (
    "left_s0",
    "left_s1",
    "left_e0",
    "left_e1",
    "left_w0",
    "left_w1",
    "left_w2",
)
# Limits of the URDF (REFERENCE §3) [rad]; the model's own values are checked against these.
JOINT_LOWER = np.array([-1.7017, -2.147, -3.0542, -0.05, -3.059, -1.5708, -3.059])
JOINT_UPPER = np.array([1.7017, 1.047, 3.0542, 2.618, 3.059, 2.094, 3.059])
VELOCITY_LIMIT = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])  # [rad/s]
# The URDF states no acceleration limits. These are the ones Rethink's own MoveIt
# configuration gives every arm joint (baxter_simulator, baxter_moveit_config/config/
# joint_limits.yaml: max_acceleration 1.0; its ".slow" variant 0.5, and the later
# moveit_robots copy 0.5) [rad/s²]. The exported playback scales them by the speed fraction.
ACCELERATION_LIMIT = np.full(7, 1.0)
# Typical start with the container already in hand (REFERENCE §3) [rad].
START_CONFIGURATION = np.array([1.0435, -0.2201, -0.7470, 1.5244, 1.8818, -0.9687, -0.4909])
TABLE_Z_M = -0.0645  # table surface in base [m]
# Where the passive container may stand on the table (REFERENCE §3) [m].
PASSIVE_WORKSPACE_X_M: tuple[float, float] = (0.706, 1.080)
PASSIVE_WORKSPACE_Y_M: tuple[float, float] = (-0.237, 0.783)

TOOL_FRAME = "left_gripper"
HAND_FRAME = "left_hand_link"


def baxter_share_dir() -> Path:
    """Folder that plays the role of ``package://example-robot-data`` for the mesh URIs."""
    import importlib.metadata  # ~20 ms: only when the model is loaded

    dist = importlib.metadata.distribution("example-robot-data")
    return Path(str(dist.locate_file("cmeel.prefix/share"))) / "example-robot-data"


def baxter_urdf_path() -> Path:
    return baxter_share_dir() / "robots" / "baxter_description" / "urdf" / "baxter.urdf"


class SerialChain(NamedTuple):
    """A serial arm's constant kinematic data as arrays, for the compiled kinematics
    (:func:`planner.resolved_rate.fk_jacobian_into`), which take them as arguments.

    Attributes:
        placements: (n + 1, 4, 4) joint k's placement in its parent joint's frame (the
            first joint's in the world) for k < n, then the tool frame's in the last joint's
            [m].
        axes: (n,) int64: the coordinate axis (0 x, 1 y, 2 z) joint k turns about, in its
            own frame.
    """

    placements: np.ndarray
    axes: np.ndarray


# pinocchio's revolute joints about a coordinate axis, by type name → that axis.
_REVOLUTE_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def serial_chain(model: pin.Model, frame_id: int) -> SerialChain:
    """The :class:`SerialChain` of ``model`` up to the frame ``frame_id``.

    Raises:
        ValueError: The model is not a chain of one-DoF revolute joints about coordinate
            axes, each the next one's parent and each on the next coordinate of ``q``,
            ending in the frame's joint.
    """
    n = model.njoints - 1
    placements = np.empty((n + 1, 4, 4))
    axes = np.empty(n, dtype=np.int64)
    for k in range(n):
        jid = k + 1
        kind = model.joints[jid].shortname()
        if kind not in _REVOLUTE_AXES:
            valid = ", ".join(_REVOLUTE_AXES)
            raise ValueError(f"joint {model.names[jid]} is a {kind}; the chain takes {valid}")
        if model.parents[jid] != k or model.idx_qs[jid] != k:
            raise ValueError(f"joint {model.names[jid]} does not follow joint {k} in the chain")
        axes[k] = _REVOLUTE_AXES[kind]
        placements[k] = model.jointPlacements[jid].homogeneous
    frame = model.frames[frame_id]
    if frame.parentJoint != n:
        raise ValueError(f"frame {frame.name} is not on the chain's last joint")
    placements[n] = frame.placement.homogeneous
    return SerialChain(placements, axes)


class _Kinematics(NamedTuple):
    model: pin.Model
    data: pin.Data
    tool_id: int
    hand_id: int


class BaxterLeftArm:
    """Kinematics of the left arm, ``q`` of shape (7,) in :data:`JOINT_NAMES` order [rad].

    Not thread-safe (one ``pin.Data`` per instance); make one per thread or process.
    """

    def __init__(self) -> None:
        full = pin.buildModelFromUrdf(str(baxter_urdf_path()))
        keep = set(JOINT_NAMES)
        lock = [jid for jid in range(1, full.njoints) if full.names[jid] not in keep]
        model = pin.buildReducedModel(full, lock, pin.neutral(full))
        names = tuple(model.names[1:])
        if names != JOINT_NAMES:
            raise RuntimeError(f"unexpected joint order in the reduced Baxter model: {names}")
        self._kin = _Kinematics(
            model, model.createData(), model.getFrameId(TOOL_FRAME), model.getFrameId(HAND_FRAME)
        )
        self.lower = np.asarray(model.lowerPositionLimit, dtype=float).copy()
        self.upper = np.asarray(model.upperPositionLimit, dtype=float).copy()
        self._lower, self._upper = self.lower.tolist(), self.upper.tolist()
        # The same kinematics as arrays, for the planner's compiled loops.
        self.chain = serial_chain(model, self._kin.tool_id)

    @property
    def model(self) -> pin.Model:
        return self._kin.model

    # Both checks run once per plan on 7 values, where a Python loop over floats costs a
    # tenth of numpy's dispatch (~1 µs against 5–20 µs).
    def check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (7,):
            raise InvalidInputError(f"joint vector must have shape (7,), got {q.shape}")
        if not all(map(math.isfinite, q.tolist())):
            raise InvalidInputError("joint vector contains NaN or infinite values")
        return q

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        return all(
            lo - tol <= x <= hi + tol
            for x, lo, hi in zip(np.asarray(q).tolist(), self._lower, self._upper, strict=True)
        )

    def fk(self, q: np.ndarray) -> np.ndarray:
        """``T_world_gripper`` (4, 4) for joints ``q`` (7,)."""
        m, d, tool, _ = self._kin
        pin.forwardKinematics(m, d, q)
        return pin.updateFramePlacement(m, d, tool).homogeneous

    def fk_hand(self, q: np.ndarray) -> np.ndarray:
        """``T_world_hand`` (4, 4), the ``left_hand`` link 0.1577 m behind the gripper frame."""
        m, d, _, hand = self._kin
        pin.forwardKinematics(m, d, q)
        return pin.updateFramePlacement(m, d, hand).homogeneous

    def fk_and_jacobian(self, q: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
        """Tool placement and its (6, 7) LOCAL_WORLD_ALIGNED Jacobian [linear; angular].

        The Jacobian maps joint velocities to the tool origin's linear velocity and the
        angular velocity, both in world axes.
        """
        m, d, tool, _ = self._kin
        pin.computeJointJacobians(m, d, q)  # also runs forward kinematics
        placement = pin.updateFramePlacement(m, d, tool)
        J = pin.getFrameJacobian(m, d, tool, pin.LOCAL_WORLD_ALIGNED)
        return placement, J

    def fk_matrix_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``T_world_gripper`` (4, 4) and the (6, 7) LOCAL_WORLD_ALIGNED Jacobian, both new
        arrays: :meth:`fk_and_jacobian` for the planner's inner loop (no ``SE3`` object)."""
        m, d, tool, _ = self._kin
        pin.computeJointJacobians(m, d, q)
        T = pin.updateFramePlacement(m, d, tool).homogeneous
        return T, pin.getFrameJacobian(m, d, tool, pin.LOCAL_WORLD_ALIGNED)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.fk_and_jacobian(q)[1].copy()

    def fk_batch(self, Q: np.ndarray) -> np.ndarray:
        """``T_world_gripper`` for every row of ``Q`` (N, 7) → (N, 4, 4)."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != 7:
            raise InvalidInputError(f"joint rows must have shape (N, 7), got {Q.shape}")
        out = np.empty((len(Q), 4, 4))
        for i, q in enumerate(Q):
            out[i] = self.fk(q)
        return out


@cache
def load_left_arm() -> BaxterLeftArm:
    """Process-wide shared arm model (kinematics only, no meshes)."""
    return BaxterLeftArm()
