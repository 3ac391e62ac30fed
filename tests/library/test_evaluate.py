"""A tiny evaluation (2 recordings, 2 × 2 regions, 1 instance each) in this process:
the report files, resuming, a changed config refused, a torn line cut off."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from planner.data import DEMONSTRATIONS_DIR
from planner.library.config import EvaluationConfig, sources_of
from planner.library.evaluate import run_evaluation
from planner.library.regions import RegionGrid
from planner.library.report import write_library_report
from planner.library.results import read_rows, rows_in_order, run_totals
from planner.library.sampling import InstanceDistribution
from planner.library.selection import sublibrary_rows
from planner.presets import parse_container
from planner.study import ResultsConfigMismatchError

NAMES = ("demo1_soup_can_bowl", "demo3_soup_can_bowl_side_left")


def _config(**changes: object) -> EvaluationConfig:
    config = EvaluationConfig(
        demonstrations=sources_of([DEMONSTRATIONS_DIR / n for n in NAMES]),
        distribution=InstanceDistribution(
            parse_container("tomato_soup_can"), parse_container("bowl")
        ),
        grid=RegionGrid(2, 2),
        instances_per_region=1,
        seed=7,
    )
    return dataclasses.replace(config, **changes)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("library_eval")
    run = run_evaluation(_config(), out, workers=1, progress=False)
    assert run.complete and run.written == 4
    return out


def test_rows_hold_every_recording_and_replay_the_library(reference: Path) -> None:
    rows = rows_in_order(read_rows(reference / "rows.jsonl"))
    assert [r.key for r in rows] == [(g, 0) for g in range(4)]
    for row in rows:
        assert [r.demonstration for r in row.recordings] == list(NAMES)
        assert sorted(r.rank for r in row.recordings) == [0, 1]
        assert RegionGrid(2, 2).region(row.region).contains(row.x_m, row.y_m)
        if row.library_passed:
            assert row.result(row.library_demonstration).passed
        else:  # the library fails only where every recording fails on its own
            assert not any(r.passed for r in row.recordings)
    replayed = sublibrary_rows(rows, NAMES, max_recordings=4)
    assert [r.library_passed for r in replayed] == [r.library_passed for r in rows]


def test_the_report_writes_coverage_json_figures_and_the_next_demonstration(
    reference: Path, tmp_path: Path
) -> None:
    rows = read_rows(reference / "rows.jsonl")
    report = write_library_report(_config(), rows, tmp_path, run_totals(reference / "rows.jsonl"))
    doc = json.loads((tmp_path / "coverage.json").read_text())
    assert len(doc["regions"]) == 4
    for region in doc["regions"]:
        for key in ("x_range", "y_range", "instances", "passed", "p_hat", "p_lower"):
            assert key in region
        assert region["confidence"] == 0.95 and region["instances"] == 1
        assert {d["name"] for d in region["demonstrations"]} <= set(NAMES)
    pose = doc["next_demonstration"]["bowl_pose"]
    assert set(pose) == {"x", "y", "yaw"}
    assert [c["size"] for c in doc["curve"]] == [0, 1, 2]
    text = report.read_text()
    assert text.rstrip().splitlines()[-3].startswith("**Region")
    assert "## WHERE TO RECORD THE NEXT DEMONSTRATION" in text
    assert (tmp_path / "coverage.png").stat().st_size > 0
    assert (tmp_path / "curve.png").stat().st_size > 0


def test_an_interrupted_evaluation_resumes_to_the_same_rows(
    reference: Path, tmp_path: Path
) -> None:
    first = run_evaluation(_config(), tmp_path, workers=1, progress=False, stop_after=2)
    assert first.written == 2 and not first.complete
    with (tmp_path / "rows.jsonl").open("a") as f:
        f.write('{"region": 3, "ind')  # a line torn by a crash
    second = run_evaluation(_config(), tmp_path, workers=1, progress=False)
    assert (second.already_done, second.written) == (2, 2) and second.complete
    ours = rows_in_order(read_rows(tmp_path / "rows.jsonl"))
    theirs = rows_in_order(read_rows(reference / "rows.jsonl"))
    strip = [dataclasses.replace(r, time_s=0.0) for r in ours]
    assert strip == [dataclasses.replace(r, time_s=0.0) for r in theirs]
    assert len(json.loads((tmp_path / "rows.meta.json").read_text())["sessions"]) == 2


def test_resuming_with_another_config_is_refused_but_a_new_confidence_is_not(
    reference: Path,
) -> None:
    with pytest.raises(ResultsConfigMismatchError, match="seed"):
        run_evaluation(_config(seed=8), reference, workers=1, progress=False)
    run = run_evaluation(_config(confidence=0.8), reference, workers=1, progress=False)
    assert run.written == 0 and run.already_done == 4


def test_the_config_is_rebuilt_from_the_rows_metadata_and_reported_again(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from app.cli import main
    from planner.library.results import config_from_meta

    rebuilt = config_from_meta(reference / "rows.jsonl", confidence=0.5)
    assert rebuilt.digest() == _config().digest() and rebuilt.confidence == 0.5
    assert (
        main(["library", "report", str(reference), "--confidence", "0.5", "--out", str(tmp_path)])
        == 0
    )
    doc = json.loads((tmp_path / "coverage.json").read_text())
    assert {r["confidence"] for r in doc["regions"]} == {0.5}
    assert main(["library", "report", str(tmp_path / "nothing")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
