"""The annotator's numba kernel (pixel grouping) against plain numpy."""

from __future__ import annotations

import numpy as np

from coneqsa.perception.simulated import _group_pixels


def test_group_pixels_equals_a_stable_sort_by_instance() -> None:
    rng = np.random.default_rng(5)
    for n_obj in (1, 7, 40):
        inst = rng.integers(-2, n_obj, size=(12, 17)).astype(np.int32)  # -1 nothing, -2 a wall
        flat = inst.ravel()
        top, counts, pix, cmin, cmax = _group_pixels(flat, n_obj, 17)
        obj = np.flatnonzero(flat >= 0)
        assert top == flat.max() and np.array_equal(counts, np.bincount(flat[obj], minlength=n_obj))
        assert np.array_equal(pix, obj[np.argsort(flat[obj], kind="stable")])
        for k in np.flatnonzero(counts):
            cols = np.flatnonzero((inst == k).any(axis=0))
            assert (cmin[k], cmax[k]) == (cols.min(), cols.max())
    none = np.full(20, -1, dtype=np.int32)
    assert _group_pixels(none, 3, 5)[0] == -1
    bad = np.array([0, 5, -1], dtype=np.int32)
    assert _group_pixels(bad, 3, 3)[0] == 5  # an instance the scene does not have: reported, not grouped
