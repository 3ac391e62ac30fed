"""Planning off the event loop: the computation shared by threads and worker processes.

:func:`compute_plans` is the one place a transfer is planned for the service. It runs either
in a thread of the server (the blocking :meth:`~app.service.PlanningService.plan` the scene
uses, or the thread pool in tests) or in a worker process (:func:`documents_in_process`, the
default pool of the REST API). Worker processes keep the GIL away from the event loop and run
at a lower CPU priority, so ``/api/health`` stays quick however busy the planners are; each
one owns its arm model and reads demonstrations from the database itself (read only), caching
their preparation.

Errors cross the process boundary as :class:`WorkerError` (planner exceptions with custom
constructors do not unpickle); :meth:`WorkerError.original` turns them back.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from planner.checks import CheckOptions
from planner.demonstration import load_demonstration_texts
from planner.errors import InvalidInputError, JointLimitError, PlannerError, UnreachableError
from planner.export import plan_to_dict
from planner.motion import MotionOptions
from planner.robot import BaxterLeftArm
from planner.transfer import (
    Method,
    Plan,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
    prepare_demonstration,
)

__all__ = [
    "PLANNER_NICENESS",
    "MissingDemonstrationError",
    "PlanDocument",
    "WorkerError",
    "compute_plans",
    "documents_in_process",
    "init_process",
    "plan_documents",
    "warm_process",
]

# Worker processes yield the CPU to the server process (event loop, storage) [nice steps].
PLANNER_NICENESS = 10


class MissingDemonstrationError(LookupError):
    """The demonstration is not in the database (deleted meanwhile, or never there)."""


class WorkerError(Exception):
    """A planner error carried out of a worker process as ``(kind, message)``.

    ``kind`` is ``"gone"`` (no such demonstration), ``"invalid"``, ``"unreachable"``,
    ``"joint_limit"`` or ``"planner"``.
    """

    _KINDS: ClassVar[dict[str, type[Exception]]] = {
        "gone": MissingDemonstrationError,
        "invalid": InvalidInputError,
        "unreachable": UnreachableError,
        "joint_limit": JointLimitError,
    }

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(kind, message)
        self.kind = kind
        self.message = message

    def original(self) -> Exception:
        """The error it stands for (``PlannerError`` for an unknown kind)."""
        return self._KINDS.get(self.kind, PlannerError)(self.message)


@dataclass(frozen=True)
class PlanningOptions:
    """What a planning request may tune (the API's ``options``).

    Attributes:
        tilt_threshold_deg: Tilt from vertical at which the primary pours [deg].
        reroute: Let the planner re-route the approach to the first guiding pose through
            another arm configuration when joint limits stop the screws.
    """

    tilt_threshold_deg: float = CheckOptions().tilt_threshold_deg
    reroute: bool = True

    def transfer_options(self) -> TransferOptions:
        return TransferOptions(
            motion=MotionOptions() if self.reroute else MotionOptions(reroute_attempts=0),
            checks=CheckOptions(tilt_threshold_deg=float(self.tilt_threshold_deg)),
        )

    def to_json(self) -> dict[str, Any]:
        return {"tilt_threshold_deg": float(self.tilt_threshold_deg), "reroute": self.reroute}


def compute_plans(
    prepared: PreparedDemonstration,
    instance: TaskInstance,
    methods: tuple[Method, ...],
    options: PlanningOptions,
    arm: BaxterLeftArm,
) -> list[Plan]:
    """Plan ``instance`` with each method; ``arm`` must belong to the calling thread."""
    transfer = options.transfer_options()
    return [plan_transfer(prepared, instance, m, transfer, arm=arm) for m in methods]


@dataclass(frozen=True)
class PlanDocument:
    """A plan as stored: its method, and JSON texts of the report and the whole document."""

    method: str
    report_json: str
    result_json: str


def plan_documents(plans: list[Plan]) -> list[PlanDocument]:
    """:func:`planner.export.plan_to_dict` (with the path) of each plan, as JSON text."""
    out = []
    for plan in plans:
        doc = plan_to_dict(plan, include_path=True)
        # allow_nan=False: NaN is not JSON; a NaN here is a planner bug and must fail loudly.
        out.append(
            PlanDocument(
                plan.method.value,
                json.dumps(doc["report"], allow_nan=False),
                json.dumps(doc, allow_nan=False),
            )
        )
    return out


# ------------------------------------------------------------------------------- processes

_db_path: Path | None = None
_arm: BaxterLeftArm | None = None
_prepared: dict[int, PreparedDemonstration] = {}


def init_process(db_path: str) -> None:
    """Initializer of a worker process: lower priority, own arm model, database path."""
    global _db_path, _arm
    # Ctrl-C is for the server, which then shuts the pool down in order.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(PLANNER_NICENESS)
    _db_path = Path(db_path)
    _arm = BaxterLeftArm()


def _load_prepared(demo_id: int) -> PreparedDemonstration:
    cached = _prepared.get(demo_id)
    if cached is not None:
        return cached
    assert _db_path is not None and _arm is not None, "init_process was not run"
    # Ids are never reused (AUTOINCREMENT), so a cached id always means the same texts.
    conn = sqlite3.connect(f"file:{_db_path}?mode=ro", uri=True, timeout=30.0)
    try:
        row = conn.execute(
            "SELECT name, joint_angles, object_poses, task_json FROM demonstrations WHERE id = ?",
            (demo_id,),
        ).fetchone()
    finally:
        conn.close()
    if row is None:
        raise MissingDemonstrationError(demo_id)
    name, joints, poses, task = row
    prepared = prepare_demonstration(load_demonstration_texts(joints, poses, task, name), arm=_arm)
    _prepared[demo_id] = prepared
    return prepared


def documents_in_process(
    demo_id: int, instance: TaskInstance, methods: tuple[Method, ...], options: PlanningOptions
) -> list[PlanDocument]:
    """Worker-process entry point: :func:`compute_plans`, then :func:`plan_documents`."""
    try:
        prepared = _load_prepared(demo_id)
        assert _arm is not None
        plans = compute_plans(prepared, instance, methods, options, _arm)
        return plan_documents(plans)
    except MissingDemonstrationError:
        raise WorkerError("gone", f"demonstration {demo_id} not found") from None
    except InvalidInputError as exc:
        raise WorkerError("invalid", str(exc)) from None
    except JointLimitError as exc:  # before its base class UnreachableError
        raise WorkerError("joint_limit", str(exc)) from None
    except UnreachableError as exc:
        raise WorkerError("unreachable", str(exc)) from None
    except PlannerError as exc:
        raise WorkerError("planner", str(exc)) from None


def warm_process(demo_ids: list[int]) -> int:
    """Prepare demonstrations in a worker so that its first plans are fast."""
    for demo_id in demo_ids:
        with contextlib.suppress(MissingDemonstrationError, PlannerError):
            _load_prepared(demo_id)
    return os.getpid()
