"""The annotator's numba kernels against plain numpy: the objects of a view, bit for bit, and the
in-place selection behind its median depths."""

from __future__ import annotations

import numpy as np
import pytest

from coneqsa.perception.kernels import select, view_pixels
from coneqsa.perception.simulated import _objects_in_view, _rays, _to_world
from coneqsa.types import CameraIntrinsics, Pose


def _reference(inst: np.ndarray, depth: np.ndarray, pose: Pose, intr: CameraIntrinsics, n_obj: int,
               min_pixels: int) -> tuple:
    """The objects of a view in numpy alone: a stable sort by instance, partition medians, reduceat sums."""
    flat = inst.ravel()
    top = int(flat.max()) if flat.size else -1
    if not 0 <= top < n_obj:
        return top, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4))
    obj = np.flatnonzero(flat >= 0)
    pix = obj[np.argsort(flat[obj], kind="stable")]
    counts = np.bincount(flat[obj], minlength=n_obj)
    visible = np.flatnonzero(counts >= min_pixels)
    if visible.size == 0:
        return top, visible, visible, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4))
    rows, cols = np.divmod(pix, inst.shape[1])
    d = depth.ravel()[pix].astype(np.float64)
    ends = np.cumsum(counts)
    starts = ends - counts
    nonempty = np.flatnonzero(counts)
    slot = np.searchsorted(nonempty, visible)
    s, e = starts[visible], ends[visible]
    meds = []
    for a, b in zip(s, e, strict=True):
        n, k = b - a, (b - a) // 2
        if n % 2:
            meds.append(float(np.partition(d[a:b], k)[k]))
        else:
            part = np.partition(d[a:b], (k - 1, k))
            meds.append(float(0.5 * (part[k - 1] + part[k])))
    u, v = _rays(intr)
    groups = starts[nonempty]
    npx = counts[visible]
    sums = [np.add.reduceat(x, groups)[slot] for x in (d, d * u[cols], d * v[rows])]
    pos = _to_world(pose, intr.height_m, sums[0] / npx, sums[1] / npx, sums[2] / npx)
    cmin = np.array([cols[a:b].min() for a, b in zip(s, e, strict=True)])
    cmax = np.array([cols[a:b].max() for a, b in zip(s, e, strict=True)])
    box = np.stack([rows[s], cmin, rows[e - 1] + 1, cmax + 1], axis=1)
    return top, visible, npx, np.array(meds), pos, box


@pytest.mark.parametrize("n_obj", [1, 7, 40])
def test_objects_in_view_equal_the_numpy_reference_bit_for_bit(n_obj: int) -> None:
    rng = np.random.default_rng(n_obj)
    intr = CameraIntrinsics(width=23, height=17)
    rays = _rays(intr)
    for trial in range(30):
        inst = rng.integers(-2, n_obj, size=(17, 23)).astype(np.int32)  # -1 nothing, -2 a wall
        if trial % 3 == 0:  # blobs: long runs of one instance, so medians of many equal values
            inst = np.repeat(inst[:, ::4], 4, axis=1)[:, :23].copy()
        depth = rng.uniform(0.2, 9.0, size=inst.shape).astype(np.float32)
        if trial % 2:
            depth = np.round(depth, 1)  # ties
        if trial % 5 == 4:
            depth[rng.random(depth.shape) < 0.2] = np.nan  # no depth: numpy's own partition decides
        pose = Pose(*rng.uniform(-3, 3, 2), yaw=float(rng.uniform(-np.pi, np.pi)))
        for min_px in (1, 4, 12):
            got = _objects_in_view(inst, depth, pose, intr, rays, n_obj, min_px)
            want = _reference(inst, depth, pose, intr, n_obj, min_px)
            assert got.top == want[0]
            for a, b in zip((got.visible, got.pixels, got.distance, got.position, got.box), want[1:], strict=True):
                assert a.shape == b.shape and a.tobytes() == np.asarray(b, dtype=a.dtype).tobytes()


def test_a_view_without_objects_or_with_an_unknown_instance() -> None:
    intr = CameraIntrinsics(width=5, height=4)
    depth = np.ones((4, 5), dtype=np.float32)
    none = np.full((4, 5), -1, dtype=np.int32)
    assert _objects_in_view(none, depth, Pose(0, 0), intr, _rays(intr), 3, 1).top == -1
    bad = none.copy()
    bad[1, 2] = 5  # an instance the scene does not have: reported, nothing else
    view = _objects_in_view(bad, depth, Pose(0, 0), intr, _rays(intr), 3, 1)
    assert view.top == 5 and view.visible.size == 0
    assert view_pixels(bad.ravel(), depth.ravel(), 3, 5, 1, *_rays(intr))[0] == 5


def test_select_puts_the_kth_value_in_place_with_nothing_larger_before_it() -> None:
    rng = np.random.default_rng(2)
    for n in (1, 2, 3, 8, 31, 200):
        for _ in range(20):
            a = rng.integers(0, 6, size=n).astype(np.float64) if n > 3 else rng.uniform(size=n)
            for k in {0, n // 2, n - 1}:
                part = select(a.copy(), k)
                assert part[k] == np.sort(a)[k]
                assert (part[:k] <= part[k]).all() and (part[k + 1:] >= part[k]).all()
                assert np.array_equal(np.sort(part), np.sort(a))
