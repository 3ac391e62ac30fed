"""The plan document: one typed, versioned value for a plan out of the process.

:class:`PlanDocument` is what the REST API answers, what the service stores (SQLite, as JSON
text) and what the 3D scene draws. It is built from a :class:`~planner.transfer.Plan` by
:func:`plan_document` and serialised in one place: :meth:`PlanDocument.to_json_dict` /
:meth:`PlanDocument.from_json_dict` (``json.dumps`` of the first is the stored text).

Versions (:data:`DOCUMENT_VERSION`):

1. The hand-built dict of ``planner.export.plan_to_dict`` (no ``version`` key): it reads with
   ``table_steps`` ``None`` (not recorded) and no scoop rows.
2. Adds ``version``, the swept ``table_steps`` of the planner's checks
   (:attr:`~planner.checks.PathChecks.table_steps`), a scoop's per-row ``in_contents`` and its
   ``carry_start_index`` (:class:`~planner.tasks.scoop.ScoopChecks`), and the recording id of
   each library attempt (``demonstration_id``, filled by the service).

Units: metres, radians, except where a name says ``_deg`` or ``_s``; poses in Baxter's
``base`` frame, quaternions (w, x, y, z).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from planner.containers import Container
from planner.defaults import PLAYBACK_SPEED_FRACTION
from planner.demonstration import container_to_json
from planner.errors import InvalidInputError
from planner.export import export_refusal
from planner.se3 import quat_wxyz
from planner.transfer import Plan, PlanReport

if TYPE_CHECKING:  # planner.timing imports toppra when it times a path: only if a document is built
    from planner.timing import Timing

__all__ = [
    "DOCUMENT_VERSION",
    "AttemptSection",
    "InstanceSection",
    "LibrarySection",
    "PathSection",
    "PlanDocument",
    "PoseWxyz",
    "TimingSection",
    "plan_document",
    "plan_to_dict",
    "pose_to_dict",
    "report_from_dict",
    "report_to_dict",
]

DOCUMENT_VERSION = 2
RATE_HZ = 100.0  # the playback CSV's sample rate (planner.timing)


def report_to_dict(report: PlanReport) -> dict[str, Any]:
    """The ``"report"`` section of a plan document: the report's fields, and
    ``export_refusal`` (:func:`planner.export.export_refusal`); :func:`report_from_dict`
    reads it back."""
    return {
        **dataclasses.asdict(report),
        "colliding_steps": list(report.colliding_steps),
        "export_refusal": export_refusal(report),
    }


def report_from_dict(doc: Mapping[str, Any]) -> PlanReport:
    """The :class:`PlanReport` of a plan document's ``"report"`` section.

    Fields missing from older documents take their defaults; keys it does not know (such as
    ``export_refusal``, derived) are ignored.

    Raises:
        InvalidInputError: A required field is missing.
    """
    names = {f.name for f in dataclasses.fields(PlanReport)}
    values = {k: v for k, v in doc.items() if k in names}
    if "colliding_steps" in values:
        values["colliding_steps"] = tuple(int(i) for i in values["colliding_steps"])
    try:
        return PlanReport(**values)
    except TypeError as exc:
        raise InvalidInputError(f"not a plan report: {exc}") from None


class _SameJson:
    """Equality of values that hold arrays: equal when their JSON is."""

    def to_json_dict(self) -> dict[str, Any]:
        raise NotImplementedError

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, _SameJson)
        return self.to_json_dict() == other.to_json_dict()

    __hash__ = None  # type: ignore[assignment]  # mutable contents (arrays)


def _frozen(values: Any, dtype: type, shape_tail: tuple[int, ...] = ()) -> np.ndarray:
    """A read-only copy of ``values`` as an array (shape ``(-1, *shape_tail)`` if given)."""
    a: np.ndarray = np.array(values, dtype=dtype)
    if shape_tail:
        a = a.reshape(-1, *shape_tail)
    a.flags.writeable = False
    return a


def _steps(values: Sequence[Any] | None) -> tuple[int, ...] | None:
    return None if values is None else tuple(int(i) for i in values)


def _index(value: Any) -> int | None:
    return None if value is None else int(value)


@dataclass(frozen=True)
class PoseWxyz:
    """A pose as the document writes it (exact through JSON).

    Attributes:
        position: (x, y, z) [m].
        wxyz: Unit quaternion (w, x, y, z), w ≥ 0.
    """

    position: tuple[float, float, float]
    wxyz: tuple[float, float, float, float]

    @classmethod
    def of_matrix(cls, T: np.ndarray) -> PoseWxyz:
        """The pose of a matrix (4, 4)."""
        p = [float(v) for v in np.asarray(T)[:3, 3]]
        q = [float(v) for v in quat_wxyz(np.asarray(T)[:3, :3])]
        return cls((p[0], p[1], p[2]), (q[0], q[1], q[2], q[3]))

    @property
    def matrix(self) -> np.ndarray:
        """The pose (4, 4)."""
        w, x, y, z = self.wxyz
        T = np.eye(4)
        T[:3, :3] = pin.Quaternion(np.array([x, y, z, w])).normalized().toRotationMatrix()
        T[:3, 3] = self.position
        return T

    def to_json_dict(self) -> dict[str, list[float]]:
        return {"position": list(self.position), "wxyz": list(self.wxyz)}

    @classmethod
    def from_json_dict(cls, obj: Mapping[str, Any]) -> PoseWxyz:
        p = [float(v) for v in obj["position"]]
        q = [float(v) for v in obj["wxyz"]]
        if len(p) != 3 or len(q) != 4:
            raise InvalidInputError("a pose needs a 3-vector position and a wxyz quaternion")
        return cls((p[0], p[1], p[2]), (q[0], q[1], q[2], q[3]))


def pose_to_dict(T: np.ndarray) -> dict[str, list[float]]:
    """``{"position": [x, y, z] [m], "wxyz": [w, x, y, z]}`` of a pose (4, 4)."""
    return PoseWxyz.of_matrix(T).to_json_dict()


@dataclass(frozen=True)
class TimingSection:
    """The playback timing of the path at one speed (:mod:`planner.timing`).

    Attributes:
        speed_fraction: Fraction of the joint velocity and acceleration limits.
        duration_s: Length of the playback [s].
        rate_hz: Sample rate of the playback CSV [Hz].
        peak_velocity_fraction: Peak |q̇| of the samples over the scaled limit.
        peak_acceleration_fraction: Peak |q̈| over the scaled limit.
    """

    speed_fraction: float
    duration_s: float
    rate_hz: float
    peak_velocity_fraction: float
    peak_acceleration_fraction: float

    @classmethod
    def of_timing(cls, timing: Timing) -> TimingSection:
        peak_v, peak_a = timing.peak_fractions
        return cls(timing.speed_fraction, timing.duration_s, RATE_HZ, peak_v, peak_a)

    def to_json_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json_dict(cls, obj: Mapping[str, Any]) -> TimingSection:
        return cls(**{f.name: float(obj[f.name]) for f in dataclasses.fields(cls)})


@dataclass(frozen=True, eq=False)
class InstanceSection(_SameJson):
    """The task instance planned for (its containers and the passive's pose).

    Attributes:
        primary: Held container.
        passive: Receiving container.
        T_world_passive: Passive's base frame (4, 4).
    """

    primary: Container
    passive: Container
    T_world_passive: np.ndarray

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "primary": container_to_json(self.primary),
            "passive": container_to_json(self.passive),
            "T_world_passive": self.T_world_passive.tolist(),
        }

    @classmethod
    def from_json_dict(cls, obj: Mapping[str, Any]) -> InstanceSection:
        return cls(
            Container(**obj["primary"]),
            Container(**obj["passive"]),
            _frozen(obj["T_world_passive"], float).reshape(4, 4),
        )


@dataclass(frozen=True, eq=False)
class PathSection(_SameJson):
    """The path, one row per step (M rows).

    Attributes:
        q: Joint path (M, 7) [rad].
        time_s: Time of each row on the playback clock of the CSV (M,) [s]; ``None`` in old
            documents.
        gripper_position: Tool origin (M, 3) [m].
        cframe_position: Held C-frame origin (M, 3) [m] (the pour's lip, a scoop's tip).
        tilt_deg: Held object's axis from vertical (M,) [deg] (a scoop: the bowl's).
        inside_rim: Held C-frame above the passive's opening (M,).
        segment: Guiding-pose index each row heads to (M,).
        in_contents: A scoop's tip in the contents (M,); ``None`` for pours and version 1.
        carry_start_index: First row of a scoop's carry, or ``None`` (pours, version 1, a
            tip that never gets out).
    """

    q: np.ndarray
    time_s: np.ndarray | None
    gripper_position: np.ndarray
    cframe_position: np.ndarray
    tilt_deg: np.ndarray
    inside_rim: np.ndarray
    segment: np.ndarray
    in_contents: np.ndarray | None = None
    carry_start_index: int | None = None

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "q": self.q.tolist(),
            "time_s": None if self.time_s is None else self.time_s.tolist(),
            "gripper_position": self.gripper_position.tolist(),
            "cframe_position": self.cframe_position.tolist(),
            "tilt_deg": self.tilt_deg.tolist(),
            "inside_rim": self.inside_rim.tolist(),
            "segment": self.segment.tolist(),
            "in_contents": None if self.in_contents is None else self.in_contents.tolist(),
            "carry_start_index": self.carry_start_index,
        }

    @classmethod
    def from_json_dict(cls, obj: Mapping[str, Any]) -> PathSection:
        time_s, in_contents = obj.get("time_s"), obj.get("in_contents")
        return cls(
            q=_frozen(obj["q"], float, (7,)),
            time_s=None if time_s is None else _frozen(time_s, float),
            gripper_position=_frozen(obj["gripper_position"], float, (3,)),
            cframe_position=_frozen(obj["cframe_position"], float, (3,)),
            tilt_deg=_frozen(obj["tilt_deg"], float),
            inside_rim=_frozen(obj["inside_rim"], bool),
            segment=_frozen(obj.get("segment", []), int),
            in_contents=None if in_contents is None else _frozen(in_contents, bool),
            carry_start_index=_index(obj.get("carry_start_index")),
        )


@dataclass(frozen=True)
class AttemptSection:
    """One recording of a library plan's library, in rank order
    (:class:`~planner.library.LibraryAttempt`).

    Attributes:
        demonstration: The recording's name.
        rank: 0 = tried first.
        distance: Rank key: the recorded passive pose's distance (``None``: infinite).
        region_success: Success rate of its region in the coverage, or ``None``.
        cost: Ranking cost.
        is_pour: The recording is its task (a pour into its passive, or a scoop).
        outcome: :class:`~planner.library.outcomes.AttemptOutcome` value.
        failure: Its first failed check (:class:`~planner.library.outcomes.FailureKind`).
        reason: What failed, the planner's refusal, or why it was not tried.
        taken: This recording's plan is the plan.
        max_candidates: Candidate plans it was allowed (0: not tried).
        report: Its plan's report (planned attempts only).
        demonstration_id: The service's id of the recording (``None`` outside the service).
    """

    demonstration: str
    rank: int
    distance: float | None
    region_success: float | None
    cost: float
    is_pour: bool
    outcome: str
    failure: str
    reason: str
    taken: bool
    max_candidates: int
    report: PlanReport | None = None
    demonstration_id: int | None = None

    def to_json_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["report"] = None if self.report is None else report_to_dict(self.report)
        return out

    @classmethod
    def from_json_dict(cls, obj: Mapping[str, Any]) -> AttemptSection:
        names = {f.name for f in dataclasses.fields(cls)}
        values = {k: v for k, v in obj.items() if k in names}
        report = obj.get("report")
        values["report"] = None if report is None else report_from_dict(report)
        return cls(**values)


@dataclass(frozen=True)
class LibrarySection:
    """How a library plan was made (:class:`~planner.library.LibraryPlan`).

    Attributes:
        passed: A recording's plan passed every check.
        reason: Why none did (``None`` when one did).
        plans_computed: Candidate plans computed over all recordings.
        planning_time_s: Wall time of the whole library plan [s].
        attempts: Every recording in rank order.
    """

    passed: bool
    reason: str | None
    plans_computed: int
    planning_time_s: float
    attempts: tuple[AttemptSection, ...]

    @property
    def tried(self) -> tuple[AttemptSection, ...]:
        return tuple(a for a in self.attempts if a.outcome != "not_tried")

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "passed": self.passed,
            "reason": self.reason,
            "plans_computed": self.plans_computed,
            "planning_time_s": self.planning_time_s,
            "attempts": [a.to_json_dict() for a in self.attempts],
        }

    @classmethod
    def from_json_dict(cls, obj: Mapping[str, Any]) -> LibrarySection:
        return cls(
            bool(obj["passed"]),
            obj.get("reason"),
            int(obj["plans_computed"]),
            float(obj["planning_time_s"]),
            tuple(AttemptSection.from_json_dict(a) for a in obj.get("attempts", ())),
        )


@dataclass(frozen=True, eq=False)
class PlanDocument(_SameJson):
    """A plan as it leaves the planner: what the API answers, the service stores and the
    scene draws.

    Equal documents have equal :meth:`to_json_dict` (arrays compared by value).

    Attributes:
        method: Transfer method (:class:`~planner.transfer.Method` value).
        report: The verdict.
        instance: The task instance.
        T_primary_cframe: ``Cr`` in the held object's frame (4, 4) (a scoop: the tool's tip).
        T_world_passive_cframe: ``Cs`` (4, 4).
        T_gripper_primary: Grasp of the held object (4, 4).
        guiding_poses: Transferred guiding poses ``T_world_gripper`` (K).
        table_steps: Path steps at which the held object goes into the table, from the
            planner's swept check (sorted); ``None`` in version-1 documents.
        timing: The playback timing; ``None`` in old documents.
        path: The rows; ``None`` when the document was made or read without them.
        demonstration: The recording a library plan used (``None``: not a library plan).
        library: How a library plan was made (``None``: not a library plan).
        version: The layout it writes: always :data:`DOCUMENT_VERSION` (older documents
            are read into it, with what they did not record ``None``).
    """

    method: str
    report: PlanReport
    instance: InstanceSection
    T_primary_cframe: np.ndarray
    T_world_passive_cframe: np.ndarray
    T_gripper_primary: np.ndarray
    guiding_poses: tuple[PoseWxyz, ...]
    table_steps: tuple[int, ...] | None
    timing: TimingSection | None = None
    path: PathSection | None = None
    demonstration: str | None = None
    library: LibrarySection | None = None
    version: int = field(default=DOCUMENT_VERSION, init=False)

    @property
    def export_refusal(self) -> str | None:
        """Why it may not be played on the robot (:func:`planner.export.export_refusal`)."""
        return export_refusal(self.report)

    @property
    def guiding_T_world_gripper(self) -> np.ndarray:
        """The guiding poses as matrices (K, 4, 4)."""
        return np.array([p.matrix for p in self.guiding_poses]).reshape(-1, 4, 4)

    def without_path(self) -> PlanDocument:
        return dataclasses.replace(self, path=None)

    def to_json_dict(self) -> dict[str, Any]:
        """The JSON-ready dict (the stored and answered layout of :data:`DOCUMENT_VERSION`);
        ``path``, ``demonstration`` and ``library`` only when present."""
        doc: dict[str, Any] = {
            "version": self.version,
            "method": self.method,
            "report": report_to_dict(self.report),
            "timing": None if self.timing is None else self.timing.to_json_dict(),
            "instance": self.instance.to_json_dict(),
            "T_primary_cframe": self.T_primary_cframe.tolist(),
            "T_world_passive_cframe": self.T_world_passive_cframe.tolist(),
            "T_gripper_primary": self.T_gripper_primary.tolist(),
            "guiding_poses": [p.to_json_dict() for p in self.guiding_poses],
            "table_steps": None if self.table_steps is None else list(self.table_steps),
        }
        if self.path is not None:
            doc["path"] = self.path.to_json_dict()
        if self.library is not None:
            doc["demonstration"] = self.demonstration
            doc["library"] = self.library.to_json_dict()
        return doc

    @classmethod
    def from_json_dict(cls, obj: Mapping[str, Any], include_path: bool = True) -> PlanDocument:
        """The document of a JSON dict of any version up to :data:`DOCUMENT_VERSION` (no
        ``version`` key: version 1); the path is skipped unless ``include_path``.

        Raises:
            InvalidInputError: Not a plan document, or a newer version than this planner's.
        """
        version = obj.get("version", 1)
        if not isinstance(version, int) or not 1 <= version <= DOCUMENT_VERSION:
            raise InvalidInputError(
                f"plan document version {version!r}: this planner reads 1 to {DOCUMENT_VERSION}"
            )
        try:
            timing, path, library = obj.get("timing"), obj.get("path"), obj.get("library")
            return cls(
                method=str(obj["method"]),
                report=report_from_dict(obj["report"]),
                instance=InstanceSection.from_json_dict(obj["instance"]),
                T_primary_cframe=_frozen(obj["T_primary_cframe"], float).reshape(4, 4),
                T_world_passive_cframe=_frozen(obj["T_world_passive_cframe"], float).reshape(4, 4),
                T_gripper_primary=_frozen(obj["T_gripper_primary"], float).reshape(4, 4),
                guiding_poses=tuple(PoseWxyz.from_json_dict(p) for p in obj["guiding_poses"]),
                table_steps=_steps(obj.get("table_steps")),
                timing=None if timing is None else TimingSection.from_json_dict(timing),
                path=PathSection.from_json_dict(path) if path and include_path else None,
                demonstration=obj.get("demonstration") if library is not None else None,
                library=None if library is None else LibrarySection.from_json_dict(library),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidInputError(f"not a plan document: {exc!r}") from None


def _scoop_rows(plan: Plan) -> tuple[np.ndarray | None, int | None]:
    # A scoop's checks carry its per-row contents and carry (planner.tasks.scoop.ScoopChecks).
    in_contents = getattr(plan.checks, "in_contents", None)
    if in_contents is None:
        return None, None
    return _frozen(in_contents, bool), getattr(plan.checks, "carry_start_index", None)


def plan_document(
    plan: Plan,
    include_path: bool = True,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
    timing: Timing | None = None,
) -> PlanDocument:
    """The document of a plan, its ``timing`` at ``speed_fraction`` and, with the path, each
    row's time on the clock of the playback CSV at that speed (``path.time_s`` [s]).
    ``timing`` is the plan's path timed at that speed, if the caller has it already."""
    inst = plan.instance
    if timing is None:
        from planner.timing import time_parametrize

        timing = time_parametrize(plan.q, speed_fraction)
    path = None
    if include_path:
        in_contents, carry_start = _scoop_rows(plan)
        path = PathSection(
            q=_frozen(plan.q, float),
            time_s=_frozen(timing.row_time_s, float),
            gripper_position=_frozen(plan.T_world_gripper[:, :3, 3], float),
            cframe_position=_frozen(plan.T_world_primary_cframe[:, :3, 3], float),
            tilt_deg=_frozen(plan.checks.tilt_deg, float),
            inside_rim=_frozen(plan.checks.inside_rim, bool),
            segment=_frozen(plan.segment, int),
            in_contents=in_contents,
            carry_start_index=_index(carry_start),
        )
    return PlanDocument(
        method=plan.method.value,
        report=plan.report,
        instance=InstanceSection(inst.primary, inst.passive, _frozen(inst.T_world_passive, float)),
        T_primary_cframe=_frozen(plan.T_primary_cframe, float),
        T_world_passive_cframe=_frozen(plan.T_world_passive_cframe, float),
        T_gripper_primary=_frozen(plan.T_gripper_primary, float),
        guiding_poses=tuple(PoseWxyz.of_matrix(T) for T in plan.guiding_T_world_gripper),
        table_steps=tuple(int(i) for i in plan.checks.table_steps),
        timing=TimingSection.of_timing(timing),
        path=path,
    )


def plan_to_dict(
    plan: Plan,
    include_path: bool = True,
    speed_fraction: float = PLAYBACK_SPEED_FRACTION,
    timing: Timing | None = None,
) -> dict[str, Any]:
    """:meth:`PlanDocument.to_json_dict` of :func:`plan_document`."""
    return plan_document(plan, include_path, speed_fraction, timing).to_json_dict()
