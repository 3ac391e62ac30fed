"""SQLite storage (WAL, durability, migrations), settings from the environment, serve()."""

from __future__ import annotations

import socket
import sqlite3
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.cli.serve import serve
from app.errors import Conflict, NotFound, StorageError
from app.net import port_is_free
from app.settings import DB_FILENAME, Settings, default_data_dir
from app.storage import MIGRATIONS, Storage


def test_storage_is_wal_with_full_sync_and_migrated(tmp_path: Path) -> None:
    storage = Storage(tmp_path / "db" / "x.sqlite3")
    try:
        conn = storage._connect()
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
        assert conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1
        assert storage.schema_version == len(MIGRATIONS)
    finally:
        storage.close()


def test_reopening_keeps_data_and_does_not_migrate_again(tmp_path: Path) -> None:
    path = tmp_path / "x.sqlite3"
    storage = Storage(path)
    row = storage.insert_demonstration("d", "j", "p", None)
    storage.insert_plans(row.id, [("cframe", "{}", "{}", "{}")])
    storage.close()
    again = Storage(path)
    try:
        assert [d.name for d in again.list_demonstrations()] == ["d"]
        assert again.count_plans(row.id) == 1
        with pytest.raises(Conflict, match="has plans"):  # plans hold their demonstration
            again.delete_demonstration(row.id)
        assert again.delete_demonstration(row.id, cascade=True)
        assert again.count_plans() == 0
    finally:
        again.close()


def test_plan_for_a_missing_demonstration_is_refused(tmp_path: Path) -> None:
    storage = Storage(tmp_path / "x.sqlite3")
    try:
        with pytest.raises(Conflict, match="already exists"):
            storage.insert_demonstration("d", "j", "p", None)
            storage.insert_demonstration("d", "j", "p", None)
        with pytest.raises(NotFound, match="demonstration 42"):
            storage.insert_plans(42, [("cframe", "{}", "{}", "{}")])
        assert storage.count_plans() == 0  # the transaction rolled back
    finally:
        storage.close()


def test_newer_schema_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "x.sqlite3"
    conn = sqlite3.connect(path)
    conn.execute(f"PRAGMA user_version = {len(MIGRATIONS) + 1}")
    conn.close()
    with pytest.raises(StorageError, match="newer"):
        Storage(path)


def test_settings_defaults_and_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    s = Settings()
    assert (s.host, s.port, s.viser_port, s.workers) == ("127.0.0.1", 8000, 8080, 2)
    assert s.scene_enabled is True
    assert s.data_dir == tmp_path / "xdg" / "motion-transfer" == default_data_dir()
    assert s.db_path == s.data_dir / DB_FILENAME

    monkeypatch.setenv("MOTION_TRANSFER_PORT", "9123")
    monkeypatch.setenv("MOTION_TRANSFER_DATA_DIR", str(tmp_path / "d"))
    monkeypatch.setenv("MOTION_TRANSFER_SCENE_ENABLED", "false")
    s = Settings()
    assert (s.port, s.data_dir, s.scene_enabled) == (9123, tmp_path / "d", False)


def test_default_data_dir_without_xdg(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("XDG_DATA_HOME", raising=False)
    assert default_data_dir() == Path.home() / ".local" / "share" / "motion-transfer"


@pytest.fixture
def busy_port() -> Iterator[int]:
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen()
    yield int(sock.getsockname()[1])
    sock.close()


def test_busy_api_port_is_a_one_line_error(
    busy_port: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert not port_is_free("127.0.0.1", busy_port)
    assert serve(port=busy_port, viser_port=0, data_dir=tmp_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"port {busy_port}" in err and "already in use" in err


def test_busy_scene_port_is_a_one_line_error(
    busy_port: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert serve(port=0, viser_port=busy_port, data_dir=tmp_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "3D scene port" in err


def test_invalid_setting_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert serve(port=70000, data_dir=tmp_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "port" in err


def test_the_quality_column_is_added_to_a_stored_database(tmp_path: Path) -> None:
    path = tmp_path / "x.sqlite3"
    conn = sqlite3.connect(path)  # a database of schema 2, with a demonstration in it
    conn.executescript(f"{MIGRATIONS[0]}\n{MIGRATIONS[1]}\nPRAGMA user_version = 2;")
    conn.execute(
        "INSERT INTO demonstrations (name, created_at, joint_angles, object_poses) "
        "VALUES ('old', '2026-01-01T00:00:00.000+00:00', 'j', 'p')"
    )
    conn.commit()
    conn.close()
    storage = Storage(path)
    try:
        assert storage.schema_version == len(MIGRATIONS)
        (row,) = storage.list_demonstrations()
        full = storage.get_demonstration(row.id)
        assert row.name == "old" and full is not None and full.joint_angles == "j"
        assert storage.demonstration_quality(row.id) is None  # not probed yet
        storage.set_demonstration_quality(row.id, '{"grade": "good"}')
        assert storage.demonstration_quality(row.id) == '{"grade": "good"}'
        storage.update_demonstration_texts(row.id, "j2", "p", None)
        assert storage.demonstration_quality(row.id) is None  # the grade was of the old texts
    finally:
        storage.close()
