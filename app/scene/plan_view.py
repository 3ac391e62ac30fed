"""What the 3D scene shows of a stored plan, built from the service's plan document.

The scene never reads a :class:`~planner.transfer.Plan` directly: a plan made in the scene
and one opened by id (made through the API) both arrive as a
:class:`~app.service.PlanRecord` whose ``document`` is :func:`planner.export.plan_to_dict`'s
JSON, so both are shown the same way, exactly as the API returns them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import viser.transforms as vtf

from app.service import CSV_SPEED_FRACTION, PlanRecord
from planner.checks import lowest_point_z
from planner.containers import Container
from planner.errors import InvalidInputError
from planner.explain import failure_reasons
from planner.export import export_refusal, report_from_dict
from planner.robot import TABLE_Z_M, BaxterLeftArm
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
        plan_id: Database id; ``None`` until the plan is saved.
        demonstration_id: Demonstration it was transferred from.
        method: ``"cframe"`` or ``"baseline"``.
        q: Joint path (M, 7) [rad].
        T_world_gripper: Tool poses along it (M, 4, 4), by forward kinematics of ``q``.
        time_s: Replay clock of each row (M,) [s] (:func:`step_times_s`).
        tilt_deg: Primary's axis from vertical (M,) [deg].
        inside_rim: Primary C-frame above the passive's opening (M,).
        colliding_steps: Rows where the primary hits the passive.
        table_steps: Rows where the primary's lowest point is below the table top.
        guiding_T_world_gripper: Transferred guiding poses (K, 4, 4).
        T_gripper_primary: Grasp (4, 4).
        T_primary_cframe: ``Cr`` in the primary's base (4, 4).
        T_world_passive_cframe: ``Cs`` (4, 4).
        primary: Held container.
        passive: Receiving container.
        T_world_passive: Passive base pose (4, 4).
        report: The plan's report, as the API returns it.
        goal_index: Guiding pose the arm was heading to at the last row.
        document: The plan document it was built from (kept to save it later).
        cframe_path: The held C-frame's origin along the path (M, 3) [m]: the pour's lip,
            or a scoop's tool tip.
        used_demonstration: The recording a library plan used (``None``: not a library plan).
        library: The library section of a library plan's document (its attempts), or
            ``None`` (:func:`planner.library.document.library_plan_to_dict`).
    """

    plan_id: int | None
    demonstration_id: int
    method: str
    q: np.ndarray
    T_world_gripper: np.ndarray
    time_s: np.ndarray
    tilt_deg: np.ndarray
    inside_rim: np.ndarray
    colliding_steps: tuple[int, ...]
    table_steps: tuple[int, ...]
    guiding_T_world_gripper: np.ndarray
    T_gripper_primary: np.ndarray
    T_primary_cframe: np.ndarray
    T_world_passive_cframe: np.ndarray
    primary: Container
    passive: Container
    T_world_passive: np.ndarray
    report: Mapping[str, Any]
    goal_index: int | None = None
    document: Mapping[str, Any] | None = field(default=None, repr=False, compare=False)
    cframe_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), compare=False)
    used_demonstration: str | None = None
    library: Mapping[str, Any] | None = field(default=None, repr=False, compare=False)

    @classmethod
    def from_record(cls, record: PlanRecord, arm: BaxterLeftArm) -> PlanView:
        """The view of a stored record that carries its document with the path.

        Raises:
            InvalidInputError: The record has no path (listed without documents).
        """
        if record.document is None:
            raise InvalidInputError(f"plan {record.id} was read without its joint path")
        return cls.from_document(record.document, record.demonstration_id, arm, record.id)

    @classmethod
    def from_document(
        cls,
        doc: Mapping[str, Any],
        demonstration_id: int,
        arm: BaxterLeftArm,
        plan_id: int | None = None,
    ) -> PlanView:
        """The view of a plan document (:func:`planner.export.plan_to_dict`), stored under
        ``plan_id`` or not stored yet (``None``).

        Raises:
            InvalidInputError: The document has no path.
        """
        if "path" not in doc:
            raise InvalidInputError(f"plan {plan_id} was read without its joint path")
        path = doc["path"]
        q = np.asarray(path["q"], dtype=float).reshape(-1, 7)
        inst = doc["instance"]
        primary = _container(inst["primary"])
        T_world_gripper = arm.fk_batch(q)
        T_gripper_primary = np.asarray(doc["T_gripper_primary"], dtype=float)
        low = lowest_point_z(primary, T_world_gripper @ T_gripper_primary)
        report = dict(doc["report"])
        segment = path.get("segment")
        T_primary_cframe = np.asarray(doc["T_primary_cframe"], dtype=float)
        cframe_path = (T_world_gripper @ T_gripper_primary @ T_primary_cframe)[:, :3, 3]
        library = doc.get("library")
        return cls(
            plan_id=plan_id,
            demonstration_id=demonstration_id,
            method=str(doc["method"]),
            q=q,
            T_world_gripper=T_world_gripper,
            time_s=(
                np.asarray(path["time_s"], dtype=float)
                if path.get("time_s") is not None
                else step_times_s(q)
            ),
            tilt_deg=np.asarray(path["tilt_deg"], dtype=float),
            inside_rim=np.asarray(path["inside_rim"], dtype=bool),
            colliding_steps=tuple(int(i) for i in report["colliding_steps"]),
            table_steps=tuple(int(i) for i in np.flatnonzero(low < TABLE_Z_M)),
            guiding_T_world_gripper=np.array([_pose(p) for p in doc["guiding_poses"]]).reshape(
                -1, 4, 4
            ),
            T_gripper_primary=T_gripper_primary,
            T_primary_cframe=T_primary_cframe,
            T_world_passive_cframe=np.asarray(doc["T_world_passive_cframe"], dtype=float),
            primary=primary,
            passive=_container(inst["passive"]),
            T_world_passive=np.asarray(inst["T_world_passive"], dtype=float),
            report=report,
            goal_index=int(segment[-1]) if segment else None,
            document=doc,
            cframe_path=cframe_path,
            used_demonstration=str(doc["demonstration"]) if library is not None else None,
            library=library,
        )

    @property
    def task(self) -> str:
        """The task kind planned (``"pour"`` or ``"scoop"``)."""
        return str(self.report.get("task", "pour"))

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

    @property
    def passed(self) -> bool:
        return self.export_refusal is None

    def colliding_at(self, step: int) -> tuple[str, ...]:
        """What the held primary touches at row ``step``: ``"passive"``, ``"table"``."""
        out = []
        if step in self.colliding_steps:
            out.append("passive")
        if step in self.table_steps:
            out.append("table")
        return tuple(out)

    def reasons(self) -> tuple[str, ...]:
        """Why the plan does not pass, for people (:func:`planner.explain.failure_reasons`)."""
        return failure_reasons(
            report_from_dict(self.report),
            self.q[-1],
            self.goal_index,
            len(self.guiding_T_world_gripper),
        )
