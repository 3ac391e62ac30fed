"""Fixtures of the API tests: apps on temporary data directories, without the 3D scene."""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

with warnings.catch_warnings():
    # starlette's TestClient warns that it will move to httpx2; the API is the same.
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

from api.support import make_settings
from app.api.main import create_app
from app.settings import Settings


@pytest.fixture(autouse=True)
def _no_env_settings(monkeypatch: pytest.MonkeyPatch) -> None:
    """Keep a developer's MOTION_TRANSFER_* variables out of the tests."""
    for key in list(os.environ):
        if key.startswith("MOTION_TRANSFER_"):
            monkeypatch.delenv(key)


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return make_settings(tmp_path / "data")


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    """A fresh app on an empty data directory (function scope: tests may mutate it)."""
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.fixture(scope="module")
def shared_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """One app per test module for read-mostly tests (saves preparing demonstrations)."""
    with TestClient(create_app(make_settings(tmp_path_factory.mktemp("data")))) as c:
        yield c


@pytest.fixture
def app_factory(tmp_path: Path) -> Iterator[Callable[..., TestClient]]:
    """``app_factory(**settings)`` → a started TestClient; all are closed after the test."""
    clients: list[TestClient] = []

    def make(**overrides: Any) -> TestClient:
        data_dir = overrides.pop("data_dir", tmp_path / "data")
        c = TestClient(create_app(make_settings(data_dir, **overrides)))
        c.__enter__()
        clients.append(c)
        return c

    yield make
    for c in reversed(clients):
        c.__exit__(None, None, None)
