"""The bounded worker pool: admission, a deadline per task, a memory ceiling, replacement.

:class:`WorkerPool` runs picklable functions in ``workers`` worker processes (or threads).

* **Admission.** At most ``workers + queue_limit`` tasks are admitted at once (running or
  waiting); :meth:`WorkerPool.submit` raises :class:`~app.errors.Overloaded` at once for one
  more (the API answers 503 with ``Retry-After``).
* **Deadline.** A task not done ``timeout_s`` after it was admitted fails with
  :class:`~app.errors.PlanTimeout`: a waiting task is dropped, a running one's worker process
  is killed (SIGKILL) and replaced, so a runaway computation stops using CPU and memory.
* **Memory ceiling.** A worker process whose resident memory passes ``memory_limit_bytes``
  while it runs a task is killed and replaced; the task fails with
  :class:`~app.errors.ResourceLimitExceeded`.
* **Crashes.** A worker that dies on its own (a segfault in native code) is replaced; its
  task fails with :class:`~app.errors.Overloaded` (retry).
* **Lifecycle.** Workers die with the server: each holds the read end of a pipe whose only
  writer is the server, and exits when it reads end-of-file, which the kernel delivers when
  the server process ends in any way, ``kill -9`` included.

In ``"thread"`` mode (tests that pause the planner) the same admission and deadline hold, but a
thread cannot be killed: a timed-out task's caller gets its error at the deadline, and the
task keeps its slot until the function returns.

Use: ``future = pool.submit(fn, *args)`` (a :class:`concurrent.futures.Future`), or
``await pool.run(fn, *args)`` from an event loop, or ``pool.run_blocking(fn, *args)`` from a
thread. Exceptions raised by ``fn`` arrive as they are (they must pickle, as every planner and
service error does).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import logging
import multiprocessing
import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, Literal

from app.errors import Overloaded, PlanTimeout, ResourceLimitExceeded

__all__ = ["PoolStatus", "WorkerPool"]

log = logging.getLogger(__name__)

# How often the deadline and memory of running tasks are checked [s].
WATCH_INTERVAL_S = 0.05
_PAGE_BYTES = os.sysconf("SC_PAGE_SIZE")


@dataclass(frozen=True)
class PoolStatus:
    """Load of the pool: ``running`` tasks in workers, ``queued`` waiting, ``capacity``."""

    workers: int
    running: int
    queued: int
    capacity: int


@dataclass(eq=False)
class _Task:
    fn: Callable[..., Any]
    args: tuple[Any, ...]
    deadline: float
    future: concurrent.futures.Future[Any] = field(default_factory=concurrent.futures.Future)
    released: bool = False


def _settle(
    future: concurrent.futures.Future[Any], *, result: Any = None, error: Any = None
) -> None:
    """Set a future's outcome unless it already has one (the watcher may have got there)."""
    with contextlib.suppress(concurrent.futures.InvalidStateError):
        if error is not None:
            future.set_exception(error)
        else:
            future.set_result(result)


# ------------------------------------------------------------------------------- processes


def _exit_with_parent(lifeline: Connection) -> None:
    """Block on the lifeline; its only writer is the server, so EOF means the server is gone."""
    with contextlib.suppress(EOFError, OSError):
        while True:
            lifeline.recv()
    os._exit(0)


def _worker_main(
    tasks: Connection,
    lifeline: Connection,
    initializer: Callable[..., Any] | None,
    initargs: tuple[Any, ...],
) -> None:
    """A worker process: run ``(fn, args)`` messages until told to stop or orphaned."""
    threading.Thread(target=_exit_with_parent, args=(lifeline,), daemon=True).start()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the server
    if initializer is not None:
        initializer(*initargs)
    while True:
        try:
            message = tasks.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        fn, args = message
        try:
            outcome: tuple[bool, Any] = (True, fn(*args))
        except BaseException as exc:
            outcome = (False, exc)
        try:
            tasks.send(outcome)
        except Exception as exc:  # an unpicklable result or error is a bug: say which
            tasks.send((False, RuntimeError(f"{fn.__name__} returned what cannot pickle: {exc}")))


