"""Rooms as places: the agent's free space cut at its doorways into segments (docs/design.md §5a).

A view's room label names the room the camera stands in, so it says nothing about what the camera sees
through a door. The map therefore splits its free space where it narrows to a doorway (a morphological
segmentation, the simplest of those compared by Bormann et al., ICRA 2016): the cells farther than
``door_half_m`` from anything not free are room cores (a doorway of up to twice that width has none),
cores smaller than ``min_core_m2`` are dropped, and every core grows back over the free cells around it,
then ``reach_m`` into the occupied cells (furniture, walls) that border it. What is left of the free
space after that (a narrow passage) is a segment of its own. A segment takes the room label most of the
views taken inside it gave, by a clear majority; a segment nobody stood in has none. Pure functions of the map's grids.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["SegmentParams", "segment_labels", "segment_rooms"]

@dataclass(frozen=True, slots=True)
class SegmentParams:
    """Doorways up to ``2 * door_half_m`` wide separate rooms; cores under ``min_core_m2`` are not rooms;
    a segment reaches ``reach_m`` into the occupied cells next to it (an object's centre lies in one); it
    takes a label given by at least ``majority`` of the views inside it (an open-plan kitchen and dining
    room make one segment: neither label wins it, and its cells keep their votes)."""

    door_half_m: float = 0.55
    min_core_m2: float = 0.5
    reach_m: float = 0.6
    majority: float = 2 / 3


def segment_rooms(free: np.ndarray, occupied: np.ndarray, resolution: float,
                  params: SegmentParams = SegmentParams()) -> tuple[np.ndarray, int]:
    """Segment ids (1..n; 0: no segment) for the cells of ``free`` and the ``occupied`` cells next to them,
    and n. Deterministic (growth is breadth first from the cores in raster order)."""
    free = np.asarray(free, dtype=bool)
    if not free.any():
        return np.zeros(free.shape, dtype=np.int32), 0
    clearance = _clearance(free) * resolution
    core = clearance > params.door_half_m
    seg, n = _label4(core)
    if n:
        sizes = np.bincount(seg.ravel(), minlength=n + 1) * resolution * resolution
        keep = sizes >= params.min_core_m2
        keep[0] = False
        remap = np.zeros(n + 1, dtype=np.int32)
        remap[keep] = np.arange(1, int(keep.sum()) + 1, dtype=np.int32)
        seg, n = remap[seg], int(keep.sum())
    seg = seg.astype(np.int32, copy=False)
    _grow(seg, free, math.ceil(2 * params.door_half_m / resolution) + 1)  # a room's corners too
    rest, m = _label4(free & (seg == 0))
    if m:
        seg = np.where(rest > 0, rest + n, seg).astype(np.int32)
        n += m
    _grow(seg, free | np.asarray(occupied, dtype=bool), math.ceil(params.reach_m / resolution))
    return seg, n


def _clearance(free: np.ndarray) -> np.ndarray:
    """Distance in cells from each free cell to the nearest cell that is not free (outside the grid is
    not free), by the two-pass chamfer transform with steps 1 and sqrt(2): within 8 % of the Euclidean."""
    return _chamfer(np.pad(free, 1))[1:-1, 1:-1]


@njit(cache=True)
def _chamfer(free: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    nx, ny = free.shape
    diag = math.sqrt(2.0)
    d = np.zeros((nx, ny), dtype=np.float64)
    for i in range(1, nx - 1):
        for j in range(1, ny - 1):
            if free[i, j]:
                d[i, j] = min(d[i - 1, j] + 1.0, d[i, j - 1] + 1.0, d[i - 1, j - 1] + diag, d[i - 1, j + 1] + diag)
    for i in range(nx - 2, 0, -1):
        for j in range(ny - 2, 0, -1):
            if free[i, j]:
                d[i, j] = min(d[i, j], d[i + 1, j] + 1.0, d[i, j + 1] + 1.0, d[i + 1, j + 1] + diag,
                              d[i + 1, j - 1] + diag)
    return d


@njit(cache=True)
def _label4(mask: np.ndarray) -> tuple[np.ndarray, int]:  # pragma: no cover - compiled
    """The 4-connected components of ``mask`` numbered 1..n in the raster order of their first cell
    (as ``scipy.ndimage.label`` numbers them), and n."""
    nx, ny = mask.shape
    out = np.zeros((nx, ny), dtype=np.int32)
    qx = np.empty(nx * ny, dtype=np.int64)
    qy = np.empty(nx * ny, dtype=np.int64)
    n = 0
    for i0 in range(nx):
        for j0 in range(ny):
            if not mask[i0, j0] or out[i0, j0]:
                continue
            n += 1
            out[i0, j0] = n
            qx[0], qy[0] = i0, j0
            head, tail = 0, 1
            while head < tail:
                i, j = qx[head], qy[head]
                head += 1
                for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                    a, b = i + di, j + dj
                    if 0 <= a < nx and 0 <= b < ny and mask[a, b] and not out[a, b]:
                        out[a, b] = n
                        qx[tail], qy[tail] = a, b
                        tail += 1
    return out, n


@njit(cache=True)
def _grow(seg: np.ndarray, allowed: np.ndarray, steps: int) -> None:  # pragma: no cover - compiled
    """Grow the segments in place over ``allowed`` cells without one, breadth first (4 neighbours) for at
    most ``steps`` cells: each cell joins the segment that reaches it first, seeds in raster order."""
    nx, ny = seg.shape
    qx = np.empty(nx * ny, dtype=np.int64)
    qy = np.empty(nx * ny, dtype=np.int64)
    head = tail = 0
    for i in range(nx):
        for j in range(ny):
            if seg[i, j] > 0:
                qx[tail], qy[tail] = i, j
                tail += 1
    for _ in range(steps):
        end = tail
        if head == end:
            return
        while head < end:
            i, j = qx[head], qy[head]
            head += 1
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                a, b = i + di, j + dj
                if 0 <= a < nx and 0 <= b < ny and seg[a, b] == 0 and allowed[a, b]:
                    seg[a, b] = seg[i, j]
                    qx[tail], qy[tail] = a, b
                    tail += 1


def segment_labels(seg: np.ndarray, n: int, spots: Sequence[tuple[int, int, str]],
                   majority: float) -> list[str | None]:
    """The room label of each segment (index 0 unused): the label given most often by the views whose
    camera cell ``(ix, iy)`` lies in it (ties: the label first in sorted order), when at least ``majority``
    of them gave it; None where nobody stood or no label has that majority."""
    counts: list[dict[str, int]] = [{} for _ in range(n + 1)]
    for ix, iy, label in spots:
        if 0 <= ix < seg.shape[0] and 0 <= iy < seg.shape[1]:
            s = int(seg[ix, iy])
            if s:
                counts[s][label] = counts[s].get(label, 0) + 1
    out: list[str | None] = [None]
    for c in counts[1:]:
        best = min(c, key=lambda lab: (-c[lab], lab)) if c else None
        out.append(best if best is not None and c[best] >= majority * sum(c.values()) else None)
    return out
