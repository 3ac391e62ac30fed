"""Tests for planner.experiment (config, sampling, runner, resume) and planner.study_report."""

from __future__ import annotations

import copy
import csv
import json
import math
import re
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import pytest

import planner.experiment as experiment
from planner.errors import InvalidInputError
from planner.experiment import (
    CATEGORIES,
    CATEGORY_TITLES,
    COLUMNS,
    ExperimentConfig,
    ExperimentConfigError,
    ResultsConfigMismatchError,
    ResultsFileError,
    config_from_dict,
    config_hash,
    load_config,
    main,
    meta_path_for,
    read_meta,
    read_results,
    run_experiment,
    sample_instance,
)
from planner.study_report import PAPER_TABLE_I, summarize, write_report

REPO = Path(__file__).resolve().parents[1]
PAPER_CONFIG = REPO / "assets" / "experiments" / "paper.json"
# Columns that legitimately differ between two runs of the same instances.
TIMING_COLUMNS = ("planning_time_s",)
FLOAT_COLUMNS = ("max_tilt_outside_deg",)


def tiny_config_dict(**changes: Any) -> dict[str, Any]:
    """The default config cut to 2 groups × 2 n values × 1 instance."""
    data = json.loads(PAPER_CONFIG.read_text(encoding="utf-8"))
    data.update(
        name="tiny",
        n_values=[2.0, 4.0],
        instances_per_n=1,
        max_attempts=4,
        passive_categories=["fat_short"],
        primary_categories=["fat_short", "thin_tall"],
    )
    data.update(changes)
    return data


def write_config(folder: Path, data: dict[str, Any], name: str = "config.json") -> Path:
    path = folder / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _cell_key(column: str, text: str) -> str:
    # Floats from two processes can differ in the last bit (numpy picks SIMD kernels by
    # memory alignment); 10 significant digits is far below any physical meaning.
    if column in FLOAT_COLUMNS and text:
        return f"{float(text):.10g}"
    return text


def comparable(rows: list[dict[str, str]]) -> Counter[tuple[tuple[str, str], ...]]:
    """Rows as a multiset, without the timing columns."""
    return Counter(
        tuple((k, _cell_key(k, v)) for k, v in sorted(r.items()) if k not in TIMING_COLUMNS)
        for r in rows
    )


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> tuple[ExperimentConfig, Path]:
    """An uninterrupted reference run with 2 worker processes."""
    folder = tmp_path_factory.mktemp("tiny")
    config = load_config(write_config(folder, tiny_config_dict()))
    results = folder / "results.csv"
    summary = run_experiment(config, results, workers=2, progress=False)
    assert summary.complete and not summary.interrupted
    assert summary.written == config.instance_count == 4
    return config, results


# ---------------------------------------------------------------------------------- config


@pytest.mark.parametrize(
    ("config_name", "study"),
    [("paper", "paper"), ("paper_demo2", "demo2"), ("paper_reroute", "paper_reroute")],
)
def test_shipped_results_belong_to_their_config(config_name: str, study: str) -> None:
    """The shipped study results were made with the shipped config and demonstration (a
    change to either would make the report describe results it did not produce)."""
    config = load_config(REPO / "assets" / "experiments" / f"{config_name}.json")
    meta = json.loads((REPO / "assets" / "studies" / study / "results.meta.json").read_text())
    assert meta["config_hash"] == config_hash(config)


def test_paper_config_follows_the_protocol() -> None:
    config = load_config(PAPER_CONFIG)
    assert len(config.groups) == 16
    assert config.instances_per_group == 200 and config.instance_count == 3200
    assert config.n_values == (0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 4.0, 5.0, 7.0, 8.0)
    assert config.instances_per_n == 20
    assert config.methods == ("cframe", "baseline")
    assert config.seed == 0 and config.tilt_threshold_deg == 40.0
    assert config.demonstration_dir.name == "demo1_soup_can_bowl"
    # REFERENCE §2 thresholds.
    assert (config.passive.thin_below_m, config.passive.short_below_m) == (0.08, 0.055)
    assert (config.primary.thin_below_m, config.primary.short_below_m) == (0.0325, 0.10)


