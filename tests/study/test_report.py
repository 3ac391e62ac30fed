"""planner.study.report and summary: every number is a count of the rows; the CLI."""

from __future__ import annotations

import gzip
import json
import re
import shutil
from collections import defaultdict
from pathlib import Path

import pytest

from app.cli import main
from planner.errors import InvalidInputError
from planner.study import (
    CATEGORIES,
    CATEGORY_TITLES,
    Study,
    meta_path_for,
    parse_config,
    read_results,
)
from planner.study.report import write_report
from planner.study.summary import PAPER_TABLE_I, rank_demonstrations, summarize
from study.support import REPO, csv_rows, tiny_config_dict, write_config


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
    tiny: tuple[Study, Path], tmp_path: Path
) -> None:
    study, results = tiny
    config = study.config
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
    names = ("table1_collision_free.png", "table2_tilt.png", "tilt_distribution.png")
    for name in (*names, "demonstrations.png"):
        png = report_path.parent / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert re.search(re.escape(f"]({name})"), report)
    saved = json.loads((report_path.parent / "config.json").read_text(encoding="utf-8"))
    assert parse_config(saved) == config


def _usable(r: dict[str, str]) -> bool:
    keys = ("reached_goal", "collision_free", "table_collision_free", "pours_in")
    return all(r[k] == "true" for k in keys)


def test_demonstrations_are_ranked_by_usable_plans(
    many: tuple[Study, Path], tmp_path: Path
) -> None:
    _, results = many
    rows = [r for r in csv_rows(results) if r["method"] == "cframe"]
    tally: dict[tuple[str, str], list[dict[str, str]]] = defaultdict(list)
    for r in rows:
        tally[(r["demonstration"], r["variant"])].append(r)
    usable = {k: 100 * sum(map(_usable, v)) / len(v) for k, v in tally.items()}
    reach = {
        k: 100 * sum(r["reached_goal"] == "true" for r in v) / len(v) for k, v in tally.items()
    }
    ranking = rank_demonstrations(read_results(results))
    assert [s.usable_pct for s in ranking] == sorted(usable.values(), reverse=True)
    for s in ranking:
        assert s.usable_pct == pytest.approx(usable[(s.demonstration, s.variant)])
        assert s.reach_pct == pytest.approx(reach[(s.demonstration, s.variant)])
    report = write_report(results, tmp_path / "rep").read_text(encoding="utf-8")
    table = _table_after(report, "## Demonstrations, best first")
    body = [cells for first, cells in table.items() if first.isdigit()]
    assert [(c[0].strip("`"), c[1].strip("`")) for c in body] == [
        (s.demonstration, s.variant) for s in ranking
    ]
    assert [c[4] for c in body] == [f"{s.usable_pct:.0f}" for s in ranking]
    # Each variant gets the cross-demonstration tables and its own figures.
    for variant in ("paper", "demonstration"):
        assert (
            f"## Table I — % collision-free plans (counted instances) — variant `{variant}`"
            in report
        )
        assert (tmp_path / "rep" / f"table1_collision_free_{variant}.png").exists()
    assert "2 demonstrations pooled" in report
    variants = _table_after(report, "## Variants and methods")
    assert set(variants) >= {"`paper`", "`demonstration`"}


def test_shipped_legacy_results_still_report(tmp_path: Path) -> None:
    study = REPO / "assets" / "studies" / "demo2"
    results = tmp_path / "results.csv"
    with gzip.open(study / "results.csv.gz", "rb") as f, results.open("wb") as out:
        shutil.copyfileobj(f, out)
    shutil.copy(study / "results.meta.json", meta_path_for(results))
    report = write_report(results, tmp_path / "rep").read_text(encoding="utf-8")
    table = _table_after(report, "## Demonstrations, best first")
    assert [c[0] for k, c in table.items() if k.isdigit()] == ["`demo2_cracker_box_plate`"]
    # The paper's tables are unchanged by the new sections.
    shipped = (study / "REPORT.md").read_text(encoding="utf-8")
    assert _table_after(report, "## Table I") == _table_after(shipped, "## Table I")
    assert _table_after(report, "## Table II") == _table_after(shipped, "## Table II")


def test_cli_run_report_and_schema(
    tiny: tuple[Study, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    study, reference = tiny
    results = tmp_path / "results.csv"
    results.write_bytes(reference.read_bytes())
    meta_path_for(results).write_bytes(meta_path_for(reference).read_bytes())
    assert study.source is not None
    run = ["experiment", "run", str(study.source), "--out", str(results), "--quiet"]
    assert main([*run, "--workers", "1"]) == 0
    assert "0 instances" in capsys.readouterr().out  # complete already: nothing to do
    assert main(["experiment", "report", str(results), "--out", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "REPORT.md").exists()
    capsys.readouterr()
    assert main(["experiment", "schema"]) == 0
    assert json.loads(capsys.readouterr().out)["title"] == "motion-transfer experiment config"
    other = write_config(tmp_path, tiny_config_dict(seed=3), "other.json")
    assert main(["experiment", "run", str(other), "--out", str(results), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("motion-transfer: error:") and err.count("\n") == 1
    bad = write_config(tmp_path, tiny_config_dict(seed="0"), "bad.json")
    assert main(["experiment", "run", str(bad), "--out", str(tmp_path / "x.csv")]) == 2
    assert "key 'seed'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main([*run, "--backend", "dask"])
    assert info.value.code == 2


def test_summary_of_no_rows_is_empty() -> None:
    summary = summarize([])
    assert summary.cells == {} and summary.head_to_head is None and summary.rows == 0
    assert rank_demonstrations([]) == []


def test_report_refuses_an_empty_results_file(tiny: tuple[Study, Path], tmp_path: Path) -> None:
    _, reference = tiny
    results = tmp_path / "results.csv"
    results.write_text(reference.read_text(encoding="utf-8").splitlines()[0] + "\n")
    with pytest.raises(InvalidInputError, match="no result rows"):
        write_report(results, tmp_path / "rep")
