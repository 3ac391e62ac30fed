"""One study worker: plans every attempt of an instance; the same code under every backend.

A worker holds the demonstrations it was given (read once by the driver) and prepares each
(demonstration, variant) pair the first time it is asked for it, so a process or Ray actor
loads each demonstration once however many instances it plans.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from collections.abc import Mapping
from typing import Any

from planner.cframes import LipRule
from planner.demonstration import Demonstration
from planner.errors import PlannerError
from planner.options import PlanningOptions
from planner.robot import load_left_arm
from planner.segmentation import SegmentationOptions
from planner.study.config import ExperimentConfig, InstanceKey, Variant
from planner.study.results import PLAN_REPORT_COLUMNS, SCOOP_REPORT_COLUMNS, ResultRow
from planner.study.sampling import SampledInstance, sample_instance
from planner.tasks import TaskKind
from planner.tools import in_default_grip
from planner.transfer import (
    PlanReport,
    PreparedDemonstration,
    TaskInstance,
    TransferOptions,
    plan_transfer,
    prepare_demonstration,
)

__all__ = ["StudyWorker", "planning_options", "transfer_options"]


def planning_options(config: ExperimentConfig, variant: Variant) -> PlanningOptions:
    """The options a request would give for one variant of the study."""
    return PlanningOptions(
        tilt_threshold_deg=config.tilt_threshold_deg,
        reroute=variant.reroute,
        lip_rule=LipRule(variant.lip_rule),
        candidate_search=variant.candidate_search,
    )


def transfer_options(config: ExperimentConfig, variant: Variant) -> TransferOptions:
    """The planner options of one variant of the study (the config's region of interest)."""
    segmentation = SegmentationOptions(roi_factor=config.roi_factor)
    return planning_options(config, variant).transfer_options(segmentation)


def report_outcome(report: PlanReport, kind: TaskKind = TaskKind.POUR) -> dict[str, Any]:
    """The row's outcome columns, taken from the report by name (a scoop's own too)."""
    names = PLAN_REPORT_COLUMNS + (SCOOP_REPORT_COLUMNS if kind is TaskKind.SCOOP else ())
    outcome = {name: getattr(report, name) for name in names}
    outcome["message"] = " ".join(str(outcome["message"]).split())  # one line per row
    return outcome


def _error_outcome(
    exc: PlannerError, elapsed_s: float, variant: Variant, kind: TaskKind
) -> dict[str, Any]:
    # A draw the planner refuses (e.g. an undefined C-frame) is a kinematic failure.
    scoop = {"task": kind.value} if kind is TaskKind.SCOOP else {}
    return {
        **scoop,
        "status": "error",
        "reached_goal": False,
        "message": " ".join(f"{type(exc).__name__}: {exc}".split()),
        "collision_free": False,
        "table_collision_free": False,
        "pours_in": False,
        "pour_start_index": None,
        "max_tilt_outside_deg": float("nan"),
        "planning_time_s": elapsed_s,
        "iterations": 0,
        "path_steps": 0,
        "rerouted": False,
        "lip_rule": variant.lip_rule,
        "lip_angle_deg": float("nan"),
        "lift_m": 0.0,
        "candidates_tried": 0,  # no plan was computed
        "lip_label": "",
        "pour_scale": 1.0,
        "passive_heading": "towards_primary",
    }


class StudyWorker:
    """Plans instances of one study.

    Args:
        config: The study's config.
        demonstrations: Demonstration name → demonstration (read by the driver).
    """

    def __init__(self, config: ExperimentConfig, demonstrations: Mapping[str, Demonstration]):
        self.config = config
        self.demonstrations = dict(demonstrations)
        self.arm = load_left_arm()
        self._prepared: dict[tuple[str, str], tuple[PreparedDemonstration, TransferOptions]] = {}

    def prepared(
        self, demonstration: str, variant: Variant
    ) -> tuple[PreparedDemonstration, TransferOptions]:
        key = (demonstration, variant.label)
        if key not in self._prepared:
            options = transfer_options(self.config, variant)
            demo = self.demonstrations[demonstration]
            # A scoop study declares its task; a pour study recognises it as it always did.
            task = self.config.kind if self.config.kind is not TaskKind.POUR else None
            prepared = prepare_demonstration(demo, options, self.arm, task=task)
            self._prepared[key] = (prepared, options)
        return self._prepared[key]

    def _plan_rows(self, key: InstanceKey, variant: Variant, s: SampledInstance) -> list[ResultRow]:
        prepared, options = self.prepared(key.demonstration, variant)
        kind = self.config.kind
        tool = s.tool
        scoop: dict[str, Any] = {}
        if tool is not None:
            # in its default grip: the scoop's rules hold it as the demonstration holds its
            # tool, and the candidate search tries the default grip too
            tool = in_default_grip(tool)
            scoop = {"tool_shape": tool.shape.value, "tool_handle_m": tool.handle_length_m}
        rows = []
        # One instance for every method (it is validated once); a draw it refuses is each
        # method's error.
        task: TaskInstance | PlannerError
        try:
            task = TaskInstance.on_table(s.primary, s.passive, s.x_m, s.y_m, s.yaw_rad, tool=tool)
        except PlannerError as exc:
            task = exc
        for method in self.config.methods:
            started = time.perf_counter()
            try:
                if isinstance(task, PlannerError):
                    raise task
                report = plan_transfer(prepared, task, method, options, self.arm).report
                outcome = report_outcome(report, kind)
            except PlannerError as exc:
                outcome = _error_outcome(exc, time.perf_counter() - started, variant, kind)
            rows.append(
                ResultRow(
                    group=s.group,
                    passive_category=s.passive_category,
                    primary_category=s.primary_category,
                    instance=s.instance,
                    attempt=s.attempt,
                    method=method,
                    primary_a_m=s.primary.a,
                    primary_b_m=s.primary.b,
                    primary_n=s.primary.n,
                    primary_h_m=s.primary.h,
                    passive_a_m=s.passive.a,
                    passive_b_m=s.passive.b,
                    passive_n=s.passive.n,
                    passive_h_m=s.passive.h,
                    passive_x_m=s.x_m,
                    passive_y_m=s.y_m,
                    passive_yaw_rad=s.yaw_rad,
                    counted=False,
                    demonstration=key.demonstration,
                    variant=key.variant,
                    **scoop,
                    **outcome,
                )
            )
        return rows

    def run(self, key: InstanceKey) -> list[ResultRow]:
        """All attempts of one instance: resample until every method reaches the goal."""
        variant = Variant.from_label(key.variant)
        rows: list[ResultRow] = []
        attempt = 0
        try:
            for attempt in range(self.config.max_attempts):
                s = sample_instance(self.config, key.group, key.instance, attempt)
                attempt_rows = self._plan_rows(key, variant, s)
                if all(row.reached_goal for row in attempt_rows):
                    rows += [dataclasses.replace(row, counted=True) for row in attempt_rows]
                    break
                rows += attempt_rows
        except Exception as exc:
            # A non-planner exception is a bug: name the draw so it can be reproduced.
            raise RuntimeError(
                f"{key.demonstration}, variant {key.variant}, group {key.group}, instance "
                f"{key.instance}, attempt {attempt} (seed {self.config.seed}) crashed:\n"
                f"{traceback.format_exc()}"
            ) from exc
        return rows

    def run_many(self, keys: list[InstanceKey]) -> list[list[ResultRow]]:
        return [self.run(key) for key in keys]
