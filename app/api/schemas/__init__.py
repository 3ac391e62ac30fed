"""Request and response models of the REST API (separate from the planner's domain types).

One module a concept: :mod:`.base` (the request and response bases, shared field types),
:mod:`.requests`, :mod:`.common` (errors, health), :mod:`.demonstrations`, :mod:`.plans`.

Units: metres and radians unless a field name says otherwise (``_deg``, ``_s``). Poses are
``{"position": [x, y, z], "wxyz": [w, x, y, z]}`` or 4×4 row-major matrices, in Baxter's
``base`` frame. Every number in a request must be finite: ``NaN`` and ``Infinity`` (which
Python's JSON reader accepts) are rejected with 422. An integer field takes a number with a
zero fractional part as the integer it is (``96941.0``), as JSON Schema's ``integer`` does;
``true`` and ``"1"`` stay refused (strict models).

:class:`PlanReportOut` has the fields of :class:`planner.transfer.PlanReport`, in its order;
:class:`PlanOut` and its parts those of :class:`planner.document.PlanDocument` and its sections
(``tests/api/test_schemas.py`` holds both); :data:`MethodName` the values of
:class:`planner.transfer.Method`.
"""

from __future__ import annotations

from app.api.schemas.base import (
    MAX_LIBRARY_PLAN,
    DemoId,
    JsonInt,
    Matrix4,
    MethodName,
    PassiveYaw,
    TaskName,
    Vector3,
    Vector4,
)

# Bases of the route modules' own request and response models.
from app.api.schemas.base import _Request as _Request
from app.api.schemas.base import _Response as _Response
from app.api.schemas.common import (
    DeletedOut,
    ErrorOut,
    FieldErrorOut,
    HealthOut,
)
from app.api.schemas.demonstrations import (
    CFramesOut,
    ContainerOut,
    DemonstrationDetail,
    DemonstrationSummary,
    GuidingOut,
    ObjectOut,
    PoseOut,
    QualityOut,
    RecognitionOut,
    RecordedOut,
    ToolOut,
)
from app.api.schemas.plans import (
    AttemptOut,
    ComparisonOut,
    InstanceOut,
    LibraryOut,
    PlanOut,
    PlanPath,
    PlanReportOut,
    PlanSummary,
    TimingOut,
)
from app.api.schemas.requests import (
    UNION_TAGS,
    BudgetIn,
    CompareRequest,
    ContainerDims,
    ContainerSpec,
    PassivePose,
    PlanOptions,
    PlanRequest,
    PresetRef,
    ToolIn,
)

__all__ = [
    "MAX_LIBRARY_PLAN",
    "UNION_TAGS",
    "AttemptOut",
    "BudgetIn",
    "CFramesOut",
    "CompareRequest",
    "ComparisonOut",
    "ContainerDims",
    "ContainerOut",
    "ContainerSpec",
    "DeletedOut",
    "DemoId",
    "DemonstrationDetail",
    "DemonstrationSummary",
    "ErrorOut",
    "FieldErrorOut",
    "GuidingOut",
    "HealthOut",
    "InstanceOut",
    "JsonInt",
    "LibraryOut",
    "Matrix4",
    "MethodName",
    "ObjectOut",
    "PassivePose",
    "PassiveYaw",
    "PlanOptions",
    "PlanOut",
    "PlanPath",
    "PlanReportOut",
    "PlanRequest",
    "PlanSummary",
    "PoseOut",
    "PresetRef",
    "QualityOut",
    "RecognitionOut",
    "RecordedOut",
    "TaskName",
    "TimingOut",
    "ToolIn",
    "ToolOut",
    "Vector3",
    "Vector4",
]
