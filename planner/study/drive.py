"""Drive units of work through a backend: the progress bar, Ctrl-C and ``kill`` kept as an
interrupt, the backend stopped either way. Shared by studies (:mod:`planner.study.runner`)
and library evaluations (:mod:`planner.library.evaluate`).

A unit's result is handed to ``on_result`` as it finishes (the caller writes it to disk), so
an interrupt loses only the units in flight.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, Protocol

from tqdm import tqdm

from planner.demonstration import Demonstration
from planner.errors import InvalidInputError
from planner.study.errors import BackendError
from planner.study.worker import StudyWorker

if TYPE_CHECKING:  # Ray is optional: imported only for --backend ray
    from planner.study.ray_backend import RaySession

__all__ = [
    "BACKENDS",
    "Backend",
    "DriveState",
    "check_backend_args",
    "drive",
    "make_backend",
    "open_session",
]

BACKENDS: tuple[str, ...] = ("local", "ray")
DriveState = Literal["finished", "interrupted"]


class Backend(Protocol):
    name: str
    workers: int

    def results(self, todo: Sequence[Any]) -> Iterator[Any]: ...

    def stop(self, finished: bool) -> None: ...


def check_backend_args(backend: str, workers: int | None, address: str | None) -> None:
    """Refuse a bad backend, worker count or address before any work starts.

    Raises:
        BackendError: Unknown backend, or an address for the local one.
        InvalidInputError: ``workers`` below 1.
    """
    if workers is not None and workers < 1:
        raise InvalidInputError(f"workers must be ≥ 1, got {workers}")
    if backend not in BACKENDS:
        raise BackendError(backend, f"unknown backend; choose one of: {', '.join(BACKENDS)}")
    if backend == "local" and address is not None:
        raise BackendError(backend, "--address is for the ray backend")


def open_session(backend: str, address: str | None) -> RaySession | None:
    """Ray joined (or started) for the ``ray`` backend, before any file is written."""
    if backend != "ray":
        return None
    from planner.study.ray_backend import RaySession

    return RaySession(address)


def make_backend(
    name: str,
    config: Any,
    demonstrations: Mapping[str, Demonstration],
    workers: int | None,
    session: RaySession | None,
    todo: int,
    worker_type: Callable[..., Any] = StudyWorker,
) -> Backend:
    """The backend ``name`` running ``worker_type(config, demonstrations)`` workers.

    Args:
        workers: Processes or actors (default: every CPU, at most ``todo``).
        session: The Ray session (``ray`` only).
        todo: Units to run, so no worker is started that would get none.
    """
    if name == "local":
        from planner.study.pool import LocalBackend

        n = max(1, min(workers or os.cpu_count() or 1, todo))
        return LocalBackend(config, demonstrations, n, worker_type)
    if name == "ray" and session is not None:
        from planner.study.ray_backend import RayBackend

        return RayBackend(session, config, demonstrations, workers, todo, worker_type)
    raise BackendError(name, f"unknown backend; choose one of: {', '.join(BACKENDS)}")


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Treat ``kill`` (SIGTERM) like Ctrl-C so the workers are stopped and the file kept."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def drive(
    make: Callable[[], Backend],
    todo: Sequence[Any],
    on_result: Callable[[Any], None],
    *,
    total: int,
    initial: int,
    desc: str,
    progress: bool,
    postfix: Callable[[float], Mapping[str, str]] | None = None,
) -> DriveState:
    """Run ``todo`` on the backend ``make()`` builds, each result to ``on_result``.

    The backend is built inside the interrupt handling, so a Ctrl-C while workers start is
    an interrupt too. Any other exception stops the workers at once and propagates.

    Args:
        total: Units in the whole job (the bar's length); ``initial`` of them already done.
        postfix: Elapsed seconds → the bar's postfix (e.g. plans per second).

    Returns:
        ``"finished"`` or ``"interrupted"`` (Ctrl-C / SIGTERM).
    """
    started = time.perf_counter()
    runner: Backend | None = None
    state = "finished"
    with _sigterm_as_interrupt():
        try:
            if todo:
                runner = make()
                bar = tqdm(
                    total=total,
                    initial=initial,
                    unit="inst",
                    desc=desc,
                    file=sys.stderr,
                    disable=not progress,
                    dynamic_ncols=True,
                    smoothing=0.05,
                )
                with bar:
                    for result in runner.results(todo):
                        on_result(result)
                        bar.update(1)
                        if postfix is not None:
                            bar.set_postfix(postfix(time.perf_counter() - started))
        except KeyboardInterrupt:
            state = "interrupted"
        except BaseException:
            state = "crashed"
            raise
        finally:
            if runner is not None:
                runner.stop(finished=state == "finished")
    return "interrupted" if state == "interrupted" else "finished"
