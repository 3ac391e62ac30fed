"""The worker pool on its own: deadlines kill and replace, the memory ceiling, crashes,
admission, and workers that exit when their server does."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from contextlib import closing

import pytest

from api.support import hold_memory, is_alive
from app.errors import Overloaded, PlanTimeout, ResourceLimitExceeded
from app.pool import WorkerPool


@pytest.fixture
def pool() -> Iterator[WorkerPool]:
    p = WorkerPool(1, 1, timeout_s=3.0, retry_after_s=4, memory_limit_bytes=300 * 2**20)
    yield p
    p.close()


def _wait_for_new_worker(pool: WorkerPool, old: list[int], timeout_s: float = 60.0) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        pids = pool.pids()
        if pids and pids != old:
            return pids
        time.sleep(0.05)
    raise AssertionError("no new worker process")


def test_results_and_errors_come_back(pool: WorkerPool) -> None:
    assert pool.run_blocking(divmod, 17, 5) == (3, 2)
    with pytest.raises(ZeroDivisionError):
        pool.run_blocking(divmod, 1, 0)
    assert pool.status().running == pool.status().queued == 0


def test_a_task_past_its_deadline_is_stopped_and_its_worker_replaced(pool: WorkerPool) -> None:
    old = pool.pids()
    started = time.monotonic()
    with pytest.raises(PlanTimeout, match="longer than 3 s"):
        pool.run_blocking(time.sleep, 60)
    assert time.monotonic() - started < 3.0 + 2.0
    new = _wait_for_new_worker(pool, old)
    assert not is_alive(old[0])  # killed, not left sleeping
    assert pool.replaced == 1
    assert pool.run_blocking(divmod, 7, 2) == (3, 1)  # the replacement works
    assert new == pool.pids()


def test_a_worker_over_the_memory_ceiling_is_killed(pool: WorkerPool) -> None:
    old = pool.pids()
    with pytest.raises(ResourceLimitExceeded, match="memory limit of 300 MiB"):
        pool.run_blocking(hold_memory, 600, 30.0)
    _wait_for_new_worker(pool, old)
    assert not is_alive(old[0])
    assert pool.run_blocking(hold_memory, 20, 0.0) == 20 * 2**20  # under the ceiling: fine


def test_a_crashed_worker_is_replaced(pool: WorkerPool) -> None:
    old = pool.pids()
    with pytest.raises(Overloaded, match="stopped unexpectedly"):
        pool.run_blocking(os._exit, 3)
    _wait_for_new_worker(pool, old)
    assert pool.run_blocking(abs, -2) == 2


def test_admission_is_bounded(pool: WorkerPool) -> None:
    running = pool.submit(time.sleep, 1.0)
    queued = pool.submit(time.sleep, 0.0)
    with pytest.raises(Overloaded, match="busy") as refused:
        pool.submit(abs, 1)
    assert refused.value.retry_after_s == 4
    assert running.result(timeout=30) is None and queued.result(timeout=30) is None
    assert pool.run_blocking(abs, -1) == 1


def test_a_waiting_task_times_out_at_its_deadline_too() -> None:
    with closing(WorkerPool(1, 4, timeout_s=1.0, retry_after_s=1, executor="thread")) as pool:
        blocker = pool.submit(time.sleep, 2.5)
        waiting = pool.submit(abs, -1)
        started = time.monotonic()
        with pytest.raises(PlanTimeout):
            waiting.result(timeout=30)
        assert time.monotonic() - started < 1.0 + 0.5  # not after the blocker finished
        with pytest.raises(PlanTimeout):
            blocker.result(timeout=30)


def test_workers_exit_when_their_server_is_killed(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # A process holding a pool, killed with SIGKILL (no cleanup runs): its workers follow.
    script = textwrap.dedent(
        """
        import sys, time
        from app.pool import WorkerPool
        pool = WorkerPool(2, 0, timeout_s=60.0, retry_after_s=1)
        assert pool.run_blocking(abs, -1) == 1
        print(*pool.pids(), flush=True)
        time.sleep(600)
        """
    )
    owner = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert owner.stdout is not None
        workers = [int(p) for p in owner.stdout.readline().split()]
        assert len(workers) == 2 and all(is_alive(p) for p in workers)
        owner.kill()
        owner.wait()
        deadline = time.monotonic() + 5.0
        while any(is_alive(p) for p in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(is_alive(p) for p in workers)
    finally:
        owner.kill()
        owner.wait()


def test_a_slow_worker_start_up_is_not_on_the_first_task_clock() -> None:
    # A worker whose initializer takes longer than the deadline (a fresh install compiling
    # the planner's kernels): a task submitted at once waits for it and then succeeds.
    with closing(
        WorkerPool(1, 1, timeout_s=1.0, retry_after_s=1, initializer=time.sleep, initargs=(3.0,))
    ) as pool:
        first = pool.submit(divmod, 17, 5)
        assert pool.ready == 0
        assert first.result(timeout=60) == (3, 2)
        assert pool.ready == 1 and pool.replaced == 0  # not killed while it started
        with pytest.raises(PlanTimeout):  # the work itself still has its deadline
            pool.run_blocking(time.sleep, 30)


def test_a_worker_that_cannot_start_fails_its_tasks_at_the_deadline() -> None:
    with closing(
        WorkerPool(1, 1, timeout_s=1.0, retry_after_s=1, initializer=os._exit, initargs=(3,))
    ) as pool:
        with pytest.raises(PlanTimeout):
            pool.submit(abs, -1).result(timeout=60)
        assert pool.ready == 0


def test_background_tasks_wait_for_plans_and_have_their_own_admission() -> None:
    with closing(WorkerPool(1, 1, timeout_s=30.0, retry_after_s=1, executor="thread")) as pool:
        order: list[str] = []
        blocker = pool.submit(time.sleep, 0.5)
        chunks = [pool.submit(order.append, "map", background="client a")]
        with pytest.raises(Overloaded, match="share"):  # one owner: at most `workers` at once
            pool.submit(order.append, "map", background="client a")
        chunks.append(pool.submit(order.append, "other map", background="client b"))
        plan = pool.submit(order.append, "plan")  # admitted although two map chunks wait
        for future in [blocker, plan, *chunks]:
            future.result(timeout=30)
        assert order == ["plan", "map", "other map"]  # the plan did not wait for the maps
        assert pool.submit(abs, -1, background="client a").result(timeout=30) == 1


def test_a_cancelled_waiting_task_gives_its_place_back() -> None:
    with closing(WorkerPool(1, 0, timeout_s=30.0, retry_after_s=1, executor="thread")) as pool:
        blocker = pool.submit(time.sleep, 1.0)
        chunk = pool.submit(abs, -1, background="a")
        assert chunk.cancel()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                later = pool.submit(abs, -2, background="a")
                break
            except Overloaded:
                time.sleep(0.05)
        else:
            raise AssertionError("the cancelled task kept its owner's place")
        assert later.result(timeout=30) == 2 and blocker.result(timeout=30) is None


def test_time_spent_waiting_does_not_shorten_the_work() -> None:
    # The second task waits 1.2 s of its 2 s, then works 1.2 s: it has its own 2 s to work
    # (a worker process is never killed for the time its task spent in the queue).
    with closing(WorkerPool(1, 1, timeout_s=2.0, retry_after_s=1, executor="thread")) as pool:
        first = pool.submit(time.sleep, 1.2)
        second = pool.submit(time.sleep, 1.2)
        assert first.result(timeout=30) is None
        assert second.result(timeout=30) is None
