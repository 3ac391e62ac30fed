"""The bounded worker pool: admission, a deadline per task, a memory ceiling, replacement.

:class:`WorkerPool` runs picklable functions in ``workers`` worker processes (or threads).

* **Admission.** At most ``workers + queue_limit`` tasks are admitted at once (running or
  waiting); :meth:`WorkerPool.submit` raises :class:`~app.errors.Overloaded` at once for one
  more (the API answers 503 with ``Retry-After``).
* **Deadlines.** A task that waited ``timeout_s`` for a worker fails with
  :class:`~app.errors.PlanTimeout` and is dropped; one that has run ``timeout_s`` in a worker
  fails the same way, and its worker process is killed (SIGKILL) and replaced, so a runaway
  computation stops using CPU and memory. A task's wait never shortens its work: a worker
  is killed for its own task's time only (killing one for a queue's time would cost every
  waiting task a worker's start-up). The clocks count the work, not a worker's start-up: a
  worker is sent tasks only once its initializer is done (a fresh install compiles the
  planner's kernels there, 10–25 s), and every waiting task's clock stands still while no
  worker is ready and one is starting.
* **Background tasks** (``submit(..., background="<owner>")``, the chunks of a feasibility
  map) never take a plan's place: they have an admission of their own (at most
  ``background_per_owner`` at once per owner, ``capacity`` in all) and a worker takes one
  only when no other task waits, so while plans wait no background task starts.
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
import collections
import concurrent.futures
import contextlib
import logging
import multiprocessing
import os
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
# A worker whose initializer takes longer is killed and replaced [s] (a cold compile of the
# planner's kernels takes 10–25 s on an idle 2-core machine, a few times that on a busy one).
STARTUP_TIMEOUT_S = 600.0
# A worker whose start-up failed is started again after this, doubling up to the maximum [s].
RESTART_DELAY_S = 0.5
MAX_RESTART_DELAY_S = 10.0
_READY = "ready"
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
    deadline: float  # to start, then to finish: on the pool's work clock (WorkerPool._work_clock)
    owner: str | None = None  # background tasks: whose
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
        try:
            initializer(*initargs)
        except BaseException as exc:
            with contextlib.suppress(Exception):
                tasks.send((False, f"{type(exc).__name__}: {exc}"))
            raise
    tasks.send((True, _READY))  # the pool sends tasks, and starts their clocks, from now on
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
        self.started = time.monotonic()
        self.ready = False  # its initializer is done (it said so)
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
        timeout_s: Longest a task may wait for a worker, not counting time when no worker was
            ready because they were starting, and then longest it may run there [s].
        retry_after_s: Sent with :class:`Overloaded` errors [s].
        executor: ``"process"`` or ``"thread"``.
        memory_limit_bytes: Resident-memory ceiling of a worker process while it runs a task
            [bytes]; ``None``: none. Not enforced for threads.
        initializer: Called with ``initargs`` in every new worker process before its first
            task (replacements included); its time is not on any task's clock.
        initargs: Its arguments (picklable).
        background_per_owner: Background tasks one owner may have admitted at once
            (default: ``workers``).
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
        background_per_owner: int | None = None,
    ) -> None:
        self.workers = workers
        self.capacity = workers + queue_limit
        self.timeout_s = timeout_s
        self.retry_after_s = retry_after_s
        self.executor = executor
        self.memory_limit_bytes = memory_limit_bytes
        self.background_per_owner = background_per_owner or workers
        self._initializer = initializer
        self._initargs = initargs
        self._ctx = multiprocessing.get_context("spawn")  # the server has threads: no fork
        self._lock = threading.Lock()
        self._wakeup = threading.Condition(self._lock)
        self._admitted = 0  # foreground tasks admitted (running or waiting)
        self._owners: dict[str, int] = {}  # background tasks admitted, per owner
        self._closed = False
        self._foreground: collections.deque[_Task] = collections.deque()
        self._background: collections.deque[_Task] = collections.deque()
        # slot index → (task, process or None for threads) while a task runs there
        self._running: dict[int, tuple[_Task, _Process | None]] = {}
        self._waiting: set[_Task] = set()
        self._processes: dict[int, _Process] = {}
        self._restart_delay_s = dict.fromkeys(range(workers), RESTART_DELAY_S)
        # The work clock: monotonic time less the time when no slot was ready and one was
        # starting (tasks' deadlines are on it).
        self._ready: set[int] = set()
        self._starting: set[int] = set()
        self._frozen_since: float | None = None
        self._frozen_s = 0.0
        self.replaced = 0  # worker processes killed or lost and started again
        with self._lock:
            for slot in range(workers):
                if executor == "process":
                    # Start every worker now (they load the planner in parallel, ~2 s).
                    self._processes[slot] = self._new_process()
                    self._set_state(slot, "starting")
                else:
                    self._set_state(slot, "ready")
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

    def submit(
        self, fn: Callable[..., Any], *args: Any, background: str | None = None
    ) -> concurrent.futures.Future[Any]:
        """Admit ``fn(*args)``; its future fails with :class:`PlanTimeout` at a deadline.

        ``background``: the owner of a background task (see the module docstring).

        Raises:
            Overloaded: The pool and its queue are full (for a background task: its owner's
                share, or every background place, is taken), or the pool is closed.
        """
        with self._lock:
            if background is None:
                self._refuse_if_full()
                self._admitted += 1
                line = self._foreground
            else:
                self._refuse_background(background)
                self._owners[background] = self._owners.get(background, 0) + 1
                line = self._background
            task = _Task(fn, args, self._work_clock() + self.timeout_s, background)
            self._waiting.add(task)
            line.append(task)
            self._wakeup.notify()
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

    def _refuse_background(self, owner: str) -> None:  # with self._lock held
        if self._closed:
            raise Overloaded("the server is shutting down", self.retry_after_s)
        if (
            self._owners.get(owner, 0) >= self.background_per_owner
            or sum(self._owners.values()) >= self.capacity
        ):
            raise Overloaded("background work is at its share of the pool", self.retry_after_s)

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
        """``running``: tasks in workers; ``queued``: tasks waiting (background ones too)."""
        with self._lock:
            running = len(self._running)
            queued = sum(not t.released for t in (*self._foreground, *self._background))
        return PoolStatus(self.workers, running, queued, self.capacity)

    @property
    def ready(self) -> int:
        """Workers that finished their start-up and take tasks."""
        with self._lock:
            return len(self._ready)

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
            waiting = [*self._foreground, *self._background]
            self._foreground.clear()
            self._background.clear()
            self._waiting.clear()
            self._wakeup.notify_all()
        for task in waiting:
            _settle(task.future, error=Overloaded("the server is shutting down", 1))
            self._release(task)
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

    def _work_clock(self) -> float:  # with self._lock held
        """Monotonic time [s] less the time when no worker was ready and one was starting."""
        now = time.monotonic()
        frozen = self._frozen_s + (0.0 if self._frozen_since is None else now - self._frozen_since)
        return now - frozen

    def _set_state(self, slot: int, state: Literal["starting", "ready", "failed"]) -> None:
        # with self._lock held
        self._ready.discard(slot)
        self._starting.discard(slot)
        {"ready": self._ready, "starting": self._starting}.get(state, set()).add(slot)
        # A failed start-up does not stop the clock: a worker that cannot start must not
        # leave requests waiting for ever.
        frozen = not self._ready and bool(self._starting)
        now = time.monotonic()
        if frozen and self._frozen_since is None:
            self._frozen_since = now
        elif not frozen and self._frozen_since is not None:
            self._frozen_s += now - self._frozen_since
            self._frozen_since = None

    def _release(self, task: _Task) -> None:
        with self._lock:
            if task.released:
                return
            task.released = True
            if task.owner is None:
                self._admitted -= 1
            else:
                left = self._owners[task.owner] - 1
                if left:
                    self._owners[task.owner] = left
                else:
                    del self._owners[task.owner]

    def _timeout_error(self, *, waited: bool = False) -> PlanTimeout:
        if waited:
            what = f"waited longer than {self.timeout_s:g} s for a free planning worker"
        else:
            what = f"took longer than {self.timeout_s:g} s"
        return PlanTimeout(f"the request {what}; nothing was stored", self.retry_after_s)

    def _start(self, slot: int, task: _Task, process: _Process | None) -> None:
        # with self._lock held: the task runs from now, with its own time to work
        task.deadline = self._work_clock() + self.timeout_s
        self._running[slot] = (task, process)

    def _next_task(self) -> _Task | None:
        """The next task for a ready worker, plans before background work; ``None``: closed."""
        with self._wakeup:
            while not self._closed:
                line = self._foreground or self._background
                if line:
                    task = line.popleft()
                    self._waiting.discard(task)
                    return task
                self._wakeup.wait()
        return None

    def _serve(self, slot: int) -> None:
        while True:
            if self.executor == "process" and not self._worker_ready(slot):
                if self.closed:
                    return
                continue  # a replacement is starting
            task = self._next_task()
            if task is None:
                return
            with self._lock:
                late = self._work_clock() >= task.deadline
            if late:
                _settle(task.future, error=self._timeout_error(waited=True))
            elif not task.future.done():
                if self.executor == "process":
                    self._run_in_process(slot, task)
                else:
                    self._run_in_thread(slot, task)
            self._release(task)

    def _worker_ready(self, slot: int) -> bool:
        """Wait until the slot's worker process finished its start-up (True); False when the
        pool closed meanwhile or the start-up failed (a replacement is then started)."""
        with self._lock:
            process = self._processes.get(slot)
        if process is None:
            return False
        if process.ready:
            return True
        failure = ""
        while not self.closed:
            try:
                if process.conn.poll(0.1):
                    ok, value = process.conn.recv()
                    if ok and value == _READY:
                        process.ready = True
                        with self._lock:
                            self._set_state(slot, "ready")
                        self._restart_delay_s[slot] = RESTART_DELAY_S
                        return True
                    failure = str(value)
                    break
            except (EOFError, OSError):
                process.process.join(1.0)
                failure = f"it exited with status {process.process.exitcode}"
                break
            if time.monotonic() - process.started > STARTUP_TIMEOUT_S:
                failure = f"it did not start within {STARTUP_TIMEOUT_S:g} s"
                break
        else:
            return False
        log.error("planning worker %s failed to start: %s", process.pid, failure)
        with self._lock:
            self._set_state(slot, "failed")
        process.kill()
        delay = self._restart_delay_s[slot]
        self._restart_delay_s[slot] = min(2 * delay, MAX_RESTART_DELAY_S)
        deadline = time.monotonic() + delay
        while not self.closed and time.monotonic() < deadline:
            time.sleep(0.05)
        self._replace(slot, process)
        return False

    def _finish(self, slot: int, task: _Task, *, result: Any = None, error: Any = None) -> None:
        """Free the slot and the task's place, then settle its future: a caller who sees the
        result and submits again at once finds the capacity back."""
        with self._lock:
            del self._running[slot]
        self._release(task)
        _settle(task.future, result=result, error=error)

    def _run_in_thread(self, slot: int, task: _Task) -> None:
        with self._lock:
            self._start(slot, task, None)
        try:
            outcome = task.fn(*task.args)
        except BaseException as exc:
            self._finish(slot, task, error=exc)
        else:
            self._finish(slot, task, result=outcome)

    def _run_in_process(self, slot: int, task: _Task) -> None:
        with self._lock:
            process = self._processes[slot]
            self._start(slot, task, process)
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
                self._set_state(slot, "starting")
        if closed:
            new.stop()

    def _watch(self) -> None:
        """Fail tasks past their deadline; kill workers past it or over the memory ceiling."""
        while True:
            with self._lock:
                if self._closed and not self._running:
                    return
                running = list(self._running.values())
                now = self._work_clock()
                # Waiting tasks past their deadline, or cancelled by their caller.
                late = [t for t in self._waiting if t.future.done() or now >= t.deadline]
                self._waiting.difference_update(late)
            for task in late:  # still waiting for a worker: fail now, free the place now
                _settle(task.future, error=self._timeout_error(waited=True))
                self._release(task)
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