@pytest.mark.parametrize(
    ("change", "key"),
    [
        (lambda d: d.update(sede=1), "sede"),
        (lambda d: d.pop("seed"), "seed"),
        (lambda d: d.update(seed=-1), "seed"),
        (lambda d: d.update(methods=["cframe", "magic"]), "methods"),
        (lambda d: d["passive"]["ab_m"].update(thin=[0.05, 0.09]), "passive.ab_m.thin"),
        (lambda d: d["primary"]["h_m"].update(tall=[0.09, 0.16]), "primary.h_m.tall"),
        (lambda d: d["primary"]["ab_m"].update(fat=[0.05, 0.04]), "primary.ab_m.fat"),
        (lambda d: d["table"].update(x_m=[0.7, 1.6]), "table"),
        (lambda d: d.update(n_values=[2.0, 2.0]), "n_values"),
        (lambda d: d.update(n_values=[0.1]), "n_values[0]"),
        (lambda d: d.update(n_pairing="mixed"), "n_pairing"),
        (lambda d: d.update(instances_per_n=0), "instances_per_n"),
        (lambda d: d.update(tilt_threshold_deg="40"), "tilt_threshold_deg"),
        (lambda d: d.update(demonstration="no/such/folder"), "demonstration"),
        (lambda d: d.update(primary_categories=["fat_tal"]), "primary_categories"),
        (lambda d: d.update(reroute_first_approach="yes"), "reroute_first_approach"),
    ],
)
def test_bad_config_names_the_key(tmp_path: Path, change: Any, key: str) -> None:
    data = copy.deepcopy(tiny_config_dict())
    change(data)
    path = write_config(tmp_path, data)
    with pytest.raises(ExperimentConfigError) as info:
        load_config(path)
    assert info.value.key == key
    assert str(path) in str(info.value) and repr(key) in str(info.value)


def test_config_file_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    with pytest.raises(ExperimentConfigError, match="invalid JSON"):
        load_config(bad)
    with pytest.raises(ExperimentConfigError, match="cannot read"):
        load_config(tmp_path / "missing.json")


def test_demonstration_resolves_against_config_folder_first(tmp_path: Path) -> None:
    demo = tmp_path / "demos" / "mine"
    demo.mkdir(parents=True)
    for f in (REPO / "assets" / "demonstrations" / "demo1_soup_can_bowl").iterdir():
        (demo / f.name).write_bytes(f.read_bytes())
    config = load_config(write_config(tmp_path, tiny_config_dict(demonstration="demos/mine")))
    assert config.demonstration_dir == demo.resolve()
    # Same content elsewhere: same hash, so results stay resumable after a move.
    assert config_hash(config) == config_hash(config_from_dict(tiny_config_dict()))


def test_hash_follows_what_decides_results() -> None:
    base = config_from_dict(tiny_config_dict())
    assert config_hash(base) == config_hash(config_from_dict(tiny_config_dict(name="other")))
    assert config_hash(base) != config_hash(config_from_dict(tiny_config_dict(seed=1)))
    # Re-routing is off unless asked for, and decides the results.
    off = config_from_dict(tiny_config_dict(reroute_first_approach=False))
    on = config_from_dict(tiny_config_dict(reroute_first_approach=True))
    assert not base.reroute_first_approach and on.reroute_first_approach
    assert config_hash(off) == config_hash(base) != config_hash(on)


def test_hash_ignores_the_demonstration_description(tmp_path: Path) -> None:
    demo = tmp_path / "demo"
    demo.mkdir()
    for f in (REPO / "assets" / "demonstrations" / "demo1_soup_can_bowl").iterdir():
        (demo / f.name).write_bytes(f.read_bytes())
    config = load_config(write_config(tmp_path, tiny_config_dict(demonstration="demo")))
    before = config_hash(config)
    task = json.loads((demo / "task.json").read_text(encoding="utf-8"))
    task["description"] = "renamed"
    (demo / "task.json").write_text(json.dumps(task, indent=4), encoding="utf-8")
    assert config_hash(config) == before  # free text and layout do not count
    task["primary"]["h"] = task["primary"]["h"] + 0.01
    (demo / "task.json").write_text(json.dumps(task), encoding="utf-8")
    assert config_hash(config) != before  # geometry does


# -------------------------------------------------------------------------------- sampling


