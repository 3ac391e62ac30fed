"""planner.study.results: rows from PlanReport, typed CSV cells, legacy files."""

from __future__ import annotations

import dataclasses
import gzip
import math
import shutil
from pathlib import Path

import pytest

from planner.demonstration import read_demonstration
from planner.study import (
    COLUMNS,
    ResultRow,
    ResultsFileError,
    Variant,
    load_study,
    read_results,
    run_experiment,
    sample_instance,
)
from planner.study.config import InstanceKey
from planner.study.results import (
    LEGACY_COLUMNS,
    NOT_IN_ROWS,
    PLAN_REPORT_COLUMNS,
    SCOOP_COLUMNS,
    SCOOP_REPORT_COLUMNS,
)
from planner.study.worker import StudyWorker, transfer_options
from planner.transfer import PlanReport, TaskInstance, plan_transfer
from study.support import DEMO1, REPO, tiny_config_dict, write_config


def test_row_columns_are_the_plan_report_fields_plus_the_study_keys() -> None:
    report_fields = {f.name: f for f in dataclasses.fields(PlanReport)}
    row_fields = {f.name: f for f in dataclasses.fields(ResultRow)}
    scoop = set(SCOOP_REPORT_COLUMNS)
    assert set(PLAN_REPORT_COLUMNS) | scoop | set(NOT_IN_ROWS) == set(report_fields)
    assert not scoop & set(PLAN_REPORT_COLUMNS)  # a pour's rows keep exactly their columns
    assert set(PLAN_REPORT_COLUMNS) <= set(COLUMNS)
    assert scoop <= set(SCOOP_COLUMNS) - set(COLUMNS)
    for name in (*PLAN_REPORT_COLUMNS, *SCOOP_REPORT_COLUMNS):
        # The same type, parsed from CSV text (Annotated), optional only for legacy rows.
        row_type = str(row_fields[name].type)
        base = {"CsvBool": "bool", "CsvOptionalInt": "int | None", "CsvOptionalBool": "bool"}
        assert base.get(row_type, row_type) == str(report_fields[name].type), name
    # Columns are only ever added at the end; a scoop study's after the pour's.
    assert COLUMNS[: len(LEGACY_COLUMNS)] == LEGACY_COLUMNS
    assert SCOOP_COLUMNS[: len(COLUMNS)] == COLUMNS and COLUMNS[-1] == "passive_heading"
    assert LEGACY_COLUMNS[0] == "group" and LEGACY_COLUMNS[-1] == "message"


def test_worker_rows_carry_the_plan_reports_values() -> None:
    study = load_study(REPO / "assets" / "experiments" / "paper.json").with_changes(max_attempts=1)
    config = study.config
    worker = StudyWorker(config, {DEMO1.name: read_demonstration(DEMO1)})
    variant = config.variants[0]
    key = InstanceKey(DEMO1.name, variant.label, 5, 3)
    rows = worker.run(key)
    assert [r.method for r in rows] == list(config.methods)
    s = sample_instance(config, 5, 3, 0)
    prepared, options = worker.prepared(DEMO1.name, variant)
    assert options == transfer_options(config, variant)
    assert options.lip_rule.value == "paper" and options.candidate_search is False
    for row in rows:
        task = TaskInstance.on_table(s.primary, s.passive, s.x_m, s.y_m, s.yaw_rad)
        report = plan_transfer(prepared, task, row.method, options, worker.arm).report
        for name in PLAN_REPORT_COLUMNS:
            if name == "planning_time_s":
                continue
            ours, theirs = getattr(row, name), getattr(report, name)
            if isinstance(theirs, float) and math.isnan(theirs):
                assert math.isnan(ours), name
            else:
                assert ours == theirs, name
        assert (row.demonstration, row.variant, row.group, row.instance) == tuple(key)


