"""The annotator's per-object median depth (a numba kernel) against np.median on each object's pixels."""

from __future__ import annotations

import numpy as np

from coneqsa.perception.simulated import _segment_medians


def test_segment_medians_equal_numpy_median_bit_for_bit() -> None:
    rng = np.random.default_rng(11)
    sizes = rng.integers(1, 40, size=300)
    values = np.round(rng.random(int(sizes.sum())) * 5.0, 2)  # rounded: many equal depths
    ends = np.cumsum(sizes)
    starts = ends - sizes
    got = _segment_medians(values, starts, ends)
    want = np.array([np.median(values[a:b]) for a, b in zip(starts, ends, strict=True)])
    assert got.dtype == np.float64 and np.array_equal(got, want)
    assert np.array_equal(_segment_medians(values, starts[:0], ends[:0]), np.zeros(0))
