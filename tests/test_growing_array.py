"""GrowingArray: rows survive growth, ``filled`` is a live view, ``clear`` starts again."""

from __future__ import annotations

import numpy as np

from coneqsa.memory.growing_array import GrowingArray


def test_rows_survive_growth_and_filled_is_a_view() -> None:
    a = GrowingArray(np.float64, (3,), capacity=2)
    rows = [(float(k), 2.0 * k, -k) for k in range(9)]
    assert [a.append(r) for r in rows] == list(range(9))
    assert len(a) == 9 and np.array_equal(a.filled, np.array(rows))
    a.filled[4] = (7.0, 7.0, 7.0)  # writes reach the array
    assert a.filled[4].tolist() == [7.0, 7.0, 7.0]


def test_extend_and_clear() -> None:
    flags = GrowingArray(bool, capacity=1)
    flags.extend([True, False, True])
    assert flags.filled.tolist() == [True, False, True]
    flags.clear()
    assert len(flags) == 0 and flags.filled.size == 0
    flags.append(False)
    assert flags.filled.tolist() == [False]
