"""The AgentMap's numba kernels: integrating one depth image, and extracting frontier cells.

They work on the map's boolean grids in place and know nothing of the map's settings beyond their
arguments; ``agent_map.py`` holds the rules they implement.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["frontier_kernel", "frontier_pieces", "gain_cells", "view_cells_kernel"]


@njit(cache=True, inline="always")
def _grow(bbox, ix, iy):
    if ix < bbox[0]:
        bbox[0] = ix
    if ix > bbox[1]:
        bbox[1] = ix
    if iy < bbox[2]:
        bbox[2] = iy
    if iy > bbox[3]:
        bbox[3] = iy


@njit(cache=True, inline="always")
def _free(ix, iy, ny, bbox, stamp, stamp_id, free, n_free):
    """Marks cell (ix, iy) freed by this view; returns the new count of listed free cells."""
    _grow(bbox, ix, iy)
    if stamp[ix, iy] != stamp_id:  # first time this cell is freed in this view
        stamp[ix, iy] = stamp_id
        free[n_free] = ix * ny + iy
        n_free += 1
    return n_free


@njit(cache=True)
def view_cells_kernel(depth, cam_x, cam_y, yaw, focal, cam_h, max_range, floor_z, top_z, res, x0, y0,
                      agent_radius, nx, ny, stamp, stamp_id, occ_stamp, free, occ, bbox):
    """The cells one planar depth image frees and occupies on an ``nx`` x ``ny`` grid, without touching
    the grid: returns (free count, occupied count) listed in ``free`` and ``occ`` (flat indices, each
    cell once, free cells in the order they are first reached), and grows ``bbox`` (x min, x max, y min,
    y max) to hold them all. ``stamp`` and ``occ_stamp`` are scratch grids holding no cell at
    ``stamp_id`` yet; the result depends on the other arguments alone."""
    n_rows, n_cols = depth.shape
    cx = n_cols / 2.0
    cy = n_rows / 2.0
    cos_y = math.cos(yaw)
    sin_y = math.sin(yaw)
    n_free = 0
    n_occ = 0
    # The agent stands on its own footprint, which the camera cannot see.
    reach = math.ceil(agent_radius / res)
    aix = math.floor((cam_x - x0) / res)
    aiy = math.floor((cam_y - y0) / res)
    for dx in range(-reach, reach + 1):
        for dy in range(-reach, reach + 1):
            ix = aix + dx
            iy = aiy + dy
            if 0 <= ix < nx and 0 <= iy < ny and (dx * dx + dy * dy) * res * res <= agent_radius ** 2:
                n_free = _free(ix, iy, ny, bbox, stamp, stamp_id, free, n_free)
    step = 0.5 * res
    for col in range(n_cols):
        u = (col + 0.5 - cx) / focal
        stretch = math.sqrt(1.0 + u * u)
        # Ground direction of this pixel column: forward + u * right, right = (sin yaw, -cos yaw).
        dir_x = (cos_y + u * sin_y) / stretch
        dir_y = (sin_y - u * cos_y) / stretch
        closest = math.inf
        farthest_floor = 0.0
        for row in range(n_rows):
            d = depth[row, col]
            if not (d > 0.0):
                continue
            horiz = d * stretch
            if horiz >= max_range:
                continue
            z = cam_h + (cy - (row + 0.5)) / focal * d
            if z >= top_z:
                continue
            ix = math.floor((cam_x + dir_x * horiz - x0) / res)
            iy = math.floor((cam_y + dir_y * horiz - y0) / res)
            inside = 0 <= ix < nx and 0 <= iy < ny
            if z < floor_z:
                if horiz > farthest_floor:
                    farthest_floor = horiz
                if inside:
                    n_free = _free(ix, iy, ny, bbox, stamp, stamp_id, free, n_free)
            else:
                if horiz < closest:
                    closest = horiz
                if inside:
                    _grow(bbox, ix, iy)
                    if occ_stamp[ix, iy] != stamp_id:
                        occ_stamp[ix, iy] = stamp_id
                        occ[n_occ] = ix * ny + iy
                        n_occ += 1
        reach_m = closest - step if closest < math.inf else farthest_floor
        d = depth[n_rows - 1, col]
        if d > 0.0 and d * stretch < max_range and cam_h + (cy - (n_rows - 0.5)) / focal * d >= floor_z:
            # The lowest pixel sees an obstacle that goes on below the image: its near edge is hidden,
            # so nothing between the camera and the hit is known to be free.
            reach_m = 0.0
        n_steps = int(reach_m / step)
        for k in range(n_steps + 1):
            t = k * step
            ix = math.floor((cam_x + dir_x * t - x0) / res)
            iy = math.floor((cam_y + dir_y * t - y0) / res)
            if 0 <= ix < nx and 0 <= iy < ny:
                n_free = _free(ix, iy, ny, bbox, stamp, stamp_id, free, n_free)
    return n_free, n_occ


@njit(cache=True)
def _root(parent, r):
    """The root of run ``r``, with the path to it halved on the way."""
    while parent[r] != r:
        parent[r] = parent[parent[r]]
        r = parent[r]
    return r


@njit(cache=True)
def frontier_kernel(seen_free, seen_occ, x_lo, x_hi, y_lo, y_hi, max_hole, min_cells):
    """Frontier cells of one window of the grid (what ``ndimage.label`` with 4- then 8-connectivity did,
    with the same result): pockets by union-find over runs of unknown cells, clusters by flood fill.

    Unknown pockets (4-connected) of at most ``max_hole`` cells that do not touch the window's border
    count as known; free cells 4-next to the remaining unknown are edge cells; 8-connected clusters of
    edge cells with at least ``min_cells`` cells are kept. Returns the unknown cells (after the pockets
    are filled), the kept cells as a window mask, and the kept cells' window coordinates (row-major) with
    a cluster number each (any numbering: callers depend on the clusters, not on their numbers).
    """
    w = x_hi - x_lo
    h = y_hi - y_lo
    free = np.empty((w, h), dtype=np.bool_)
    unknown = np.empty((w, h), dtype=np.bool_)
    for i in range(w):
        for j in range(h):
            f = seen_free[x_lo + i, y_lo + j]
            o = seen_occ[x_lo + i, y_lo + j]
            free[i, j] = f and not o
            unknown[i, j] = not (f or o)
    comp = np.zeros((w, h), dtype=np.int32)
    qa = np.empty(w * h, dtype=np.int32)
    qb = np.empty(w * h, dtype=np.int32)
    # Unknown pockets, 4-connected: runs of unknown cells along each line of the window, joined with
    # the runs they share a column with on the line before (union-find over runs, not over cells).
    run_line = np.empty(w * h, dtype=np.int32)
    run_lo = np.empty(w * h, dtype=np.int32)
    run_hi = np.empty(w * h, dtype=np.int32)
    parent = np.empty(w * h, dtype=np.int32)
    n_runs = 0
    prev_lo, prev_hi = 0, 0  # the previous line's runs: [prev_lo, prev_hi)
    for i in range(w):
        first = n_runs
        j = 0
        while j < h:
            if not unknown[i, j]:
                j += 1
                continue
            start = j
            while j < h and unknown[i, j]:
                j += 1
            run_line[n_runs] = i
            run_lo[n_runs] = start
            run_hi[n_runs] = j
            parent[n_runs] = n_runs
            n_runs += 1
        p = prev_lo
        for r in range(first, n_runs):
            while p < prev_hi and run_hi[p] <= run_lo[r]:
                p += 1
            q = p
            while q < prev_hi and run_lo[q] < run_hi[r]:
                ra = _root(parent, r)
                rb = _root(parent, q)
                if ra != rb:
                    if ra < rb:
                        parent[rb] = ra
                    else:
                        parent[ra] = rb
                q += 1
        prev_lo, prev_hi = first, n_runs
    size = np.zeros(n_runs, dtype=np.int64)
    border = np.zeros(n_runs, dtype=np.bool_)
    for r in range(n_runs):
        root = _root(parent, r)
        size[root] += run_hi[r] - run_lo[r]
        if run_line[r] == 0 or run_line[r] == w - 1 or run_lo[r] == 0 or run_hi[r] == h:
            border[root] = True
    for r in range(n_runs):
        root = _root(parent, r)
        if not border[root] and size[root] <= max_hole:
            for j in range(run_lo[r], run_hi[r]):
                unknown[run_line[r], j] = False
    # Edge cells: free, with an unknown 4-neighbour (outside the window counts as known).
    edge = np.zeros((w, h), dtype=np.bool_)
    for i in range(w):
        for j in range(h):
            if free[i, j] and ((i > 0 and unknown[i - 1, j]) or (i < w - 1 and unknown[i + 1, j])
                               or (j > 0 and unknown[i, j - 1]) or (j < h - 1 and unknown[i, j + 1])):
                edge[i, j] = True
    # Clusters of edge cells, 8-connected.
    sizes = np.zeros(w * h + 1, dtype=np.int64)
    n = 0
    for i in range(w):
        for j in range(h):
            if not edge[i, j] or comp[i, j] != 0:
                continue
            n += 1
            comp[i, j] = n
            qa[0] = i
            qb[0] = j
            head, tail = 0, 1
            while head < tail:
                a = qa[head]
                b = qb[head]
                head += 1
                for na in range(max(a - 1, 0), min(a + 2, w)):
                    for nb in range(max(b - 1, 0), min(b + 2, h)):
                        if edge[na, nb] and comp[na, nb] == 0:
                            comp[na, nb] = n
                            qa[tail] = na
                            qb[tail] = nb
                            tail += 1
            sizes[n] = tail
    kept = np.zeros((w, h), dtype=np.bool_)
    n_kept = 0
    for i in range(w):
        for j in range(h):
            if comp[i, j] != 0 and sizes[comp[i, j]] >= min_cells:
                kept[i, j] = True
                n_kept += 1
    kx = np.empty(n_kept, dtype=np.int64)
    ky = np.empty(n_kept, dtype=np.int64)
    kc = np.empty(n_kept, dtype=np.int64)
    m = 0
    for i in range(w):
        for j in range(h):
            if kept[i, j]:
                kx[m] = i
                ky[m] = j
                kc[m] = comp[i, j]
                m += 1
    return unknown, kept, kx, ky, kc


@njit(cache=True)
def gain_cells(unknown, wx, wy, disc):
    """How many ``unknown`` cells lie under ``disc`` centred on (wx, wy) (outside the window: none)."""
    r = disc.shape[0] // 2
    w, h = unknown.shape
    count = 0
    for di in range(-r, r + 1):
        a = wx + di
        if a < 0 or a >= w:
            continue
        for dj in range(-r, r + 1):
            b = wy + dj
            if 0 <= b < h and disc[di + r, dj + r] and unknown[a, b]:
                count += 1
    return count


@njit(cache=True)
def frontier_pieces(unknown, kx, ky, kc, x_lo, y_lo, tile, n_tiles, disc, min_cells):
    """Cuts the kept frontier cells (``frontier_kernel``'s output) into pieces: a cluster's cells in one
    ``tile`` x ``tile`` square of the grid. Returns, per piece of at least ``min_cells`` cells, its size,
    the grid cell nearest its mean (the first such cell in row-major order on a tie) and the unknown
    cells under ``disc`` around that cell; pieces come in order of their cluster and tile."""
    n = kx.size
    keys = np.empty(n, dtype=np.int64)
    for m in range(n):
        keys[m] = kc[m] * (n_tiles * n_tiles) + ((kx[m] + x_lo) // tile) * n_tiles + (ky[m] + y_lo) // tile
    order = np.argsort(keys, kind="mergesort")
    piece = np.empty(n, dtype=np.int64)
    n_pieces = 0
    for q in range(n):
        m = order[q]
        if q == 0 or keys[m] != keys[order[q - 1]]:
            n_pieces += 1
        piece[m] = n_pieces - 1
    counts = np.zeros(n_pieces, dtype=np.int64)
    sx = np.zeros(n_pieces, dtype=np.float64)
    sy = np.zeros(n_pieces, dtype=np.float64)
    for m in range(n):  # in cell order, as np.bincount adds its weights
        p = piece[m]
        counts[p] += 1
        sx[p] += float(kx[m] + x_lo)
        sy[p] += float(ky[m] + y_lo)
    mx = sx / counts
    my = sy / counts
    best = np.full(n_pieces, -1, dtype=np.int64)
    best_d2 = np.zeros(n_pieces, dtype=np.float64)
    for m in range(n):
        p = piece[m]
        d2 = (kx[m] + x_lo - mx[p]) ** 2 + (ky[m] + y_lo - my[p]) ** 2
        if best[p] < 0 or d2 < best_d2[p]:
            best[p] = m
            best_d2[p] = d2
    n_out = 0
    for p in range(n_pieces):
        if counts[p] >= min_cells:
            n_out += 1
    out = np.empty((n_out, 4), dtype=np.int64)  # x, y, size, unknown cells
    k = 0
    for p in range(n_pieces):
        if counts[p] < min_cells:
            continue
        m = best[p]
        out[k, 0] = kx[m] + x_lo
        out[k, 1] = ky[m] + y_lo
        out[k, 2] = counts[p]
        out[k, 3] = gain_cells(unknown, kx[m], ky[m], disc)
        k += 1
    return out
