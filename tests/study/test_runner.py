"""planner.study.runner: the protocol, resume, Ctrl-C, and the same rows on every backend."""

from __future__ import annotations

import csv
import socket
import time
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import planner.study.results as results_module
from planner.study import (
    COLUMNS,
    BackendError,
    ResultsConfigMismatchError,
    ResultsFileError,
    Study,
    config_hash,
    meta_path_for,
    read_meta,
    read_results,
    run_experiment,
    sample_instance,
    study_from_dict,
)
from study.support import comparable, csv_rows, many_config_dict


def test_rows_have_the_columns_and_the_protocol(tiny: tuple[Study, Path]) -> None:
    study, results = tiny
    config = study.config
    with results.open(encoding="utf-8") as f:
        assert next(csv.reader(f)) == list(COLUMNS)
    rows = csv_rows(results)
    attempts: dict[tuple[str, str], dict[int, list[dict[str, str]]]] = defaultdict(dict)
    for r in rows:
        attempts[(r["group"], r["instance"])].setdefault(int(r["attempt"]), []).append(r)
    assert len(attempts) == study.instance_count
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
    assert {(r["demonstration"], r["variant"]) for r in rows} == {("demo1_soup_can_bowl", "paper")}
    # The sampled parameters are the ones sample_instance gives.
    r = rows[0]
    s = sample_instance(config, int(r["group"]), int(r["instance"]), int(r["attempt"]))
    assert float(r["primary_a_m"]) == s.primary.a and float(r["passive_yaw_rad"]) == s.yaw_rad
    meta = read_meta(results)
    assert meta is not None and meta["config_hash"] == config_hash(study)
    assert meta["sessions"][-1]["state"] == "finished"
    assert meta["sessions"][-1]["plans"] == len(rows)
    assert meta["sessions"][-1]["backend"] == "local" and meta["sessions"][-1]["workers"] == 2


def test_many_demonstrations_and_variants_each_run_the_protocol(
    many: tuple[Study, Path],
) -> None:
    study, results = many
    rows = read_results(results)
    keys = {r.key for r in rows}
    assert keys == set(study.instance_keys())
    assert {k.demonstration for k in keys} == {"demo1_soup_can_bowl", "demo2_cracker_box_plate"}
    assert {k.variant for k in keys} == {"paper", "demonstration"}
    for key in keys:
        mine = [r for r in rows if r.key == key]
        # Attempt k of every demonstration and variant is the same draw.
        for r in mine:
            s = sample_instance(study.config, r.group, r.instance, r.attempt)
            assert (r.primary_a_m, r.passive_x_m) == (s.primary.a, s.x_m)
        assert sum(r.counted for r in mine) in (0, len(study.config.methods))
    meta = read_meta(results)
    assert meta is not None
    assert [d["name"] for d in meta["demonstrations"]] == [d.name for d in study.demonstrations]
    assert meta["variants"] == ["paper", "demonstration"]


