"""A numpy array that grows by doubling: appends in amortised constant time, the filled part one array.

Group Memory keeps several per-item or per-track arrays that gain a row at every write and are read
whole at every step (track centres, retrieval ids, which items saw a target); rebuilding them with
``vstack`` or ``np.asarray(list)`` each time costs more than the reads.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

__all__ = ["GrowingArray"]


class GrowingArray:
    """Rows of ``row_shape`` and ``dtype``, appended one by one; ``filled`` is the rows so far."""

    def __init__(self, dtype: type | np.dtype, row_shape: tuple[int, ...] = (), capacity: int = 16) -> None:
        self._buf = np.zeros((max(1, capacity), *row_shape), dtype=dtype)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def append(self, row: object) -> int:
        """Adds one row and returns its index."""
        if self._n == len(self._buf):
            grown = np.zeros((2 * self._n, *self._buf.shape[1:]), dtype=self._buf.dtype)
            grown[:self._n] = self._buf
            self._buf = grown
        self._buf[self._n] = row
        self._n += 1
        return self._n - 1

    def extend(self, rows: Iterable[object]) -> None:
        for row in rows:
            self.append(row)

    @property
    def filled(self) -> np.ndarray:
        """The rows so far, as a view: a write to it changes the array (until the next append grows it)."""
        return self._buf[:self._n]

    def clear(self) -> None:
        self._n = 0
        self._buf[:] = 0
