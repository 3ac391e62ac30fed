"""Prepared demonstrations cached by content (:mod:`planner.prepared_cache`)."""

from __future__ import annotations

import pickle
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import assert_arrays_close

import planner.prepared_cache as pc
from planner.demonstration import Demonstration
from planner.transfer import PreparedDemonstration, TransferOptions


@pytest.fixture(autouse=True)
def _empty_memory() -> None:
    pc._memory.clear()


def _same(a: PreparedDemonstration, b: PreparedDemonstration) -> None:
    assert_arrays_close(a.T_world_gripper, b.T_world_gripper, atol=0)
    assert_arrays_close(a.replay.q, b.replay.q, atol=0)
    assert_arrays_close(a.cframes.T_primary_cframe, b.cframes.T_primary_cframe, atol=0)
    assert np.array_equal(a.guiding.rows, b.guiding.rows)
    assert a.recorded.pours_in == b.recorded.pours_in
    assert a.warnings == b.warnings and a.kind == b.kind


def test_a_second_look_reads_the_disk_and_equals_the_preparation(
    demo1: Demonstration, prepared1: PreparedDemonstration, tmp_path: Path
) -> None:
    first = pc.prepare_cached(demo1, directory=tmp_path)
    entries = list(tmp_path.glob("*.pickle"))
    assert len(entries) == 1
    pc._memory.clear()
    # A stand-in entry proves the second look comes from the disk, not a new preparation.
    marked = replace(first, warnings=("from the disk",))
    entries[0].write_bytes(pickle.dumps(marked))
    second = pc.prepare_cached(demo1, directory=tmp_path)
    assert second.warnings == ("from the disk",)
    _same(first, prepared1)
    assert first.demo is demo1 and second.demo is demo1


def test_the_same_content_under_another_name_hits_and_keeps_its_own_name(
    demo1: Demonstration, tmp_path: Path
) -> None:
    pc.prepare_cached(demo1, directory=tmp_path)
    renamed = replace(demo1, name="another folder", source_dir=None)
    assert pc.cache_key(renamed) == pc.cache_key(demo1)
    got = pc.prepare_cached(renamed, directory=tmp_path)
    assert got.demo is renamed
    assert len(list(tmp_path.glob("*.pickle"))) == 1


def test_other_content_options_or_task_miss(demo1: Demonstration) -> None:
    q = np.array(demo1.recording.q_left)
    q[5, 0] += 1e-6
    edited = replace(demo1, recording=replace(demo1.recording, q_left=q))
    keys = {
        pc.cache_key(demo1),
        pc.cache_key(edited),
        pc.cache_key(demo1, TransferOptions(roi_keeps_pour=False)),
        pc.cache_key(demo1, task="pour"),
    }
    assert len(keys) == 4


def test_default_options_spelled_out_name_the_same_preparation(demo1: Demonstration) -> None:
    assert pc.cache_key(demo1, TransferOptions()) == pc.cache_key(demo1)
    assert pc.cache_key(demo1, TransferOptions(), "pour") == pc.cache_key(demo1, None, "pour")
    assert pc.cache_key(demo1, TransferOptions(allow_non_pour=True)) != pc.cache_key(demo1)


def test_the_key_is_hashed_once_for_the_same_objects(
    demo1: Demonstration, monkeypatch: pytest.MonkeyPatch
) -> None:
    # pickle.dumps is the whole process's: only the pickles of this recording's key content
    # (the cache's own hashing) are counted, not another module's or thread's pickling.
    hashed: list[object] = []
    real = pickle.dumps

    def counted(obj: object, *args: Any, **kwargs: Any) -> bytes:
        if isinstance(obj, tuple) and obj and obj[0] is demo1.recording:
            hashed.append(obj)
        return real(obj, *args, **kwargs)

    monkeypatch.setattr(pc, "_last_key", None)  # no key left from an earlier test
    monkeypatch.setattr(pc.pickle, "dumps", counted)
    options = TransferOptions(roi_keeps_pour=False)
    first = pc.cache_key(demo1, options, "pour")
    assert pc.cache_key(demo1, options, "pour") == first and len(hashed) == 1
    # Other objects of the same content are hashed again, and give the same key.
    assert pc.cache_key(demo1, TransferOptions(roi_keeps_pour=False), "pour") == first
    assert pc.cache_key(replace(demo1, name="renamed"), options, "pour") == first
    assert len(hashed) == 3


def test_a_broken_entry_is_a_miss_and_is_replaced(
    demo1: Demonstration, prepared1: PreparedDemonstration, tmp_path: Path
) -> None:
    (tmp_path / f"{pc.cache_key(demo1)}.pickle").write_bytes(b"not a pickle")
    _same(pc.prepare_cached(demo1, directory=tmp_path), prepared1)
    pc._memory.clear()
    _same(pc.prepare_cached(demo1, directory=tmp_path), prepared1)


