"""A scoop study: its config (task, tools), pour configs untouched, a tiny run on the local
backend writing the scoop check columns, and its report in the words of scooping."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.containers import Container
from planner.errors import InvalidInputError
from planner.study import load_study, study_from_dict
from planner.study.config import config_hash, config_to_dict, hashed_view, parse_config
from planner.study.errors import ExperimentConfigError
from planner.study.report import write_report
from planner.study.results import COLUMNS, SCOOP_COLUMNS, read_results
from planner.study.sampling import held_like, sample_instance
from planner.study.tasks import SCOOP_STUDY
from planner.tools import Tool, ToolShape, spoon_tool
from study.support import (
    REPO,
    SCOOP_CONFIG,
    run_study,
    tiny_config_dict,
    tiny_scoop_config_dict,
)

SCOOP_CHECK_COLUMNS = ("tip_enters", "collision_free", "carried_level", "table_collision_free")


def test_shipped_scoop_config_parses_with_its_tools_as_columns() -> None:
    study = load_study(SCOOP_CONFIG)
    config = study.config
    assert config.task == "scoop" and config.kind.value == "scoop"
    assert [d.name for d in study.demonstrations] == ["demo5_spoon_bowl_scoop"]
    assert config.selected_columns == ("spoon", "ladle", "cup")
    assert len(config.groups) == 12 and config.group_count == 12
    assert [config.categories_of(g) for g, _, _ in config.groups] == [
        (p, q) for _, p, q in config.groups
    ]
    assert config.methods == ("cframe", "baseline")
    assert config.tools is not None and config.tools["cup"].handle_length_m is None
    again = study_from_dict(config_to_dict(config), base_dir=SCOOP_CONFIG.parent)
    assert config_hash(again) == config_hash(study)


def test_pour_configs_keep_their_hash_and_read_without_task_keys() -> None:
    for path in sorted((REPO / "assets" / "experiments").glob("*.json")):
        if path.name in ("schema.json", "scoop.json"):
            continue
        study = load_study(path)
        assert study.config.task == "pour"
        view = hashed_view(study)
        # (test_config checks each committed results file against its config's hash)
        assert "task" not in view and "tools" not in view, path.name
        assert "task" not in config_to_dict(study.config), path.name
    # A pour config that says "task": "pour" is the same study as one that does not.
    plain = study_from_dict(tiny_config_dict())
    said = study_from_dict(tiny_config_dict(task="pour"))
    assert config_hash(plain) == config_hash(said)
    assert plain.config.groups == said.config.groups


@pytest.mark.parametrize(
    ("change", "key"),
    [
        (lambda d: d.pop("tools"), "tools"),
        (lambda d: d.update(primary=tiny_config_dict()["primary"]), "primary"),
        (lambda d: d.update(primary_categories=["fat_tall"]), "primary_categories"),
        (lambda d: d["tools"]["spoon"].pop("handle_length_m"), "tools.spoon.handle_length_m"),
        (
            lambda d: d["tools"]["cup"].update(handle_length_m=[0.1, 0.2]),
            "tools.cup.handle_length_m",
        ),
        (lambda d: d["tools"]["cup"].update(shape="fork"), "tools.cup.shape"),
        (lambda d: d["tools"]["spoon"].update(bowl_h_m=[0.001, 0.01]), "tools.spoon.bowl_h_m"),
        (lambda d: d.update(task="stack"), "task"),
    ],
)
def test_bad_scoop_config_names_the_key(change: Any, key: str) -> None:
    data = tiny_scoop_config_dict()
    change(data)
    with pytest.raises(ExperimentConfigError) as info:
        parse_config(data)
    assert info.value.key == key


def test_a_pour_config_with_tools_is_refused() -> None:
    data = tiny_config_dict(tools=tiny_scoop_config_dict()["tools"])
    with pytest.raises(ExperimentConfigError) as info:
        parse_config(data)
    assert info.value.key == "tools"


def test_scoop_draws_a_tool_of_the_column_within_its_ranges() -> None:
    config = load_study(SCOOP_CONFIG).config
    assert config.tools is not None
    for group, _, column in config.groups:
        s = sample_instance(config, group, 3)
        assert s.primary_category == column and s.tool is not None
        ranges = config.tools[column]
        assert s.tool.shape == ToolShape(ranges.shape)
        for v in (s.tool.bowl.a, s.tool.bowl.b):
            assert ranges.bowl_ab_m.low <= v < ranges.bowl_ab_m.high
        assert ranges.bowl_h_m.low <= s.tool.bowl.h < ranges.bowl_h_m.high
        assert s.primary == s.tool.bowl  # the rows' primary columns hold the tool's bowl
        assert s == sample_instance(config, group, 3)  # a pure function of the seed


def test_held_like_keeps_the_demonstrated_rotation_and_handle_end() -> None:
    demo = spoon_tool(Container(0.022, 0.016, 2, 0.01, wall_m=0.0015), 0.045)
    demo = held_like(demo, demo)
    longer = Tool(ToolShape.SPOON, Container(0.03, 0.03, 2, 0.02), 0.15, 0.012)
    held = held_like(longer, demo)

    def end(t: Tool) -> np.ndarray:
        return (t.T_gripper_tool @ np.array([-t.bowl.a - t.handle_length_m, 0.0, t.bowl.h, 1.0]))[
            :3
        ]

    np.testing.assert_allclose(held.T_gripper_tool[:3, :3], demo.T_gripper_tool[:3, :3], atol=1e-12)
    np.testing.assert_allclose(end(held), end(demo), atol=1e-12)
    # The bowl is the longer handle's difference farther from the fingers.
    reach = np.linalg.norm(held.tip_gripper_m - end(held))
    assert reach == pytest.approx(np.linalg.norm(demo.tip_gripper_m - end(demo)) + 0.105 + 0.016)


@pytest.fixture(scope="module")
def tiny_scoop(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    folder = tmp_path_factory.mktemp("scoop")
    return run_study(folder, tiny_scoop_config_dict(), "scoop.json", 1, 2)


def test_tiny_scoop_study_writes_the_scoop_check_columns(tiny_scoop: tuple[Any, Path]) -> None:
    _, results = tiny_scoop
    with results.open(newline="", encoding="utf-8") as f:
        header = next(csv.reader(f))
    assert tuple(header) == SCOOP_COLUMNS and tuple(header[: len(COLUMNS)]) == COLUMNS
    rows = read_results(results)
    assert {r.task for r in rows} == {"scoop"}
    assert {r.method for r in rows} == {"cframe", "baseline"}
    assert {r.primary_category for r in rows} == {"spoon", "cup"}
    assert {r.tool_shape for r in rows} == {"spoon", "cup"}
    counted = [r for r in rows if r.counted]
    assert counted, "some instance reached the goal with both methods"
    for r in counted:
        # The scoop's checks come from the plan, not the pour's: nothing is poured.
        assert r.pours_in is False
        assert (r.tip_depth_m > 0.0) or not r.tip_enters
        assert SCOOP_STUDY.passed(r) == all(getattr(r, c) for c in SCOOP_CHECK_COLUMNS)
    spoon = [r for r in rows if r.primary_category == "spoon"]
    assert all(r.tool_handle_m > 0.1 for r in spoon)
    assert all(r.tool_handle_m == 0.0 for r in rows if r.primary_category == "cup")


def test_tiny_scoop_report_speaks_of_scooping(tiny_scoop: tuple[Any, Path], tmp_path: Path) -> None:
    _, results = tiny_scoop
    report = write_report(results, tmp_path / "report").read_text(encoding="utf-8")
    assert "scooping" in report and "pour" not in report.lower()
    for check in SCOOP_STUDY.checks:
        assert check.title in report
    assert "passed every check" in report
    for name in ("checks.png", "passed_by_cell.png", "passed_by_n.png", "config.json"):
        assert (tmp_path / "report" / name).is_file(), name
    assert not (tmp_path / "report" / "table1_collision_free.png").exists()


def test_an_empty_results_file_is_no_report(tmp_path: Path) -> None:
    path = tmp_path / "r.csv"
    path.write_text(",".join(SCOOP_COLUMNS) + "\n", encoding="utf-8")
    with pytest.raises(InvalidInputError):
        write_report(path, tmp_path / "out")
