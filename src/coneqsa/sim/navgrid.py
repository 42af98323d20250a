"""Where the agent can stand: a 2D occupancy grid of a scene, with shortest paths and distance fields.

A cell is free when its centre lies inside some room, at least ``robot_radius`` from every wall box
(so ``robot_radius + wall_thickness / 2`` from the wall's centre line; door openings have no box)
and at least ``robot_radius`` from the footprint of every blocking object. An object blocks when it
stands on the floor (``elevation < FLOOR_ELEVATION``) and is taller than ``MIN_BLOCKING_HEIGHT``:
rugs, things on tables, wall-mounted windows, mirrors and towels, and ceiling fixtures do not.

Moves are 8-connected; a diagonal move needs both cells it cuts past to be free, so no path slips
through a corner. Path search is A* with the octile heuristic in numba, so a query on a 15 m x 12 m
house takes well under a millisecond after compilation.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from coneqsa.errors import NavigationError, Problem, ValidationError
from coneqsa.sim.geometry import object_boxes, wall_boxes
from coneqsa.sim.spec import SceneSpec

__all__ = ["FLOOR_ELEVATION", "MIN_BLOCKING_HEIGHT", "NavGrid", "blocks_navigation", "path_length"]

#: An object whose elevation is below this (metres) stands on the floor.
FLOOR_ELEVATION = 0.05
#: A floor object no taller than this (metres, e.g. a rug) can be driven over.
MIN_BLOCKING_HEIGHT = 0.05

_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)


def blocks_navigation(elevation: float, height: float) -> bool:
    """True for an object the agent must keep ``robot_radius`` away from."""
    return elevation < FLOOR_ELEVATION and height > MIN_BLOCKING_HEIGHT


# --------------------------------------------------------------------------------------------- numba
@numba.njit(cache=True)
def _heap_push(keys, vals, size, key, val):
    i = size
    keys[i] = key
    vals[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if keys[p] <= keys[i]:
            break
        keys[p], keys[i] = keys[i], keys[p]
        vals[p], vals[i] = vals[i], vals[p]
        i = p
    return size + 1


@numba.njit(cache=True)
def _heap_pop(keys, vals, size):
    val = vals[0]
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        best = left
        right = left + 1
        if right < size and keys[right] < keys[left]:
            best = right
        if keys[i] <= keys[best]:
            break
        keys[best], keys[i] = keys[i], keys[best]
        vals[best], vals[i] = vals[i], vals[best]
        i = best
    return val, size


@numba.njit(cache=True)
def _search(free, start, goal, step):
    """A* from flat cell ``start`` to ``goal`` (or plain Dijkstra over every cell when goal < 0).

    Returns (distance, parent) per flat cell; distances are exact for closed cells and inf elsewhere.
    """
    rows, cols = free.shape
    n = rows * cols
    dist = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    keys = np.empty(8 * n + 1)
    vals = np.empty(8 * n + 1, dtype=np.int64)
    gr = goal // cols
    gc = goal % cols
    diag = step * math.sqrt(2.0)
    dist[start] = 0.0
    size = _heap_push(keys, vals, 0, 0.0, start)
    while size > 0:
        cur, size = _heap_pop(keys, vals, size)
        if closed[cur]:
            continue
        closed[cur] = True
        if cur == goal:
            break
        r = cur // cols
        c = cur % cols
        for k in range(8):
            dr = _DR[k]
            dc = _DC[k]
            nr = r + dr
            nc = c + dc
            if nr < 0 or nr >= rows or nc < 0 or nc >= cols or not free[nr, nc]:
                continue
            if dr != 0 and dc != 0:
                if not free[r + dr, c] or not free[r, c + dc]:
                    continue
                cost = diag
            else:
                cost = step
            nxt = nr * cols + nc
            nd = dist[cur] + cost
            if nd < dist[nxt] and not closed[nxt]:
                dist[nxt] = nd
                parent[nxt] = cur
                h = 0.0
                if goal >= 0:
                    ar = abs(nr - gr)
                    ac = abs(nc - gc)
                    h = step * (max(ar, ac) + (math.sqrt(2.0) - 1.0) * min(ar, ac))
                size = _heap_push(keys, vals, size, nd + h, nxt)
    for i in range(n):
        if not closed[i]:
            dist[i] = np.inf
    return dist, parent


@numba.njit(cache=True)
def _label(free):
    """Connected components of free cells under the same moves as ``_search``; -1 for blocked cells."""
    rows, cols = free.shape
    labels = np.full((rows, cols), -1, dtype=np.int64)
    queue = np.empty(rows * cols, dtype=np.int64)
    count = 0
    for r0 in range(rows):
        for c0 in range(cols):
            if not free[r0, c0] or labels[r0, c0] >= 0:
                continue
            labels[r0, c0] = count
            head = 0
            tail = 1
            queue[0] = r0 * cols + c0
            while head < tail:
                cur = queue[head]
                head += 1
                r = cur // cols
                c = cur % cols
                for k in range(8):
                    dr = _DR[k]
                    dc = _DC[k]
                    nr = r + dr
                    nc = c + dc
                    if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                        continue
                    if not free[nr, nc] or labels[nr, nc] >= 0:
                        continue
                    if dr != 0 and dc != 0 and (not free[r + dr, c] or not free[r, c + dc]):
                        continue
                    labels[nr, nc] = count
                    queue[tail] = nr * cols + nc
                    tail += 1
            count += 1
    return labels, count


# ------------------------------------------------------------------------------------------ NavGrid
@numba.njit(cache=True)
def _clear_boxes(free, xs, ys, rects, clearance, limit):
    """Mark blocked, in place, every cell whose centre is closer than ``clearance`` to one of the box
    footprints ``rects`` (N x 4: x0, y0, x1, y1): squared distance below ``limit``, which the caller
    sets to ``clearance**2 - 1e-9``."""
    for k in range(rects.shape[0]):
        x0, y0, x1, y1 = rects[k, 0], rects[k, 1], rects[k, 2], rects[k, 3]
        c0 = np.searchsorted(xs, x0 - clearance, side="left")
        c1 = np.searchsorted(xs, x1 + clearance, side="right")
        r0 = np.searchsorted(ys, y0 - clearance, side="left")
        r1 = np.searchsorted(ys, y1 + clearance, side="right")
        for r in range(r0, r1):
            dy = max(max(y0 - ys[r], ys[r] - y1), 0.0)
            for c in range(c0, c1):
                dx = max(max(x0 - xs[c], xs[c] - x1), 0.0)
                if dy * dy + dx * dx < limit:
                    free[r, c] = False


class NavGrid:
    """Free space of one scene on a square grid; row index follows y, column index follows x.

    ``origin`` is the world (x, y) of the outer corner of cell (0, 0); cell (r, c) covers
    ``[ox + c*res, ox + (c+1)*res) x [oy + r*res, oy + (r+1)*res)``. A world point is free when the
    cell containing it is free.
    """

    def __init__(self, free: np.ndarray, origin: tuple[float, float], resolution: float) -> None:
        # An own, read-only copy: the labels and cached distance fields below describe it for good.
        self.free: np.ndarray = np.array(free, dtype=np.bool_, order="C", copy=True)
        self.free.flags.writeable = False
        self._fields: dict[int, np.ndarray] = {}
        self.origin: tuple[float, float] = (float(origin[0]), float(origin[1]))
        self.resolution: float = float(resolution)
        raw, count = _label(self.free)
        sizes = np.bincount(raw[raw >= 0], minlength=count)
        order = np.argsort(-sizes, kind="stable")  # largest component gets label 0
        relabel = np.empty(count + 1, dtype=np.int64)
        relabel[order] = np.arange(count)
        relabel[count] = -1
        self.labels: np.ndarray = relabel[raw]
        self.component_sizes: np.ndarray = sizes[order]

    @classmethod
    def from_scene(cls, spec: SceneSpec, resolution: float = 0.1, robot_radius: float = 0.2) -> NavGrid:
        problems = []
        if not resolution > 0:
            problems.append(Problem("NavGrid", "resolution", f"must be > 0, got {resolution}"))
        if not robot_radius >= 0:
            problems.append(Problem("NavGrid", "robot_radius", f"must be >= 0, got {robot_radius}"))
        if problems:
            raise ValidationError("invalid navigation grid settings", problems)
        bx0, by0, bx1, by1 = spec.bounds
        cols = max(1, math.ceil((bx1 - bx0) / resolution - 1e-9))
        rows = max(1, math.ceil((by1 - by0) / resolution - 1e-9))
        xs = bx0 + (np.arange(cols) + 0.5) * resolution
        ys = by0 + (np.arange(rows) + 0.5) * resolution
        free = np.zeros((rows, cols), dtype=np.bool_)
        for room in spec.rooms:
            x0, y0, x1, y1 = room.rect
            free |= ((ys >= y0) & (ys <= y1))[:, None] & ((xs >= x0) & (xs <= x1))[None, :]
        blocking = [*wall_boxes(spec), *(b for b in object_boxes(spec) if blocks_navigation(b.z0, b.z1 - b.z0))]
        rects = np.array([(b.x0, b.y0, b.x1, b.y1) for b in blocking], dtype=np.float64).reshape(-1, 4)
        _clear_boxes(free, xs, ys, rects, float(robot_radius), float(robot_radius**2 - 1e-9))
        return cls(free, (bx0, by0), resolution)

    # ---------------------------------------------------------------------------- coordinates
    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape  # type: ignore[return-value]

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing (x, y); may lie outside the grid."""
        return (math.floor((y - self.origin[1]) / self.resolution),
                math.floor((x - self.origin[0]) / self.resolution))

    def cell_to_world(self, row: int, col: int) -> tuple[float, float]:
        """World (x, y) of a cell's centre."""
        res = self.resolution
        return (self.origin[0] + (col + 0.5) * res, self.origin[1] + (row + 0.5) * res)

    def in_grid(self, row: int, col: int) -> bool:
        rows, cols = self.free.shape
        return 0 <= row < rows and 0 <= col < cols

    def is_free(self, x: float, y: float) -> bool:
        row, col = self.world_to_cell(x, y)
        return self.in_grid(row, col) and bool(self.free[row, col])

    # ---------------------------------------------------------------------------- connectivity
    @property
    def num_components(self) -> int:
        return len(self.component_sizes)

    def component_of(self, x: float, y: float) -> int:
        """Label of the connected free region containing (x, y) (0 is the largest), or -1 if not free."""
        row, col = self.world_to_cell(x, y)
        return int(self.labels[row, col]) if self.in_grid(row, col) else -1

    def connected(self, a_xy: tuple[float, float], b_xy: tuple[float, float]) -> bool:
        """True when both points are free and a path joins them."""
        a = self.component_of(*a_xy)
        return a >= 0 and a == self.component_of(*b_xy)

    @property
    def navigable_area_m2(self) -> float:
        """Area of the largest connected free region (not of all free cells): where an agent can roam."""
        if not len(self.component_sizes):
            return 0.0
        return float(self.component_sizes[0]) * self.resolution**2

    @property
    def free_area_m2(self) -> float:
        """Area of all free cells, every component included."""
        return float(self.free.sum()) * self.resolution**2

    def nearest_free(self, x: float, y: float,
                     reachable_from: tuple[float, float] | None = None) -> tuple[float, float]:
        """(x, y) itself when free, else the centre of the nearest free cell (straight-line distance).

        With ``reachable_from`` the answer is restricted to the region connected to that point, and a
        point in another region is snapped too. Raises ``NavigationError`` when no cell qualifies.
        """
        mask = self.free
        if reachable_from is not None:
            comp = self.component_of(*reachable_from)
            if comp < 0:
                raise NavigationError(f"reachable_from ({reachable_from[0]:.2f}, {reachable_from[1]:.2f}) "
                                      "is not on free space")
            if self.component_of(x, y) == comp:
                return (float(x), float(y))
            mask = self.labels == comp
        elif self.is_free(x, y):
            return (float(x), float(y))
        rows, cols = np.nonzero(mask)
        if not len(rows):
            raise NavigationError("the navigation grid has no free cell")
        cx = self.origin[0] + (cols + 0.5) * self.resolution
        cy = self.origin[1] + (rows + 0.5) * self.resolution
        i = int(np.argmin((cx - x) ** 2 + (cy - y) ** 2))
        return (float(cx[i]), float(cy[i]))

    # ---------------------------------------------------------------------------- paths
    def _free_cell(self, x: float, y: float, what: str) -> int:
        row, col = self.world_to_cell(x, y)
        if not (self.in_grid(row, col) and self.free[row, col]):
            raise NavigationError(f"{what} ({x:.3f}, {y:.3f}) is not on free space")
        return row * self.free.shape[1] + col

    def shortest_path(self, start_xy: tuple[float, float], goal_xy: tuple[float, float]) -> np.ndarray:
        """A shortest 8-connected path as an (N, 2) array of world points, N >= 2.

        The first point is ``start_xy``, the last is ``goal_xy``, the ones between are centres of
        successive neighbouring cells. Raises ``NavigationError`` when the start or the goal is not
        free or the goal lies in another region.
        """
        start = self._free_cell(start_xy[0], start_xy[1], "path start")
        goal = self._free_cell(goal_xy[0], goal_xy[1], "path goal")
        cols = self.free.shape[1]
        if self.labels.flat[start] != self.labels.flat[goal]:
            raise NavigationError(f"path goal ({goal_xy[0]:.3f}, {goal_xy[1]:.3f}) is unreachable from "
                                  f"({start_xy[0]:.3f}, {start_xy[1]:.3f})")
        _, parent = _search(self.free, start, goal, self.resolution)
        cells = [goal]
        while cells[-1] != start:
            cells.append(int(parent[cells[-1]]))
        flat = np.array(cells[::-1], dtype=np.int64)
        pts = np.empty((max(2, len(flat)), 2))
        pts[: len(flat), 0] = self.origin[0] + (flat % cols + 0.5) * self.resolution
        pts[: len(flat), 1] = self.origin[1] + (flat // cols + 0.5) * self.resolution
        pts[0] = start_xy
        pts[-1] = goal_xy
        return pts

    def distance_field(self, goal_xy: tuple[float, float]) -> np.ndarray:
        """8-connected geodesic distance (m) from each cell to ``goal_xy``'s cell, inf if unreachable.

        Computed once per goal cell (the grid never changes) and shared: the array is read-only."""
        goal = self._free_cell(goal_xy[0], goal_xy[1], "distance-field goal")
        field = self._fields.get(goal)
        if field is None:
            if len(self._fields) > 16:
                self._fields.clear()
            dist, _ = _search(self.free, goal, -1, self.resolution)
            field = self._fields[goal] = dist.reshape(self.free.shape)
            field.flags.writeable = False
        return field


def path_length(points: np.ndarray) -> float:
    """Length in metres of a polyline given as an (N, 2) array."""
    if len(points) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points, axis=0).T).sum())
