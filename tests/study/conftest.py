"""Shared study fixtures: reference runs of a tiny config and of a many-demonstration one."""

from __future__ import annotations

from pathlib import Path

import pytest

from planner.study import Study, load_study, run_experiment
from study.support import many_config_dict, tiny_config_dict, write_config


@pytest.fixture(scope="session")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> tuple[Study, Path]:
    """An uninterrupted reference run with 2 worker processes."""
    folder = tmp_path_factory.mktemp("tiny")
    study = load_study(write_config(folder, tiny_config_dict()))
    results = folder / "results.csv"
    summary = run_experiment(study, results, workers=2, progress=False)
    assert summary.complete and not summary.interrupted
    assert summary.written == study.instance_count == 4
    return study, results


@pytest.fixture(scope="session")
def many(tmp_path_factory: pytest.TempPathFactory) -> tuple[Study, Path]:
    """Two demonstrations × two lip rules, with the local pool."""
    folder = tmp_path_factory.mktemp("many")
    study = load_study(write_config(folder, many_config_dict(), "many.json"))
    results = folder / "results.csv"
    summary = run_experiment(study, results, workers=2, progress=False)
    assert summary.complete and summary.written == study.instance_count == 4
    return study, results
