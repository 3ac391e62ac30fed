"""Shared study fixtures: reference runs of a tiny config and of a many-demonstration one."""

from __future__ import annotations

from pathlib import Path

import pytest

from planner.study import Study
from study.support import many_config_dict, run_study, tiny_config_dict


@pytest.fixture(scope="session")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> tuple[Study, Path]:
    """An uninterrupted reference run with 2 worker processes."""
    return run_study(tmp_path_factory.mktemp("tiny"), tiny_config_dict(), "config.json", 2, 4)


@pytest.fixture(scope="session")
def many(tmp_path_factory: pytest.TempPathFactory) -> tuple[Study, Path]:
    """Two demonstrations × two lip rules, with the local pool."""
    return run_study(tmp_path_factory.mktemp("many"), many_config_dict(), "many.json", 2, 4)