def test_sampling_is_reproducible_and_inside_the_category() -> None:
    config = load_config(PAPER_CONFIG)
    for g, passive_cat, primary_cat in config.groups:
        for i in (0, 57, 199):
            s = sample_instance(config, g, i)
            assert s == sample_instance(config, g, i)
            assert s != sample_instance(config, g, i, attempt=1)
            assert (s.passive_category, s.primary_category) == (passive_cat, primary_cat)
            assert config.passive.category(s.passive.a, s.passive.b, s.passive.h) == passive_cat
            assert config.primary.category(s.primary.a, s.primary.b, s.primary.h) == primary_cat
            assert s.primary.n == s.passive.n == config.n_values[i % 10]
            assert config.table.x_m.low <= s.x_m < config.table.x_m.high
            assert config.table.y_m.low <= s.y_m < config.table.y_m.high
            yaw = config.table.yaw_deg
            assert math.radians(yaw.low) <= s.yaw_rad < math.radians(yaw.high)


def test_independent_n_pairing_draws_the_passive_n_from_the_list() -> None:
    config = config_from_dict(tiny_config_dict(n_pairing="independent", n_values=[0.5, 2.0, 8.0]))
    passive_n = {sample_instance(config, 5, 0, k).passive.n for k in range(40)}
    assert passive_n == {0.5, 2.0, 8.0}
    assert {sample_instance(config, 5, 0, k).primary.n for k in range(40)} == {0.5}
    assert [config.n_of(i) for i in range(4)] == [0.5, 2.0, 8.0, 0.5]


def test_every_n_gets_instances_per_n_instances() -> None:
    config = load_config(PAPER_CONFIG)
    counts = Counter(config.n_of(i) for i in range(config.instances_per_group))
    assert counts == dict.fromkeys(config.n_values, config.instances_per_n)


def test_sampling_does_not_depend_on_the_selected_groups() -> None:
    full = load_config(PAPER_CONFIG)
    subset = full.with_changes(passive_categories=("fat_short",), instances_per_n=20)
    g = 4 * CATEGORIES.index("fat_short") + CATEGORIES.index("thin_tall")
    assert sample_instance(full, g, 33, 2) == sample_instance(subset, g, 33, 2)


# ---------------------------------------------------------------------------------- runner


def test_rows_have_the_columns_and_the_protocol(tiny: tuple[ExperimentConfig, Path]) -> None:
    config, results = tiny
    with results.open(encoding="utf-8") as f:
        assert next(csv.reader(f)) == list(COLUMNS)
    rows = csv_rows(results)
    attempts: dict[tuple[str, str], dict[int, list[dict[str, str]]]] = defaultdict(dict)
    for r in rows:
        attempts[(r["group"], r["instance"])].setdefault(int(r["attempt"]), []).append(r)
    assert len(attempts) == config.instance_count
    for by_attempt in attempts.values():
        assert sorted(by_attempt) == list(range(len(by_attempt)))  # 0, 1, … no gaps
        for k, group in by_attempt.items():
            assert sorted(r["method"] for r in group) == sorted(config.methods)
            reached = all(r["reached_goal"] == "true" for r in group)
            counted = {r["counted"] for r in group}
            assert counted == {"true" if reached else "false"}
            if reached:
                assert k == max(by_attempt)  # resampling stops at the first good draw
        last = by_attempt[max(by_attempt)]
        if last[0]["counted"] == "false":
            assert len(by_attempt) == config.max_attempts
    # The sampled parameters are the ones sample_instance gives.
    r = rows[0]
    s = sample_instance(config, int(r["group"]), int(r["instance"]), int(r["attempt"]))
    assert float(r["primary_a_m"]) == s.primary.a and float(r["passive_yaw_rad"]) == s.yaw_rad
    meta = read_meta(results)
    assert meta is not None and meta["config_hash"] == config_hash(config)
    assert meta["sessions"][-1]["state"] == "finished"
    assert meta["sessions"][-1]["plans"] == len(rows)


def test_resume_after_stop_and_torn_tail_matches_uninterrupted_run(
    tiny: tuple[ExperimentConfig, Path], tmp_path: Path
) -> None:
    config, reference = tiny
    results = tmp_path / "results.csv"
    first = run_experiment(config, results, workers=1, progress=False, stop_after=2)
    assert first.written == 2 and not first.complete
    # Simulate a kill during a write: the last instance loses its last row and a partial
    # line is left behind.
    lines = results.read_text(encoding="utf-8").splitlines(keepends=True)
    results.write_text("".join(lines[:-1]) + lines[-1][:25], encoding="utf-8")
    second = run_experiment(config, results, workers=1, progress=False)
    assert second.dropped_rows > 0
    assert second.already_done == 1 and second.written == 3 and second.complete
    assert comparable(csv_rows(results)) == comparable(csv_rows(reference))
    keys = [(r.key, r.attempt, r.method) for r in read_results(results)]
    assert len(keys) == len(set(keys))  # no duplicates
    # Resuming a complete file does nothing.
    again = run_experiment(config, results, workers=1, progress=False)
    assert again.written == 0 and again.complete
    assert len(read_results(results)) == len(keys)