class _Process:
    """One worker process with its task pipe and its lifeline."""

    def __init__(
        self,
        ctx: Any,
        initializer: Callable[..., Any] | None,
        initargs: tuple[Any, ...],
    ) -> None:
        self.conn, child_tasks = ctx.Pipe(duplex=True)
        child_lifeline, self._lifeline = ctx.Pipe(duplex=False)
        self.process = ctx.Process(
            target=_worker_main,
            args=(child_tasks, child_lifeline, initializer, initargs),
            name="planner",
            daemon=True,
        )
        self.process.start()
        # The child has its copies; closing ours makes EOF depend on the child alone (tasks)
        # and on this process alone (lifeline).
        child_tasks.close()
        child_lifeline.close()

    @property
    def pid(self) -> int:
        pid = self.process.pid
        assert pid is not None
        return pid

    def rss_bytes(self) -> int:
        """Resident memory of the process [bytes] (0 once it is gone)."""
        try:
            with open(f"/proc/{self.pid}/statm", "rb") as f:
                return int(f.read().split()[1]) * _PAGE_BYTES
        except (OSError, IndexError, ValueError):
            return 0

    def kill(self) -> None:
        with contextlib.suppress(OSError):
            self.process.kill()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Ask the process to finish (after its current task), then kill it if it does not."""
        with contextlib.suppress(OSError, ValueError):
            self.conn.send(None)
        self.process.join(timeout_s)
        if self.process.is_alive():
            self.kill()
            self.process.join(timeout_s)
        for conn in (self.conn, self._lifeline):
            with contextlib.suppress(OSError):
                conn.close()


# ------------------------------------------------------------------------------- pool


class WorkerPool:
    """A bounded pool of ``workers`` worker processes (or threads); see the module docstring.

    Args:
        workers: Worker count.
        queue_limit: Tasks allowed to wait for a free worker.
        timeout_s: Longest a task may take from admission to its result [s].
        retry_after_s: Sent with :class:`Overloaded` errors [s].
        executor: ``"process"`` or ``"thread"``.
        memory_limit_bytes: Resident-memory ceiling of a worker process while it runs a task
            [bytes]; ``None``: none. Not enforced for threads.
        initializer: Called with ``initargs`` in every new worker process before its first
            task (replacements included).
        initargs: Its arguments (picklable).
    """

    def __init__(
        self,
        workers: int,
        queue_limit: int,
        timeout_s: float,
        retry_after_s: int,
        *,
        executor: Literal["process", "thread"] = "process",
        memory_limit_bytes: int | None = None,
        initializer: Callable[..., Any] | None = None,
        initargs: tuple[Any, ...] = (),
    ) -> None:
        self.workers = workers
        self.capacity = workers + queue_limit
        self.timeout_s = timeout_s
        self.retry_after_s = retry_after_s
        self.executor = executor
        self.memory_limit_bytes = memory_limit_bytes
        self._initializer = initializer
        self._initargs = initargs
        self._ctx = multiprocessing.get_context("spawn")  # the server has threads: no fork
        self._lock = threading.Lock()
        self._admitted = 0
        self._closed = False
        self._queue: queue.SimpleQueue[_Task | None] = queue.SimpleQueue()
        # slot index → (task, process or None for threads) while a task runs there
        self._running: dict[int, tuple[_Task, _Process | None]] = {}
        self._waiting: set[_Task] = set()
        self._processes: dict[int, _Process] = {}
        self.replaced = 0  # worker processes killed or lost and started again
        if executor == "process":
            # Start every worker now (they load the planner in parallel, ~2 s).
            for slot in range(workers):
                self._processes[slot] = self._new_process()
        self._slots = [
            threading.Thread(
                target=self._serve, args=(slot,), name=f"pool-slot-{slot}", daemon=True
            )
            for slot in range(workers)
        ]
        self._watcher = threading.Thread(target=self._watch, name="pool-watch", daemon=True)
        for thread in [*self._slots, self._watcher]:
            thread.start()

    # ------------------------------------------------------------------ use

    def submit(self, fn: Callable[..., Any], *args: Any) -> concurrent.futures.Future[Any]:
        """Admit ``fn(*args)``; its future fails with :class:`PlanTimeout` at the deadline.

        Raises:
            Overloaded: The pool and its queue are full, or the pool is closed.
        """
        with self._lock:
            self._refuse_if_full()
            self._admitted += 1
            task = _Task(fn, args, time.monotonic() + self.timeout_s)
            self._waiting.add(task)
        self._queue.put(task)
        return task.future

    def check_room(self) -> None:
        """Raise what :meth:`submit` would raise now if it could not admit a task.

        Raises:
            Overloaded: The pool and its queue are full, or the pool is closed.
        """
        with self._lock:
            self._refuse_if_full()

    def _refuse_if_full(self) -> None:  # with self._lock held
        if self._closed:
            raise Overloaded("the server is shutting down", self.retry_after_s)
        if self._admitted >= self.capacity:
            raise Overloaded(
                f"all {self.workers} planning workers are busy and "
                f"{self.capacity - self.workers} request(s) are waiting; retry later",
                self.retry_after_s,
            )

    async def run(self, fn: Callable[..., Any], *args: Any) -> Any:
        """:meth:`submit`, then await the result (for event-loop callers)."""
        return await asyncio.wrap_future(self.submit(fn, *args))

    def run_blocking(self, fn: Callable[..., Any], *args: Any) -> Any:
        """:meth:`submit`, then wait for the result (for threads, e.g. the 3D scene)."""
        return self.submit(fn, *args).result()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called (every later :meth:`submit` is refused)."""
        with self._lock:
            return self._closed

    def status(self) -> PoolStatus:
        with self._lock:
            admitted, running = self._admitted, len(self._running)
        return PoolStatus(self.workers, running, admitted - running, self.capacity)

    def pids(self) -> list[int]:
        """Process ids of the current worker processes (empty for threads)."""
        with self._lock:
            return [p.pid for p in self._processes.values()]

    def close(self) -> None:
        """Refuse new tasks, fail the waiting ones, let running ones finish, stop workers."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        for _ in self._slots:
            self._queue.put(None)
        for thread in self._slots:
            thread.join()
        self._watcher.join()
        with self._lock:
            processes = list(self._processes.values())
            self._processes.clear()
        for process in processes:
            process.stop()

    # ------------------------------------------------------------------ inside

    def _new_process(self) -> _Process:
        return _Process(self._ctx, self._initializer, self._initargs)

    def _release(self, task: _Task) -> None:
        with self._lock:
            if not task.released:
                task.released = True
                self._admitted -= 1

    def _timeout_error(self) -> PlanTimeout:
        return PlanTimeout(
            f"the request took longer than {self.timeout_s:g} s; nothing was stored",
            self.retry_after_s,
        )

    def _serve(self, slot: int) -> None:
        while True:
            task = self._queue.get()
            if task is None:
                return
            with self._lock:
                self._waiting.discard(task)
            if self._closed:
                _settle(task.future, error=Overloaded("the server is shutting down", 1))
            elif time.monotonic() >= task.deadline:
                _settle(task.future, error=self._timeout_error())
            elif not task.future.done():
                if self.executor == "process":
                    self._run_in_process(slot, task)
                else:
                    self._run_in_thread(slot, task)
            self._release(task)

    def _finish(self, slot: int, task: _Task, *, result: Any = None, error: Any = None) -> None:
        """Free the slot and the task's place, then settle its future: a caller who sees the
        result and submits again at once finds the capacity back."""
        with self._lock:
            del self._running[slot]
        self._release(task)
        _settle(task.future, result=result, error=error)

    def _run_in_thread(self, slot: int, task: _Task) -> None:
        with self._lock:
            self._running[slot] = (task, None)
        try:
            outcome = task.fn(*task.args)
        except BaseException as exc:
            self._finish(slot, task, error=exc)
        else:
            self._finish(slot, task, result=outcome)

    def _run_in_process(self, slot: int, task: _Task) -> None:
        with self._lock:
            process = self._processes[slot]
            self._running[slot] = (task, process)
        try:
            process.conn.send((task.fn, task.args))
            ok, value = process.conn.recv()
        except (EOFError, OSError):  # killed by the watcher, or crashed
            process.kill()
            process.process.join()
            lost = Overloaded("a planning worker stopped unexpectedly; retry", self.retry_after_s)
            self._finish(slot, task, error=lost)
            self._replace(slot, process)
        except Exception as exc:  # the task itself does not pickle
            self._finish(slot, task, error=exc)
        else:
            if ok:
                self._finish(slot, task, result=value)
            else:
                self._finish(slot, task, error=value)

    def _replace(self, slot: int, old: _Process) -> None:
        old.stop(timeout_s=1.0)
        with self._lock:
            if self._closed:
                self._processes.pop(slot, None)
                return
            self.replaced += 1
        log.warning("planning worker %s was stopped; starting a new one", old.pid)
        new = self._new_process()
        with self._lock:
            if self._closed:
                closed = True
            else:
                closed = False
                self._processes[slot] = new
        if closed:
            new.stop()

    def _watch(self) -> None:
        """Fail tasks past their deadline; kill workers past it or over the memory ceiling."""
        while True:
            with self._lock:
                if self._closed and not self._running:
                    return
                running = list(self._running.values())
                late = [t for t in self._waiting if time.monotonic() >= t.deadline]
            for task in late:  # still waiting for a worker: fail now, free the place now
                _settle(task.future, error=self._timeout_error())
                self._release(task)
            now = time.monotonic()
            for task, process in running:
                if task.future.done():
                    continue
                if now >= task.deadline:
                    _settle(task.future, error=self._timeout_error())
                    if process is not None:
                        log.warning("killing planning worker %s: past its deadline", process.pid)
                        process.kill()
                elif (
                    process is not None
                    and self.memory_limit_bytes is not None
                    and (rss := process.rss_bytes()) > self.memory_limit_bytes
                ):
                    _settle(
                        task.future,
                        error=ResourceLimitExceeded(
                            f"the request needed more than the worker memory limit of "
                            f"{self.memory_limit_bytes / 2**20:.0f} MiB "
                            f"({rss / 2**20:.0f} MiB); nothing was stored"
                        ),
                    )
                    log.warning("killing planning worker %s: %d MiB", process.pid, rss >> 20)
                    process.kill()
            time.sleep(WATCH_INTERVAL_S)
