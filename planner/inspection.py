"""What a look at a recording shows, as plain values cached by content.

``motion-transfer demo inspect`` prints a recording's task, its guiding poses, the checks of
the recorded path and its quality grade. All of it follows from the prepared demonstration
and the probe of transfers, which need pinocchio, FCL and the compiled kernels; the values
shown are a few numbers and words. :func:`inspect_cached` keeps them in the disk cache of
:mod:`planner.prepared_cache`, keyed like the preparation, so a second look at the same
content reads two small entries and imports none of the kinematics (this module imports only
the cache; the planner is imported on a miss).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from planner.prepared_cache import derived_cached, prepare_cached

if TYPE_CHECKING:
    from collections.abc import Callable

    from planner.demonstration import Demonstration
    from planner.quality import RecordingQuality
    from planner.tasks import TaskKind
    from planner.transfer import PreparedDemonstration

__all__ = [
    "PourSummary",
    "QualitySummary",
    "RecordingSummary",
    "ScoopSummary",
    "inspect_cached",
    "summarise",
]


@dataclass(frozen=True)
class PourSummary:
    """The pour of a recording.

    Attributes:
        tilt_threshold_deg: Tilt from vertical past which the primary pours [deg].
        lip_heading_deg: The lip about the primary's axis from the fingers' direction [deg].
        lowest_row: Replay row where the lip is lowest.
        pours_in: The recorded path pours into the passive.
        max_tilt_outside_deg: Largest tilt with the lip outside the passive's rim [deg].
    """

    tilt_threshold_deg: float
    lip_heading_deg: float
    lowest_row: int
    pours_in: bool
    max_tilt_outside_deg: float


@dataclass(frozen=True)
class ScoopSummary:
    """The scoop of a recording.

    Attributes:
        tool: The tool, for people (:meth:`planner.tools.Tool.describe`).
        tip_enters: The tip goes below the passive's rim inside its opening.
        tip_depth_m: How far below the rim [m].
        carried_level: The passive's contents were carried within the level tolerance.
        max_carry_tilt_deg: Largest tilt while carrying [deg].
        level_tolerance_deg: The tolerance [deg].
    """

    tool: str
    tip_enters: bool
    tip_depth_m: float
    carried_level: bool
    max_carry_tilt_deg: float
    level_tolerance_deg: float


@dataclass(frozen=True)
class RecordingSummary:
    """What a prepared recording shows (rows are recording rows unless said).

    Attributes:
        kind: ``"pour"`` or ``"scoop"``.
        task_words: How the kind was decided, for people, without the contradiction warning.
        task_ambiguous: The recording does not say which task it is.
        task_evidence: What the recording does, one sentence.
        tool_path_m: Length of the recorded tool path [m].
        max_tilt_deg: Largest tilt of the held object from vertical [deg], at ``max_tilt_row``.
        max_tilt_row: Its row.
        n_segments: Constant-screw segments of the whole recording.
        guiding_rows: Rows of the guiding poses of the whole recording.
        transferred_rows: Rows of those transferred (the region of interest and the task).
        roi_factor: The region of interest, as a multiple of the closest approach.
        task_rows: First and last row of the task near the passive (pouring, or the tip over
            the opening low enough), ``None`` when there is none.
        collision_free: The recorded path keeps the held object clear of the passive.
        table_collision_free: The recorded path keeps it clear of the table.
        warnings: Why the recording may not be its task.
        pour: A pour's figures (``None`` for a scoop).
        scoop: A scoop's figures (``None`` for a pour).
    """

    kind: str
    task_words: str
    task_ambiguous: bool
    task_evidence: str
    tool_path_m: float
    max_tilt_deg: float
    max_tilt_row: int
    n_segments: int
    guiding_rows: tuple[int, ...]
    transferred_rows: tuple[int, ...]
    roi_factor: float
    task_rows: tuple[int, int] | None
    collision_free: bool
    table_collision_free: bool
    warnings: tuple[str, ...]
    pour: PourSummary | None = None
    scoop: ScoopSummary | None = None


@dataclass(frozen=True)
class QualitySummary:
    """A recording's grade (:class:`planner.quality.RecordingQuality` without the probes).

    Attributes:
        grade: ``good``, ``fair``, ``poor`` or ``ungraded``.
        passed: Probe transfers that passed every check.
        probes: Probe transfers planned.
        probe_time_s: CPU time of the probe [s].
        reasons: Why, for people, most important first.
    """

    grade: str
    passed: int
    probes: int
    probe_time_s: float
    reasons: tuple[str, ...]

    @classmethod
    def of(cls, quality: RecordingQuality) -> QualitySummary:
        return cls(
            quality.grade.value,
            quality.passed,
            quality.probes,
            quality.probe_time_s,
            tuple(quality.reasons),
        )


def summarise(prepared: PreparedDemonstration) -> RecordingSummary:
    """The summary of a prepared recording (segments the whole recording again: ~10 ms)."""
    import numpy as np

    from planner.cframes import heading_rad
    from planner.defaults import TILT_THRESHOLD_DEG
    from planner.segmentation import SegmentationOptions, guiding_poses
    from planner.tasks.scoop import ScoopChecks
    from planner.transfer import ROI_FACTOR

    demo, T, checks = prepared.demo, prepared.T_world_gripper, prepared.recorded
    every = guiding_poses(T, np.asarray(demo.T_world_passive), SegmentationOptions())
    rows = np.flatnonzero(prepared.pour_rows)
    recognition = prepared.recognition
    assert recognition is not None  # prepare_demonstration always recognises
    tilt = checks.tilt_deg
    pour = scoop = None
    if isinstance(checks, ScoopChecks):
        assert prepared.tool is not None  # a scoop's tool is declared or estimated
        scoop = ScoopSummary(
            prepared.tool.describe(),
            bool(checks.tip_enters),
            float(checks.tip_depth_m),
            bool(checks.carried_level),
            float(checks.max_carry_tilt_deg),
            float(checks.level_tolerance_deg),
        )
    else:
        pour = PourSummary(
            TILT_THRESHOLD_DEG,
            float(np.degrees(heading_rad(prepared.cframes.T_primary_cframe))),
            int(prepared.cframes.lowest_row),
            bool(checks.pours_in),
            float(checks.max_tilt_outside_deg),
        )
    return RecordingSummary(
        kind=prepared.kind.value,
        task_words=recognition.describe(with_warning=False),
        task_ambiguous=recognition.ambiguous,
        task_evidence=recognition.evidence,
        tool_path_m=float(np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1).sum()),
        max_tilt_deg=float(tilt.max()),
        max_tilt_row=int(tilt.argmax()),
        n_segments=every.n_segments,
        guiding_rows=tuple(int(r) for r in every.rows),
        transferred_rows=tuple(int(r) for r in prepared.guiding.rows),
        roi_factor=ROI_FACTOR,
        task_rows=(int(rows[0]), int(rows[-1])) if len(rows) else None,
        collision_free=bool(checks.collision_free),
        table_collision_free=bool(checks.table_collision_free),
        warnings=tuple(prepared.warnings),
        pour=pour,
        scoop=scoop,
    )


def inspect_cached(
    demo: Demonstration,
    task: TaskKind | None = None,
    *,
    quality: bool = True,
    before_computing: Callable[[], None] | None = None,
) -> tuple[RecordingSummary, QualitySummary | None]:
    """The summary of ``demo`` prepared for ``task`` and, with ``quality``, its grade, each
    from the disk cache when the same content was looked at before, else computed (the
    preparation through :func:`~planner.prepared_cache.prepare_cached`, at most once;
    ``before_computing`` is called first, e.g. to set up the process for the kernels)."""
    prepared: list[PreparedDemonstration] = []

    def prepare() -> PreparedDemonstration:
        if not prepared:
            if before_computing is not None:
                before_computing()
            prepared.append(prepare_cached(demo, task=task))
        return prepared[0]

    def grade() -> QualitySummary:
        from planner.quality import recording_quality

        return QualitySummary.of(recording_quality(prepare()))

    summary = derived_cached(
        "inspect-summary", RecordingSummary, lambda: summarise(prepare()), demo, task=task
    )
    graded = (
        derived_cached("quality-summary", QualitySummary, grade, demo, task=task)
        if quality
        else None
    )
    return summary, graded
