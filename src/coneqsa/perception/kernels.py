"""The simulated annotator's compiled pixel loops (numba): what ``_objects_in_view`` needs of a view's
instance and depth images, in a few passes. Integer work and single products only, so the results are
the bits numpy gives; the sums stay with numpy (``simulated._objects_in_view``)."""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["select", "view_pixels"]


@numba.njit(cache=True)
def view_pixels(flat, depth, n_obj, width, min_pixels, u, v):
    """The pixel work of ``_objects_in_view`` in one pass of compiled loops.

    The object pixels (``flat >= 0``) are grouped by instance, in pixel order within a group (what a
    stable argsort by instance gives). Returns the largest instance (-1: none; when it is ``n_obj`` or
    more nothing else is filled), the instances of at least ``min_pixels`` pixels and their counts, the
    start of every non-empty group and each visible instance's place among them, per grouped pixel its
    depth (float64) and the depth times its ray's right and up offsets (single products: what numpy's
    elementwise ``*`` gives), per visible instance the median depth (an order statistic; the mean of
    the middle two when even) and the box (row0, col0, row1, col1)."""
    height = flat.size // width if width > 0 else 0
    top = -1
    counts = np.zeros(n_obj, dtype=np.int64)
    col_min = np.full(n_obj, width, dtype=np.int64)
    col_max = np.full(n_obj, -1, dtype=np.int64)
    # Runs of one instance along a row, in pixel order: counted and bounded once per run.
    run_start = np.empty(flat.size, dtype=np.int64)
    run_len = np.empty(flat.size, dtype=np.int64)
    n_runs = 0
    for r in range(height):
        base = r * width
        c = 0
        while c < width:
            k = flat[base + c]
            e = c + 1
            while e < width and flat[base + e] == k:
                e += 1
            if k > top:
                top = k
            if 0 <= k < n_obj:
                counts[k] += e - c
                if c < col_min[k]:
                    col_min[k] = c
                if e - 1 > col_max[k]:
                    col_max[k] = e - 1
                run_start[n_runs] = base + c
                run_len[n_runs] = e - c
                n_runs += 1
            c = e
    for p in range(height * width, flat.size):  # none when the image is height x width
        if flat[p] > top:
            top = flat[p]
    if top < 0 or top >= n_obj:
        empty_i = np.zeros(0, dtype=np.int64)
        empty_f = np.zeros(0, dtype=np.float64)
        return (top, empty_i, empty_i, empty_i, empty_i, empty_f, empty_f, empty_f, empty_f,
                np.zeros((0, 4), dtype=np.int64))
    n_vis = 0
    n_groups = 0
    for k in range(n_obj):
        if counts[k] >= min_pixels:
            n_vis += 1
        if counts[k] > 0:
            n_groups += 1
    visible = np.empty(n_vis, dtype=np.int64)
    slot = np.empty(n_vis, dtype=np.int64)
    groups = np.empty(n_groups, dtype=np.int64)
    start = np.empty(n_obj, dtype=np.int64)
    fill = np.empty(n_obj, dtype=np.int64)
    total = 0
    i_vis = 0
    i_group = 0
    for k in range(n_obj):
        start[k] = total
        fill[k] = total
        if counts[k] > 0:
            groups[i_group] = total
            i_group += 1
        if counts[k] >= min_pixels:
            visible[i_vis] = k
            slot[i_vis] = i_group - 1
            i_vis += 1
        total += counts[k]
    pix = np.empty(total, dtype=np.int64)
    for i in range(n_runs):
        p = run_start[i]
        k = flat[p]
        f = fill[k]
        for q in range(run_len[i]):
            pix[f + q] = p + q
        fill[k] = f + run_len[i]
    d = np.empty(total, dtype=np.float64)
    d_right = np.empty(total, dtype=np.float64)
    d_up = np.empty(total, dtype=np.float64)
    has_nan = False
    for p in range(total):
        q = pix[p]
        r = q // width
        x = np.float64(depth[q])
        has_nan = has_nan or x != x
        d[p] = x
        d_right[p] = x * u[q - r * width]
        d_up[p] = x * v[r]
    work = d.copy()  # medians select in place in this copy
    npx = np.empty(n_vis, dtype=np.int64)
    med = np.empty(n_vis, dtype=np.float64)
    box = np.empty((n_vis, 4), dtype=np.int64)
    for m in range(n_vis):
        k = visible[m]
        a = start[k]
        n = counts[k]
        h = n // 2
        part = np.partition(d[a:a + n], h) if has_nan else select(work[a:a + n], h)
        if n % 2:
            med[m] = part[h]
        else:
            med[m] = 0.5 * (part[:h].max() + part[h])
        npx[m] = n
        box[m, 0] = pix[a] // width
        box[m, 1] = col_min[k]
        box[m, 2] = pix[a + n - 1] // width + 1
        box[m, 3] = col_max[k] + 1
    return top, visible, npx, groups, slot, d, d_right, d_up, med, box


@numba.njit(cache=True)
def select(a, k):
    """Reorders ``a`` (no NaN) in place so that ``a[k]`` is its k-th smallest value and nothing before
    it is larger (Hoare's selection); returns ``a``."""
    lo, hi = 0, a.size - 1
    while lo < hi:
        pivot = a[(lo + hi) // 2]
        i, j = lo, hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while a[j] > pivot:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return a
