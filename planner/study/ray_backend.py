"""The Ray backend: one :class:`~planner.study.worker.StudyWorker` actor per CPU of a cluster.

The driver reads the demonstrations and puts them in Ray's object store once; every actor
gets them from there (no shared file system needed) and prepares each demonstration once.
Without an address, a local Ray is started for the run (and stopped after it); with
``address`` (``"auto"``, ``"ray://head:10001"`` or ``"head:6379"``) an existing cluster is
joined. When Ray is already initialised in this process, that session is used as it is.
Ray is an optional extra: ``pip install -e '.[ray]'``.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from planner.demonstration import Demonstration
from planner.study.errors import BackendError
from planner.study.worker import StudyWorker

__all__ = ["RayBackend", "RaySession", "import_ray"]

_IN_FLIGHT_PER_ACTOR = 2  # one running, one queued: no actor waits on the driver
_CONNECT_TIMEOUT_S = 5.0


def import_ray() -> Any:
    """The ``ray`` module, or a :class:`BackendError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise BackendError(
            "ray", "Ray is not installed; install the extra with pip install -e '.[ray]'"
        ) from None
    return ray


def _check_reachable(address: str | None) -> None:
    """Fail fast on a ``host:port`` that does not answer (Ray itself waits minutes)."""
    if address is None or address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return  # let Ray parse what this does not know
    try:
        socket.create_connection((host, int(port)), timeout=_CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise BackendError(
            "ray", f"cannot reach a Ray cluster at {address!r}: {exc.strerror or exc}"
        ) from None


class RaySession:
    """Ray for one study run, joined (or started) before any results file is written.

    Args:
        address: Cluster to join; ``None`` starts a local Ray. When Ray is already
            initialised in this process, that session is used as it is and left running.
    """

    def __init__(self, address: str | None) -> None:
        self.ray = ray = import_ray()
        self.started_here = not ray.is_initialized()
        if self.started_here:
            _check_reachable(address)
            try:
                ray.init(
                    address=address,
                    include_dashboard=False,
                    logging_level="warning",
                    configure_logging=True,
                )
            except (ConnectionError, ValueError, RuntimeError) as exc:
                raise BackendError(
                    "ray", f"cannot start or join Ray at {address!r}: {exc}"
                ) from None

    def close(self) -> None:
        """Stop Ray if this session started it."""
        if self.started_here:
            self.ray.shutdown()
            self.started_here = False


class RayBackend:
    """Actors on a Ray cluster.

    Args:
        session: The Ray session (:class:`RaySession`).
        config: The study's config.
        demonstrations: Demonstration name → demonstration, put in the object store once.
        workers: Actors (default: the cluster's CPUs, at most ``limit``).
        limit: Units to run, so no actor is started that would get none.
        worker_type: The actors' class, built as ``worker_type(config, demonstrations)``
            with a ``run(key)`` method (a study's :class:`StudyWorker` by default).
    """

    name = "ray"

    def __init__(
        self,
        session: RaySession,
        config: Any,
        demonstrations: Mapping[str, Demonstration],
        workers: int | None,
        limit: int | None = None,
        worker_type: Callable[..., Any] = StudyWorker,
    ) -> None:
        self.ray = ray = session.ray
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = max(1, min(workers or cpus, limit or cpus))
        actor = ray.remote(num_cpus=1)(worker_type)
        demos = ray.put(dict(demonstrations))
        self.actors = [actor.remote(config, demos) for _ in range(self.workers)]

    def results(self, todo: Sequence[Any]) -> Iterator[Any]:
        """The result of every unit in ``todo`` (a study's rows), in order of completion."""
        ray = self.ray
        keys = iter(todo)
        pending: dict[Any, Any] = {}

        def submit(actor: Any) -> None:
            key = next(keys, None)
            if key is not None:
                pending[actor.run.remote(key)] = actor

        for actor in self.actors:
            for _ in range(_IN_FLIGHT_PER_ACTOR):
                submit(actor)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            actor = pending.pop(ready[0])
            try:
                rows = ray.get(ready[0])
            except ray.exceptions.RayTaskError as exc:
                raise exc.as_instanceof_cause() from None
            submit(actor)
            yield rows

    def stop(self, finished: bool) -> None:
        """End the actors (the session outlives them)."""
        for actor in self.actors:
            self.ray.kill(actor)
        self.actors = []