def test_each_demonstration_is_read_once_and_prepared_once_per_variant(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import planner.study.runner as runner_module
    import planner.study.worker as worker_module

    calls: dict[str, list[str]] = {"read": [], "prepare": []}
    read, prepare = runner_module.read_demonstration, worker_module.prepare_demonstration

    def counting_read(folder: Any, *args: Any) -> Any:
        calls["read"].append(Path(folder).name)
        return read(folder, *args)

    def counting_prepare(demo: Any, options: Any, arm: Any, task: Any = None) -> Any:
        calls["prepare"].append(f"{demo.name}/{options.lip_rule.value}")
        assert task is None  # a pour study recognises its task as it always did
        return prepare(demo, options, arm, task=task)

    monkeypatch.setattr(runner_module, "read_demonstration", counting_read)
    monkeypatch.setattr(worker_module, "prepare_demonstration", counting_prepare)
    study = study_from_dict(many_config_dict(instances_per_n=2, max_attempts=1))
    summary = run_experiment(study, tmp_path / "r.csv", workers=1, progress=False)
    assert summary.written == 8  # 2 demonstrations × 2 lip rules × 2 instances
    assert sorted(calls["read"]) == ["demo1_soup_can_bowl", "demo2_cracker_box_plate"]
    assert len(calls["prepare"]) == len(set(calls["prepare"])) == 4


def test_resume_after_stop_and_torn_tail_matches_uninterrupted_run(
    tiny: tuple[Study, Path], tmp_path: Path
) -> None:
    study, reference = tiny
    results = tmp_path / "results.csv"
    first = run_experiment(study, results, workers=1, progress=False, stop_after=2)
    assert first.written == 2 and not first.complete
    # Simulate a kill during a write: the last instance loses its last row and a partial
    # line is left behind.
    lines = results.read_text(encoding="utf-8").splitlines(keepends=True)
    results.write_text("".join(lines[:-1]) + lines[-1][:25], encoding="utf-8")
    second = run_experiment(study, results, workers=1, progress=False)
    assert second.dropped_rows > 0
    assert second.already_done == 1 and second.written == 3 and second.complete
    assert comparable(csv_rows(results)) == comparable(csv_rows(reference))
    keys = [(r.key, r.attempt, r.method) for r in read_results(results)]
    assert len(keys) == len(set(keys))  # no duplicates
    # Resuming a complete file does nothing.
    again = run_experiment(study, results, workers=1, progress=False)
    assert again.written == 0 and again.complete
    assert len(read_results(results)) == len(keys)


def _run_interrupted(
    study: Study, results: Path, monkeypatch: pytest.MonkeyPatch, backend: str = "local"
) -> None:
    """``study`` run into ``results`` with 2 workers on ``backend``, interrupted (Ctrl-C)
    when its second instance is to be written; the store writes as ever afterwards."""
    original = results_module.ResultsStore.append
    calls = {"n": 0}

    def append_then_interrupt(self: Any, rows: Any) -> None:
        if calls["n"] == 1:
            raise KeyboardInterrupt
        calls["n"] += 1
        original(self, rows)

    monkeypatch.setattr(results_module.ResultsStore, "append", append_then_interrupt)
    summary = run_experiment(study, results, workers=2, backend=backend, progress=False)
    monkeypatch.setattr(results_module.ResultsStore, "append", original)
    assert summary.interrupted and summary.written == 1


def _resume_matches(study: Study, results: Path, reference: Path) -> None:
    """Resuming the interrupted ``results`` (1 worker, the local pool) finishes it with the
    rows of the uninterrupted ``reference``."""
    summary = run_experiment(study, results, workers=1, progress=False)
    assert summary.complete and summary.already_done == 1
    assert comparable(csv_rows(results)) == comparable(csv_rows(reference))


def test_keyboard_interrupt_keeps_whole_instances(
    tiny: tuple[Study, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    study, reference = tiny
    results = tmp_path / "results.csv"
    _run_interrupted(study, results, monkeypatch)
    err = capsys.readouterr().err
    assert "Interrupted" in err and "Resume with" in err and str(results) in err
    meta = read_meta(results)
    assert meta is not None and meta["sessions"][-1]["state"] == "interrupted"
    _resume_matches(study, results, reference)


def test_resuming_with_another_config_is_refused(tiny: tuple[Study, Path], tmp_path: Path) -> None:
    study, reference = tiny
    results = tmp_path / "results.csv"
    results.write_bytes(reference.read_bytes())
    meta_path_for(results).write_bytes(meta_path_for(reference).read_bytes())
    other = study.with_changes(seed=7)
    with pytest.raises(ResultsConfigMismatchError) as info:
        run_experiment(other, results, workers=1, progress=False)
    message = str(info.value)
    assert str(results) in message and "different experiment config" in message
    assert "seed" in info.value.differing_keys and "--no-resume" in message
    assert results.read_bytes() == reference.read_bytes()  # untouched
    lips = study.with_changes(lip_rules=["paper", "demonstration"])
    with pytest.raises(ResultsConfigMismatchError) as info:
        run_experiment(lips, results, workers=1, progress=False)
    assert "lip_rules" in info.value.differing_keys
    # Without metadata the config cannot be verified either.
    meta_path_for(results).unlink()
    with pytest.raises(ResultsFileError, match="no metadata"):
        run_experiment(study, results, workers=1, progress=False)
    # --no-resume starts fresh.
    fresh = run_experiment(other, results, workers=1, progress=False, resume=False, stop_after=1)
    assert fresh.already_done == 0 and len({r.key for r in read_results(results)}) == 1


def test_damaged_results_are_refused(tiny: tuple[Study, Path], tmp_path: Path) -> None:
    study, reference = tiny
    results = tmp_path / "results.csv"
    lines = reference.read_text(encoding="utf-8").splitlines(keepends=True)
    results.write_text(lines[0] + lines[1] + "".join(lines[1:]), encoding="utf-8")
    meta_path_for(results).write_bytes(meta_path_for(reference).read_bytes())
    with pytest.raises(ResultsFileError, match="line 3: duplicate row"):
        run_experiment(study, results, workers=1, progress=False)


def test_bad_backend_arguments(tiny: tuple[Study, Path], tmp_path: Path) -> None:
    study, _ = tiny
    with pytest.raises(BackendError, match="choose one of: local, ray"):
        run_experiment(study, tmp_path / "r.csv", backend="dask", progress=False)
    with pytest.raises(BackendError, match="--address is for the ray backend"):
        run_experiment(study, tmp_path / "r.csv", address="auto", progress=False, stop_after=1)


# ------------------------------------------------------------------------------------ Ray


def test_ray_backend_without_ray_installed_says_how_to_install_it(
    tiny: tuple[Study, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    study, _ = tiny
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(BackendError, match=r"pip install -e '\.\[ray\]'"):
        run_experiment(study, tmp_path / "r.csv", backend="ray", progress=False)
    assert not (tmp_path / "r.csv").exists()  # refused before writing anything


def test_an_unreachable_ray_address_fails_fast_before_writing(
    tiny: tuple[Study, Path], tmp_path: Path
) -> None:
    ray = pytest.importorskip("ray")
    assert not ray.is_initialized()  # runs before the module's local Ray starts
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    study, _ = tiny
    with pytest.raises(BackendError, match=f"cannot reach a Ray cluster at '127.0.0.1:{port}'"):
        run_experiment(
            study, tmp_path / "r.csv", backend="ray", address=f"127.0.0.1:{port}", progress=False
        )
    assert not (tmp_path / "r.csv").exists() and not ray.is_initialized()


@pytest.fixture(scope="module")
def local_ray() -> Iterator[Any]:
    """A local Ray with 2 CPUs on loopback, shared by the Ray tests of this module."""
    ray = pytest.importorskip("ray")
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        logging_level="error",
        _node_ip_address="127.0.0.1",
    )
    try:
        yield ray
    finally:
        ray.shutdown()


def test_ray_gives_the_same_rows_as_the_process_pool(
    local_ray: Any, many: tuple[Study, Path], tmp_path: Path
) -> None:
    study, reference = many
    results = tmp_path / "results.csv"
    summary = run_experiment(study, results, workers=2, backend="ray", progress=False)
    assert summary.complete and summary.backend == "ray" and summary.workers == 2
    assert comparable(csv_rows(results)) == comparable(csv_rows(reference))
    meta = read_meta(results)
    assert meta is not None and meta["sessions"][-1]["backend"] == "ray"
    assert meta["config_hash"] == config_hash(study)
    assert local_ray.is_initialized()  # a session it did not start is left running


def test_ray_interrupt_and_resume_behave_like_the_pool(
    local_ray: Any,
    many: tuple[Study, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    study, reference = many
    results = tmp_path / "results.csv"
    _run_interrupted(study, results, monkeypatch, backend="ray")
    assert "--backend ray" in capsys.readouterr().err
    # The actors are gone: their CPUs come back (ray.kill is asynchronous).
    for _ in range(200):
        if local_ray.available_resources().get("CPU", 0.0) == 2.0:
            break
        time.sleep(0.05)
    assert local_ray.available_resources().get("CPU", 0.0) == 2.0
    # Resume on the other backend: the file does not care which one wrote it.
    _resume_matches(study, results, reference)
