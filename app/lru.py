"""A bounded mapping that forgets the least recently used entry: the prepared-demonstration
caches of the service and of its worker processes (``PREPARED_CACHE``), the service's parsed
demonstrations and their identities (``DEMONSTRATION_CACHE``)."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

__all__ = ["LruCache"]

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class LruCache(Generic[K, V]):
    """At most ``size`` entries; :meth:`get` and :meth:`put` make an entry the most recent.

    Not thread-safe: callers hold their own lock.
    """

    def __init__(self, size: int) -> None:
        if size < 1:
            raise ValueError(f"an LRU cache needs room for 1 entry at least, got {size}")
        self.size = size
        self._entries: OrderedDict[K, V] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, key: K) -> V | None:
        value = self._entries.get(key)
        if value is not None:
            self._entries.move_to_end(key)
        return value

    def put(self, key: K, value: V) -> None:
        self._entries[key] = value
        self._entries.move_to_end(key)
        while len(self._entries) > self.size:
            self._entries.popitem(last=False)

    def discard(self, key: K) -> None:
        """Forget ``key`` if it is there."""
        self._entries.pop(key, None)

    def drop(self, where: Callable[[K], bool]) -> None:
        """Forget every entry whose key ``where`` holds for."""
        for key in [k for k in self._entries if where(k)]:
            del self._entries[key]
