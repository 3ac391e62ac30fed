"""What the 3D scene shows of a stored plan, built from the service's plan document.

The scene never reads a :class:`~planner.transfer.Plan` directly: a plan made in the scene
and one opened by id (made through the API) both arrive as a
:class:`~app.service.PlanRecord` whose ``document`` is :func:`planner.export.plan_to_dict`'s
JSON, so both are shown the same way, exactly as the API returns them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser.transforms as vtf

from app.service import CSV_SPEED_FRACTION, PlanRecord
from planner.containers import Container
from planner.errors import InvalidInputError
from planner.export import export_refusal, report_from_dict
from planner.robot import BaxterLeftArm
from planner.timing import time_parametrize

__all__ = ["METHOD_TITLES", "PlanView", "step_times_s"]

METHOD_TITLES: Mapping[str, str] = {"cframe": "C-frame", "baseline": "Baseline"}


def step_times_s(q: np.ndarray, speed_fraction: float = CSV_SPEED_FRACTION) -> np.ndarray:
    """Time of each path row (M,) [s] on the clock of the exported playback CSV, so that a
    replay at 1× runs as long as the robot would (for documents stored without
    ``path.time_s``)."""
    return time_parametrize(q, speed_fraction).row_time_s


def _pose(doc: Mapping[str, Any]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = vtf.SO3(np.asarray(doc["wxyz"], dtype=float)).as_matrix()
    T[:3, 3] = doc["position"]
    return T


def _container(doc: Mapping[str, Any]) -> Container:
    return Container(a=doc["a"], b=doc["b"], n=doc["n"], h=doc["h"], wall_m=doc["wall_m"])


@dataclass(frozen=True)
class PlanView:
    """A stored plan in the form the scene draws and replays.

    Attributes:
        plan_id: Database id.
        demonstration_id: Demonstration it was transferred from.
        method: ``"cframe"`` or ``"baseline"``.
        q: Joint path (M, 7) [rad].
        T_world_gripper: Tool poses along it (M, 4, 4), by forward kinematics of ``q``.
        time_s: Replay clock of each row (M,) [s] (:func:`step_times_s`).
        tilt_deg: Primary's axis from vertical (M,) [deg].
        inside_rim: Primary C-frame above the passive's opening (M,).
        colliding_steps: Rows where the primary hits the passive.
        guiding_T_world_gripper: Transferred guiding poses (K, 4, 4).
        T_gripper_primary: Grasp (4, 4).
        T_primary_cframe: ``Cr`` in the primary's base (4, 4).
        T_world_passive_cframe: ``Cs`` (4, 4).
        primary: Held container.
        passive: Receiving container.
        T_world_passive: Passive base pose (4, 4).
        report: The plan's report, as the API returns it.
    """

    plan_id: int
    demonstration_id: int
    method: str
    q: np.ndarray
    T_world_gripper: np.ndarray
    time_s: np.ndarray
    tilt_deg: np.ndarray
    inside_rim: np.ndarray
    colliding_steps: tuple[int, ...]
    guiding_T_world_gripper: np.ndarray
    T_gripper_primary: np.ndarray
    T_primary_cframe: np.ndarray
    T_world_passive_cframe: np.ndarray
    primary: Container
    passive: Container
    T_world_passive: np.ndarray
    report: Mapping[str, Any]

    @classmethod
    def from_record(cls, record: PlanRecord, arm: BaxterLeftArm) -> PlanView:
        """The view of a record that carries its document with the path.

        Raises:
            InvalidInputError: The record has no path (listed without documents).
        """
        doc = record.document
        if doc is None or "path" not in doc:
            raise InvalidInputError(f"plan {record.id} was read without its joint path")
        path = doc["path"]
        q = np.asarray(path["q"], dtype=float).reshape(-1, 7)
        inst = doc["instance"]
        return cls(
            plan_id=record.id,
            demonstration_id=record.demonstration_id,
            method=record.method,
            q=q,
            T_world_gripper=arm.fk_batch(q),
            time_s=(
                np.asarray(path["time_s"], dtype=float)
                if path.get("time_s") is not None
                else step_times_s(q)
            ),
            tilt_deg=np.asarray(path["tilt_deg"], dtype=float),
            inside_rim=np.asarray(path["inside_rim"], dtype=bool),
            colliding_steps=tuple(int(i) for i in record.report["colliding_steps"]),
            guiding_T_world_gripper=np.array([_pose(p) for p in doc["guiding_poses"]]).reshape(
                -1, 4, 4
            ),
            T_gripper_primary=np.asarray(doc["T_gripper_primary"], dtype=float),
            T_primary_cframe=np.asarray(doc["T_primary_cframe"], dtype=float),
            T_world_passive_cframe=np.asarray(doc["T_world_passive_cframe"], dtype=float),
            primary=_container(inst["primary"]),
            passive=_container(inst["passive"]),
            T_world_passive=np.asarray(inst["T_world_passive"], dtype=float),
            report=dict(record.report),
        )

    @property
    def steps(self) -> int:
        return len(self.q)

    @property
    def export_refusal(self) -> str | None:
        """Why this plan may not leave as a robot CSV (``None``: it may)."""
        return export_refusal(report_from_dict(self.report))

    @property
    def title(self) -> str:
        return METHOD_TITLES.get(self.method, self.method)

    def step_at(self, t_s: float) -> int:
        """Path row shown at replay time ``t_s`` [s]."""
        row = int(np.searchsorted(self.time_s, t_s, side="right")) - 1
        return min(max(row, 0), self.steps - 1)

    def T_world_primary(self, step: int) -> np.ndarray:
        return self.T_world_gripper[step] @ self.T_gripper_primary