def test_keyboard_interrupt_keeps_whole_instances(
    tiny: tuple[ExperimentConfig, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    config, reference = tiny
    results = tmp_path / "results.csv"
    original = experiment._ResultsStore.append
    calls = {"n": 0}

    def append_then_interrupt(self: Any, rows: Any) -> None:
        if calls["n"] == 1:
            raise KeyboardInterrupt
        calls["n"] += 1
        original(self, rows)

    monkeypatch.setattr(experiment._ResultsStore, "append", append_then_interrupt)
    summary = run_experiment(config, results, workers=1, progress=False)
    assert summary.interrupted and summary.written == 1
    err = capsys.readouterr().err
    assert "Interrupted" in err and "Resume with" in err and str(results) in err
    meta = read_meta(results)
    assert meta is not None and meta["sessions"][-1]["state"] == "interrupted"
    monkeypatch.setattr(experiment._ResultsStore, "append", original)
    summary = run_experiment(config, results, workers=1, progress=False)
    assert summary.complete and summary.already_done == 1
    assert comparable(csv_rows(results)) == comparable(csv_rows(reference))


def test_resuming_with_another_config_is_refused(
    tiny: tuple[ExperimentConfig, Path], tmp_path: Path
) -> None:
    config, reference = tiny
    results = tmp_path / "results.csv"
    results.write_bytes(reference.read_bytes())
    meta_path_for(results).write_bytes(meta_path_for(reference).read_bytes())
    other = config.with_changes(seed=7)
    with pytest.raises(ResultsConfigMismatchError) as info:
        run_experiment(other, results, workers=1, progress=False)
    message = str(info.value)
    assert str(results) in message and "different experiment config" in message
    assert "seed" in info.value.differing_keys and "--no-resume" in message
    assert results.read_bytes() == reference.read_bytes()  # untouched
    # Without metadata the config cannot be verified either.
    meta_path_for(results).unlink()
    with pytest.raises(ResultsFileError, match="no metadata"):
        run_experiment(config, results, workers=1, progress=False)
    # --no-resume starts fresh.
    fresh = run_experiment(other, results, workers=1, progress=False, resume=False, stop_after=1)
    assert fresh.already_done == 0 and len({r.key for r in read_results(results)}) == 1


def test_damaged_results_are_refused(tiny: tuple[ExperimentConfig, Path], tmp_path: Path) -> None:
    config, reference = tiny
    results = tmp_path / "results.csv"
    lines = reference.read_text(encoding="utf-8").splitlines(keepends=True)
    results.write_text(lines[0] + lines[1] + "".join(lines[1:]), encoding="utf-8")
    meta_path_for(results).write_bytes(meta_path_for(reference).read_bytes())
    with pytest.raises(ResultsFileError, match="line 3: duplicate row"):
        run_experiment(config, results, workers=1, progress=False)


# ---------------------------------------------------------------------------------- report


def _table_after(report: str, heading: str) -> dict[str, list[str]]:
    """Rows (by first cell) of the first Markdown table after ``heading``."""
    rest = report.split(heading, 1)[1]
    out: dict[str, list[str]] = {}
    started = False
    for ln in rest.splitlines():
        if ln.startswith("|"):
            started = True
            cells = [c.strip() for c in ln.strip("|").split("|")]
            out[cells[0].strip("*")] = cells[1:]
        elif started:
            break
    assert out, f"no table after {heading!r}"
    return out


def test_report_numbers_are_the_counts_of_the_rows(
    tiny: tuple[ExperimentConfig, Path], tmp_path: Path
) -> None:
    config, results = tiny
    report_path = write_report(results, tmp_path / "report", config)
    report = report_path.read_text(encoding="utf-8")
    rows = csv_rows(results)
    # Independent tally straight from the CSV text.
    counted: dict[tuple[str, str], dict[str, list[dict[str, str]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for r in rows:
        if r["counted"] == "true":
            counted[(r["passive_category"], r["primary_category"])][r["method"]].append(r)
    primaries = [q for q in CATEGORIES if q in config.primary_categories]
    table_i = _table_after(report, "## Table I")
    counts = _table_after(report, "Counts behind Table I")
    pours = _table_after(report, "## Pouring in")
    header = _table_after(report, "## Table I")["passive \\ primary"]
    assert header == [CATEGORY_TITLES[q] for q in primaries]
    for (p, q), by_method in counted.items():
        col = primaries.index(q)
        n = len(by_method["cframe"])
        assert n == len(by_method["baseline"])
        cf = {m: sum(r["collision_free"] == "true" for r in by_method[m]) for m in by_method}
        pi = {m: sum(r["pours_in"] == "true" for r in by_method[m]) for m in by_method}
        paper = PAPER_TABLE_I[(p, q)]
        expected = (
            f"{100 * cf['cframe'] / n:.0f} vs {100 * cf['baseline'] / n:.0f} "
            f"(paper {paper[0]} vs {paper[1]})"
        )
        assert table_i[CATEGORY_TITLES[p]][col] == expected
        assert counts[CATEGORY_TITLES[p]][col] == f"{cf['cframe']}/{n} vs {cf['baseline']}/{n}"
        assert pours[CATEGORY_TITLES[p]][col] == (
            f"{100 * pi['cframe'] / n:.0f} vs {100 * pi['baseline'] / n:.0f}"
        )
        tilts = {
            m: [
                float(r["max_tilt_outside_deg"])
                for r in by_method[m]
                if r["collision_free"] == "true"
            ]
            for m in by_method
        }
        cell = _table_after(report, "## Table II")[CATEGORY_TITLES[p]][col]
        expected_ii = " vs ".join(
            f"[{min(t):.0f}, {max(t):.0f}]" if t else "–"
            for t in (tilts["cframe"], tilts["baseline"])
        )
        assert cell == expected_ii
    # Kinematic failures: attempts where either method missed the goal.
    by_attempt: dict[tuple[str, str, str], list[dict[str, str]]] = defaultdict(list)
    for r in rows:
        by_attempt[(r["group"], r["instance"], r["attempt"])].append(r)
    failed = sum(any(r["reached_goal"] == "false" for r in g) for g in by_attempt.values())
    assert f"Overall: {failed} of {len(by_attempt)} attempts failed kinematically" in report
    # Head to head from the same rows.
    pairs: dict[tuple[str, str], dict[str, float]] = defaultdict(dict)
    for r in rows:
        if r["counted"] == "true":
            pairs[(r["group"], r["instance"])][r["method"]] = float(r["max_tilt_outside_deg"])
    higher = sum(v["cframe"] > v["baseline"] for v in pairs.values())
    assert f"C-frame tilt higher in **{higher} of {len(pairs)}**" in report
    summary = summarize(read_results(results))
    assert summary.head_to_head is not None and summary.head_to_head.cframe_higher == higher
    # Figures and the config next to the report.
    for name in ("table1_collision_free.png", "table2_tilt.png", "tilt_distribution.png"):
        png = report_path.parent / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert re.search(re.escape(f"]({name})"), report)
    saved = json.loads((report_path.parent / "config.json").read_text(encoding="utf-8"))
    assert config_from_dict(saved) == config


def test_cli_run_and_report(tiny: tuple[ExperimentConfig, Path], tmp_path: Path) -> None:
    config, reference = tiny
    results = tmp_path / "results.csv"
    results.write_bytes(reference.read_bytes())
    meta_path_for(results).write_bytes(meta_path_for(reference).read_bytes())
    assert config.source is not None
    code = main(["run", str(config.source), "--out", str(results), "--workers", "1", "--quiet"])
    assert code == 0
    assert main(["report", str(results), "--out", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "REPORT.md").exists()
    other = write_config(tmp_path, tiny_config_dict(seed=3), "other.json")
    assert main(["run", str(other), "--out", str(results), "--quiet"]) == 2


def test_summary_of_no_rows_is_empty() -> None:
    summary = summarize([])
    assert summary.cells == {} and summary.head_to_head is None and summary.rows == 0


def test_report_refuses_an_empty_results_file(
    tiny: tuple[ExperimentConfig, Path], tmp_path: Path
) -> None:
    _, reference = tiny
    results = tmp_path / "results.csv"
    results.write_text(reference.read_text(encoding="utf-8").splitlines()[0] + "\n")
    with pytest.raises(InvalidInputError, match="no result rows"):
        write_report(results, tmp_path / "rep")