def _row(**changes: object) -> ResultRow:
    values: dict[str, object] = dict.fromkeys(COLUMNS, 0)
    values.update(
        passive_category="fat_tall",
        primary_category="fat_tall",
        method="cframe",
        status="converged",
        message="reached, with a comma",
        demonstration="demo",
        variant="paper",
        lip_rule="paper",
        lip_label="demonstration side",
        passive_heading="towards_primary",
        pour_start_index=None,
        rerouted=False,
        max_tilt_outside_deg=float("nan"),
    )
    for name in ("reached_goal", "collision_free", "table_collision_free", "pours_in", "counted"):
        values[name] = True
    values.update(changes)
    return ResultRow(**values)  # type: ignore[arg-type]


def test_cells_round_trip_and_bad_cells_name_the_column() -> None:
    row = _row(primary_a_m=0.1 + 0.2, pour_start_index=7)
    back = ResultRow.from_cells(row.cells())
    assert back.primary_a_m == 0.1 + 0.2 and back.pour_start_index == 7
    assert math.isnan(back.max_tilt_outside_deg)
    assert dataclasses.replace(back, max_tilt_outside_deg=0.0) == dataclasses.replace(
        row, max_tilt_outside_deg=0.0
    )
    assert ResultRow.from_cells(_row(pour_start_index=None).cells()).pour_start_index is None
    cells = row.cells()
    cells[COLUMNS.index("reached_goal")] = "yes"
    with pytest.raises(ValueError, match="reached_goal"):
        ResultRow.from_cells(cells)
    cells = row.cells()
    cells[COLUMNS.index("iterations")] = "many"
    with pytest.raises(ValueError, match="iterations"):
        ResultRow.from_cells(cells)
    with pytest.raises(ValueError, match="cells, expected"):
        ResultRow.from_cells(row.cells()[:-1])


@pytest.fixture()
def legacy_results(tmp_path: Path) -> Path:
    """The shipped re-routing study's results, written before the added columns."""
    study = REPO / "assets" / "studies" / "paper_reroute"
    results = tmp_path / "results.csv"
    with gzip.open(study / "results.csv.gz", "rb") as f, results.open("wb") as out:
        shutil.copyfileobj(f, out)
    shutil.copy(study / "results.meta.json", tmp_path / "results.meta.json")
    return results


def test_legacy_results_read_with_the_added_columns_from_the_metadata(
    legacy_results: Path,
) -> None:
    rows = read_results(legacy_results)
    lines = legacy_results.read_text(encoding="utf-8").splitlines()
    assert lines[0].split(",") == list(LEGACY_COLUMNS)
    assert len(rows) == len(lines) - 1 == 12804
    assert {r.demonstration for r in rows} == {"demo1_soup_can_bowl"}
    assert {r.variant for r in rows} == {Variant("paper", True, False).label}
    assert {r.rerouted for r in rows} == {None}  # not recorded then, and not made up
    assert {(r.lip_rule, r.lift_m, r.candidates_tried) for r in rows} == {("paper", 0.0, 1)}


def test_legacy_results_are_not_resumed(legacy_results: Path) -> None:
    study = load_study(REPO / "assets" / "experiments" / "paper_reroute.json")
    before = legacy_results.read_bytes()
    with pytest.raises(ResultsFileError, match=r"older version.*--no-resume"):
        run_experiment(study, legacy_results, workers=1, progress=False)
    assert legacy_results.read_bytes() == before


def test_resume_refuses_renamed_demonstration_folders(tmp_path: Path) -> None:
    """One demonstration is hashed by content only; its name is in every row, so a rename
    must not let a resume mix two names."""
    from study.support import copy_demo

    copy_demo(tmp_path / "one")
    config = write_config(tmp_path, tiny_config_dict(demonstration="one"))
    results = tmp_path / "results.csv"
    run_experiment(load_study(config), results, workers=1, progress=False, stop_after=1)
    (tmp_path / "one").rename(tmp_path / "two")
    config.write_text(config.read_text().replace('"one"', '"two"'), encoding="utf-8")
    with pytest.raises(ResultsFileError, match="demonstration folder names"):
        run_experiment(load_study(config), results, workers=1, progress=False)
