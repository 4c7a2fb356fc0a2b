"""Built objects kept per process by a content key: what a campaign worker would otherwise
rebuild for every trial (the MPC's compiled phase solvers, the plant's compiled grids)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class BuildCache(Generic[T]):
    """The `size` most recently used values by key, built on a miss; thread-safe (two
    threads missing the same key may both build it; the first to finish is kept). Keep
    only immutable or per-use-copied values: every caller gets the same object."""

    def __init__(self, size: int = 8) -> None:
        self._size = size
        self._items: OrderedDict[str, T] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: str, build: Callable[[], T]) -> T:
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return self._items[key]
        value = build()  # outside the lock: a build may take seconds
        with self._lock:
            value = self._items.setdefault(key, value)
            self._items.move_to_end(key)
            while len(self._items) > self._size:
                self._items.popitem(last=False)
        return value
