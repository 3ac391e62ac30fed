"""Stored plans out to the robot: why one may not leave, and the Baxter playback CSV.

Both go through :mod:`planner.export` on the stored record's typed report and joint path.
"""

from __future__ import annotations

from app.errors import Conflict, NotFound
from app.service.catalogue import Catalogue
from app.service.records import Records
from planner.errors import NotExportableError
from planner.export import DEFAULT_SPEED_FRACTION, path_to_csv

__all__ = ["CSV_SPEED_FRACTION", "Exporter"]

# Speed of the exported playback, as a fraction of the joint velocity and acceleration limits.
CSV_SPEED_FRACTION = DEFAULT_SPEED_FRACTION


class Exporter:
    """Stored plans as Baxter playback files."""

    def __init__(self, records: Records, catalogue: Catalogue) -> None:
        self._records = records
        self._catalogue = catalogue

    def refusal(self, plan_id: int) -> str | None:
        """Why a stored plan may not be played on the robot (``None``: it may); see
        :func:`planner.export.export_refusal`.

        Raises:
            NotFound: No such plan.
        """
        return self._records.get(plan_id, include_path=False).export_refusal

    def csv(
        self, plan_id: int, force: bool = False, speed_fraction: float = CSV_SPEED_FRACTION
    ) -> str:
        """The plan as a Baxter playback CSV (recorder layout, 100 Hz).

        The left arm follows the planned path within ``speed_fraction`` (default
        :data:`CSV_SPEED_FRACTION`, the clock of the stored document's ``path.time_s``) of the
        velocity and acceleration limits (:mod:`planner.timing`); the right arm and both
        grippers hold the demonstration's first recorded row.

        Raises:
            NotFound: No such plan.
            Conflict: The plan did not pass its checks (the reason) and ``force`` is false.
            InvalidInputError: ``speed_fraction`` not in [0.01, 1].
        """
        record = self._records.get(plan_id)
        q = record.path_q
        if q is None:  # stored documents always carry the path
            raise NotFound(f"plan {plan_id} has no joint path")
        template = self._catalogue.record(record.demonstration_id).demonstration.recording
        try:
            return path_to_csv(q, record.report, template, speed_fraction, force=force)
        except NotExportableError as exc:
            raise Conflict(
                f"plan {plan_id} is not exportable to the robot: {exc} "
                "(?force=true exports it anyway)"
            ) from None
