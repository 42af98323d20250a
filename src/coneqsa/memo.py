"""A bounded memo (least recently used out first) for pure per-view work kept across episodes.

Several methods of one scenario see the same views; what is a pure function of a view is worth
keeping for the next method. The owner (a per-process ``Toolkit``) decides how long it lives; nothing
here is global.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable
from typing import Generic, TypeVar

from coneqsa.errors import Problem, ValidationError

__all__ = ["BoundedMemo"]

V = TypeVar("V")


class BoundedMemo(Generic[V]):
    """At most ``size`` values by key; a ``get`` refreshes its key, a ``put`` past the bound drops the
    least recently used. Values should be immutable (read-only arrays, frozen dataclasses). Safe to
    share between threads (a service's episodes)."""

    def __init__(self, size: int) -> None:
        if not size >= 1:
            raise ValidationError("invalid memo size", [Problem("BoundedMemo", "size", f"must be >= 1, got {size}")])
        self.size = int(size)
        self._items: OrderedDict[Hashable, V] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable) -> V | None:
        """The value kept for ``key``, or None (counted as a miss)."""
        with self._lock:
            value = self._items.get(key)
            if value is None:
                self.misses += 1
                return None
            self._items.move_to_end(key)
            self.hits += 1
            return value

    def put(self, key: Hashable, value: V) -> V:
        """Keeps ``value`` for ``key`` and returns it."""
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            if len(self._items) > self.size:
                self._items.popitem(last=False)
            return value

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items
