"""The Ray backend: one :class:`~planner.study.worker.StudyWorker` actor per CPU of a cluster.

The driver reads the demonstrations and puts them in Ray's object store once; every actor
gets them from there (no shared file system needed) and prepares each demonstration once.
Without an address, a local Ray is started for the run (and stopped after it); with
``address`` (``"auto"``, ``"ray://head:10001"`` or ``"head:6379"``) an existing cluster is
joined. When Ray is already initialised in this process, that session is used as it is.
Ray is an optional extra: ``pip install -e '.[ray]'``.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from planner.demonstration import Demonstration
from planner.study.config import ExperimentConfig, InstanceKey
from planner.study.errors import BackendError
from planner.study.results import ResultRow
from planner.study.worker import StudyWorker

__all__ = ["RayBackend", "import_ray"]

_IN_FLIGHT_PER_ACTOR = 2  # one running, one queued: no actor waits on the driver


def import_ray() -> Any:
    """The ``ray`` module, or a :class:`BackendError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise BackendError(
            "ray", "Ray is not installed; install the extra with pip install -e '.[ray]'"
        ) from None
    return ray


class RayBackend:
    """Actors on a Ray cluster (a local one unless ``address`` is given).

    Args:
        config: The study's config.
        demonstrations: Demonstration name → demonstration, put in the object store once.
        workers: Actors (default: the cluster's CPUs, at most ``limit``).
        address: Cluster to join; ``None`` starts a local Ray.
        limit: Units to run, so no actor is started that would get none.
    """

    name = "ray"

    def __init__(
        self,
        config: ExperimentConfig,
        demonstrations: Mapping[str, Demonstration],
        workers: int | None,
        address: str | None = None,
        limit: int | None = None,
    ) -> None:
        self.ray = ray = import_ray()
        self.started_here = not ray.is_initialized()
        if self.started_here:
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
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = max(1, min(workers or cpus, limit or cpus))
        actor = ray.remote(num_cpus=1)(StudyWorker)
        demos = ray.put(dict(demonstrations))
        self.actors = [actor.remote(config, demos) for _ in range(self.workers)]

    def results(self, todo: Sequence[InstanceKey]) -> Iterator[list[ResultRow]]:
        """Rows of every unit in ``todo``, in order of completion."""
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
        """End the actors, and the local Ray if this backend started it."""
        for actor in self.actors:
            self.ray.kill(actor)
        self.actors = []
        if self.started_here:
            self.ray.shutdown()