def test_an_empty_setting_turns_the_disk_cache_off(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MOTION_TRANSFER_CACHE_DIR", "")
    assert pc.cache_dir() is None
    monkeypatch.delenv("MOTION_TRANSFER_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", "/somewhere")
    assert pc.cache_dir() == Path("/somewhere/motion-transfer/prepared")


def test_an_entry_of_another_type_is_a_miss(
    demo1: Demonstration, prepared1: PreparedDemonstration, tmp_path: Path
) -> None:
    (tmp_path / f"{pc.cache_key(demo1)}.pickle").write_bytes(pickle.dumps({"not": "prepared"}))
    _same(pc.prepare_cached(demo1, directory=tmp_path), prepared1)


def test_a_folder_others_may_write_is_never_read(demo1: Demonstration, tmp_path: Path) -> None:
    shared = tmp_path / "shared"
    pc.prepare_cached(demo1, directory=shared, memory=False)
    entry = shared / f"{pc.cache_key(demo1)}.pickle"
    prepared = pickle.loads(entry.read_bytes())
    entry.write_bytes(pickle.dumps(replace(prepared, warnings=("planted",))))
    assert pc.prepare_cached(demo1, directory=shared, memory=False).warnings == ("planted",)
    shared.chmod(0o777)
    assert pc.prepare_cached(demo1, directory=shared, memory=False).warnings != ("planted",)


def test_an_upload_of_the_same_files_is_prepared_once(
    demo1: Demonstration, arm: object, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from app.worker import prepare_upload

    monkeypatch.setenv("MOTION_TRANSFER_CACHE_DIR", str(tmp_path))
    folder = Path(demo1.source_dir)
    texts = [(folder / f).read_text() for f in ("joint_angles.csv", "object_poses.csv")]
    task = folder / "task.json"
    args = (*texts, task.read_text() if task.exists() else None)
    _, first = prepare_upload(*args, "first", arm)  # type: ignore[arg-type]
    assert len(list(tmp_path.glob("*.pickle"))) == 1 and not pc._memory
    entry = next(tmp_path.glob("*.pickle"))
    entry.write_bytes(pickle.dumps(replace(first, warnings=("from the disk",))))
    demo, second = prepare_upload(*args, "second", arm)  # type: ignore[arg-type]
    assert second.warnings == ("from the disk",) and second.demo is demo
    assert demo.name == "second"
    entry.write_bytes(b"torn")  # a broken entry: prepared again, the upload still answered
    _, third = prepare_upload(*args, "third", arm)  # type: ignore[arg-type]
    _same(third, first)


def test_no_home_means_no_disk_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_home() -> Path:
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.delenv("MOTION_TRANSFER_CACHE_DIR")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setattr(Path, "home", no_home)
    assert pc.cache_dir() is None


def test_a_derived_value_is_computed_once_per_content_and_read_as_its_kind(
    demo1: Demonstration, tmp_path: Path
) -> None:
    calls: list[int] = []

    def grade() -> str:
        calls.append(1)
        return f"grade {len(calls)}"

    def look(name: str = "quality", task: str | None = None) -> str:
        return pc.derived_cached(name, str, grade, demo1, task=task, directory=tmp_path)

    assert look() == "grade 1"
    assert look() == "grade 1"  # from the disk: not computed again
    assert look("other") == "grade 2"  # another name, another entry
    assert look(task="scoop") == "grade 3"  # another task, another key
    # An entry of another type under the name is a miss, then replaced.
    assert pc.derived_cached("quality", int, lambda: 7, demo1, directory=tmp_path) == 7
    assert pc.derived_cached("quality", int, lambda: 8, demo1, directory=tmp_path) == 7
    # No disk cache: always computed.
    assert pc.derived_cached("quality", str, grade, demo1, directory=None) == "grade 4"


def test_a_value_of_content_is_computed_once_per_content_name_and_kind(tmp_path: Path) -> None:
    calls: list[int] = []

    def compute() -> str:
        calls.append(1)
        return f"value {len(calls)}"

    def look(name: str = "timing", content: object = (np.arange(3.0), 0.3)) -> str:
        return pc.value_cached(name, str, compute, content, directory=tmp_path)

    assert look() == "value 1"
    assert look(content=(np.arange(3.0), 0.3)) == "value 1"  # equal content, from the disk
    assert look(content=(np.arange(3.0), 0.4)) == "value 2"
    assert look("other") == "value 3"
    assert pc.value_cached("timing", int, lambda: 7, (np.arange(3.0), 0.3), directory=tmp_path) == 7
    assert pc.value_cached("timing", str, compute, (1,), directory=None) == "value 4"
