"""planner.study.config: the file format, its errors, the resolved study and its hash."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from planner.demonstration import read_demonstration
from planner.study import (
    ExperimentConfigError,
    Variant,
    config_hash,
    config_json_schema,
    config_to_dict,
    load_study,
    parse_config,
    study_from_dict,
)
from planner.tasks import TaskKind
from study.support import (
    DEMO1,
    PAPER_CONFIG,
    REPO,
    copy_demo,
    many_config_dict,
    tiny_config_dict,
    write_config,
)

EXPERIMENTS = REPO / "assets" / "experiments"


@pytest.mark.parametrize(
    ("config_name", "study"),
    [
        ("paper", "paper"),
        ("paper_demo2", "demo2"),
        ("paper_reroute", "paper_reroute"),
        ("sideways", "sideways"),
        ("all_demos", "all_demos"),
        ("scoop", "scoop"),
    ],
)
def test_shipped_results_belong_to_their_config(config_name: str, study: str) -> None:
    """The shipped study results were made with the shipped config and demonstration (a
    change to either would make the report describe results it did not produce)."""
    loaded = load_study(EXPERIMENTS / f"{config_name}.json")
    meta = json.loads((REPO / "assets" / "studies" / study / "results.meta.json").read_text())
    assert meta["config_hash"] == config_hash(loaded)


def test_paper_config_follows_the_protocol() -> None:
    study = load_study(PAPER_CONFIG)
    config = study.config
    assert len(config.groups) == 16
    assert config.instances_per_group == 200 and study.instance_count == 3200
    assert config.n_values == (0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 4.0, 5.0, 7.0, 8.0)
    assert config.instances_per_n == 20
    assert config.methods == ("cframe", "baseline")
    assert config.seed == 0 and config.tilt_threshold_deg == 40.0
    assert [d.name for d in study.demonstrations] == ["demo1_soup_can_bowl"]
    # REFERENCE §2 thresholds.
    assert (config.passive.thin_below_m, config.passive.short_below_m) == (0.08, 0.055)
    assert (config.primary.thin_below_m, config.primary.short_below_m) == (0.0325, 0.10)
    # A config without the newer factors is the paper's planner: one variant.
    assert config.variants == (Variant("paper", False, False),)


@pytest.mark.parametrize(
    ("change", "key"),
    [
        (lambda d: d.update(sede=1), "sede"),
        (lambda d: d.pop("seed"), "seed"),
        (lambda d: d.update(seed=-1), "seed"),
        (lambda d: d.update(seed=1.5), "seed"),
        (lambda d: d.update(methods=["cframe", "magic"]), "methods"),
        (lambda d: d.update(methods=[]), "methods"),
        (lambda d: d["passive"]["ab_m"].update(thin=[0.05, 0.09]), "passive.ab_m.thin"),
        (lambda d: d["primary"]["h_m"].update(tall=[0.09, 0.16]), "primary.h_m.tall"),
        (lambda d: d["primary"]["ab_m"].update(fat=[0.05, 0.04]), "primary.ab_m.fat"),
        (lambda d: d["primary"]["ab_m"].update(fat=[0.05, 0.06, 0.07]), "primary.ab_m.fat"),
        (lambda d: d["primary"]["ab_m"].update(size=[0.05, 0.06]), "primary.ab_m.size"),
        (lambda d: d["table"].update(x_m=[0.7, 1.6]), "table"),
        (lambda d: d["table"].update(yaw_deg=[0, "a"]), "table.yaw_deg[1]"),
        (lambda d: d.update(n_values=[2.0, 2.0]), "n_values"),
        (lambda d: d.update(n_values=[0.1]), "n_values[0]"),
        (lambda d: d.update(n_pairing="mixed"), "n_pairing"),
        (lambda d: d.update(instances_per_n=0), "instances_per_n"),
        (lambda d: d.update(tilt_threshold_deg="40"), "tilt_threshold_deg"),
        (lambda d: d.update(tilt_threshold_deg=True), "tilt_threshold_deg"),
        (lambda d: d.update(demonstration="no/such/folder"), "demonstration"),
        (lambda d: d.pop("demonstration"), "demonstration"),
        (lambda d: d.update(demonstrations=["x"]), "demonstrations"),
        (lambda d: d.update(demonstration=None, demonstrations=["nope/*"]), "demonstrations[0]"),
        (lambda d: d.update(primary_categories=["fat_tal"]), "primary_categories"),
        (lambda d: d.update(reroute_first_approach="yes"), "reroute_first_approach"),
        (lambda d: d.update(reroute_first_approach=[True, True]), "reroute_first_approach"),
        (lambda d: d.update(lip_rules=["paper", "nearest"]), "lip_rules"),
        (lambda d: d.update(candidate_search=1), "candidate_search"),
    ],
)
def test_bad_config_names_the_key(tmp_path: Path, change: Any, key: str) -> None:
    data = copy.deepcopy(tiny_config_dict())
    change(data)
    path = write_config(tmp_path, data)
    with pytest.raises(ExperimentConfigError) as info:
        load_study(path)
    assert info.value.key == key
    message = str(info.value)
    assert str(path) in message and repr(key) in message
    assert "\n" not in message  # one line on the command line


def test_unknown_key_lists_the_allowed_ones() -> None:
    data = tiny_config_dict()
    data["table"]["z_m"] = [0, 1]
    with pytest.raises(ExperimentConfigError, match="allowed here: x_m, y_m, yaw_deg"):
        parse_config(data)


def test_config_file_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    with pytest.raises(ExperimentConfigError, match="invalid JSON"):
        load_study(bad)
    with pytest.raises(ExperimentConfigError, match="cannot read"):
        load_study(tmp_path / "missing.json")
    bad.write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(ExperimentConfigError, match="must be a JSON object"):
        load_study(bad)


def test_shipped_configs_load_and_round_trip() -> None:
    for path in sorted(EXPERIMENTS.glob("*.json")):
        if path.name == "schema.json":
            continue
        study = load_study(path)
        again = study_from_dict(config_to_dict(study.config), base_dir=path.parent)
        assert again == study and config_hash(again) == config_hash(study), path.name


def test_all_demos_config_covers_every_shipped_pour_and_both_lip_rules() -> None:
    study = load_study(EXPERIMENTS / "all_demos.json")
    folders = sorted(p for p in (REPO / "assets" / "demonstrations").iterdir() if p.is_dir())
    # A pouring study: every shipped demonstration but those declared scoops.
    shipped = [p.name for p in folders if read_demonstration(p).task.kind is not TaskKind.SCOOP]
    assert len(shipped) < len(folders)
    assert [d.name for d in study.demonstrations] == shipped
    assert [v.label for v in study.variants] == ["paper", "demonstration"]
    assert study.config.methods == ("cframe", "baseline")
    paper = load_study(PAPER_CONFIG)
    # The paper's protocol otherwise, a fifth of its instances: the same draws.
    assert study.config.seed == paper.config.seed
    assert study.config.primary == paper.config.primary
    assert study.config.instances_per_n * 5 == paper.config.instances_per_n
    assert study.instance_count * 5 == paper.instance_count * len(shipped) * 2
    assert config_hash(study) != config_hash(paper)


def test_variants_are_the_product_of_the_factors() -> None:
    config = parse_config(
        tiny_config_dict(
            lip_rules=["paper", "demonstration"],
            reroute_first_approach=[False, True],
            candidate_search=True,
        )
    )
    labels = [v.label for v in config.variants]
    assert labels == [
        "paper+search",
        "paper+reroute+search",
        "demonstration+search",
        "demonstration+reroute+search",
    ]
    assert [Variant.from_label(label) for label in labels] == list(config.variants)
    # Single factor values stay booleans in the file layout (the layout of older configs).
    data = config_to_dict(config)
    assert data["candidate_search"] is True and data["reroute_first_approach"] == [False, True]


def test_globs_and_duplicate_names(tmp_path: Path) -> None:
    copy_demo(tmp_path / "a" / "rec1")
    copy_demo(tmp_path / "a" / "rec2")
    (tmp_path / "a" / "notes").mkdir()  # a folder without a recording is no demonstration
    data = tiny_config_dict(demonstrations=["a/*", "a/rec1"])
    del data["demonstration"]
    study = load_study(write_config(tmp_path, data))
    assert [d.name for d in study.demonstrations] == ["rec1", "rec2"]  # sorted, once each
    copy_demo(tmp_path / "b" / "rec1")
    data["demonstrations"] = ["a/*", "b/rec1"]
    with pytest.raises(ExperimentConfigError, match="two folders are named 'rec1'"):
        load_study(write_config(tmp_path, data))


def test_demonstration_resolves_against_config_folder_first(tmp_path: Path) -> None:
    demo = copy_demo(tmp_path / "demos" / "mine")
    study = load_study(write_config(tmp_path, tiny_config_dict(demonstration="demos/mine")))
    assert study.demonstrations[0].folder == demo.resolve()
    # Same content elsewhere: same hash, so results stay resumable after a move.
    assert config_hash(study) == config_hash(study_from_dict(tiny_config_dict()))


def test_hash_follows_what_decides_results() -> None:
    base = study_from_dict(tiny_config_dict())
    assert config_hash(base) == config_hash(study_from_dict(tiny_config_dict(name="other")))
    assert config_hash(base) != config_hash(study_from_dict(tiny_config_dict(seed=1)))
    # Re-routing is off unless asked for, and decides the results.
    off = study_from_dict(tiny_config_dict(reroute_first_approach=False))
    on = study_from_dict(tiny_config_dict(reroute_first_approach=True))
    assert config_hash(off) == config_hash(base) != config_hash(on)
    # The factors at the paper's values are the config as it was written before them.
    paper = study_from_dict(tiny_config_dict(lip_rules=["paper"], candidate_search=False))
    assert config_hash(paper) == config_hash(base)
    assert config_hash(base) != config_hash(
        study_from_dict(tiny_config_dict(lip_rules=["demonstration"]))
    )
    assert config_hash(base) != config_hash(
        study_from_dict(tiny_config_dict(candidate_search=True))
    )
    # An editor's $schema hint is no part of the study.
    assert config_hash(base) == config_hash(
        study_from_dict(tiny_config_dict(**{"$schema": "schema.json"}))
    )
    many = study_from_dict(many_config_dict())
    assert config_hash(many) != config_hash(
        study_from_dict(many_config_dict(demonstrations=[str(DEMO1)]))
    )


def test_hash_ignores_the_demonstration_description(tmp_path: Path) -> None:
    demo = copy_demo(tmp_path / "demo")
    study = load_study(write_config(tmp_path, tiny_config_dict(demonstration="demo")))
    before = config_hash(study)
    task = json.loads((demo / "task.json").read_text(encoding="utf-8"))
    task["description"] = "renamed"
    (demo / "task.json").write_text(json.dumps(task, indent=4), encoding="utf-8")
    assert config_hash(load_study(study.source or "")) == before  # free text does not count
    task["primary"]["h"] = task["primary"]["h"] + 0.01
    (demo / "task.json").write_text(json.dumps(task), encoding="utf-8")
    assert config_hash(load_study(study.source or "")) != before  # geometry does


def test_committed_schema_is_the_models_schema() -> None:
    committed = json.loads((EXPERIMENTS / "schema.json").read_text(encoding="utf-8"))
    assert committed == config_json_schema(), (
        "regenerate with: motion-transfer experiment schema --out assets/experiments/schema.json"
    )
    assert committed["additionalProperties"] is False
    assert {"demonstrations", "lip_rules", "candidate_search"} <= set(committed["properties"])


def test_schema_accepts_the_shipped_configs_and_rejects_a_typo() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    schema = config_json_schema()
    for path in sorted(EXPERIMENTS.glob("*.json")):
        if path.name != "schema.json":
            jsonschema.validate(json.loads(path.read_text(encoding="utf-8")), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(tiny_config_dict(sede=1), schema)


def test_study_errors_cross_process_boundaries_intact() -> None:
    import pickle

    from planner.study import BackendError, ResultsConfigMismatchError

    for error in (
        ExperimentConfigError("c.json", "seed", "must be ≥ 0"),
        ResultsConfigMismatchError("r.csv", ["seed", "lip_rules"]),
        BackendError("ray", "Ray is not installed"),
    ):
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is type(error) and str(back) == str(error)
        assert back.__dict__ == error.__dict__
