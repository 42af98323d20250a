"""The agent's own 2D map, built only from depth, pose and intrinsics: free, occupied, frontiers, room labels.

Cells are indexed ``[ix, iy]`` with ``ix`` along world x and ``iy`` along world y; ``origin`` is the world
position of the lower-left corner of cell ``(0, 0)``. Nothing here reads simulator ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from coneqsa.errors import Problem, ValidationError
from coneqsa.memo import BoundedMemo
from coneqsa.memory.map_kernels import frontier_kernel, frontier_pieces, view_cells_kernel
from coneqsa.memory.room_segments import SegmentParams, segment_labels, segment_rooms
from coneqsa.types import Observation, Pose, SemanticRecord

__all__ = ["AgentMap", "Frontier", "FrontierSet", "ViewCells"]

_EIGHT = np.ones((3, 3), dtype=bool)
_NO_CELLS = np.zeros((0, 0), dtype=bool)
_NO_CELLS.flags.writeable = False


@dataclass(frozen=True, slots=True)
class Frontier:
    """Free cells that touch unknown space: one piece of a connected frontier cluster.

    ``centroid`` is the world (x, y) of the piece's cell nearest the piece's mean (``cell``), so it is
    always on a free cell; ``size`` counts the piece's cells; ``unexplored_gain`` is the unknown area in
    m² within the map's ``gain_radius_m`` of the centroid.
    """

    centroid: tuple[float, float]
    size: int
    unexplored_gain: float
    cell: tuple[int, int]


@dataclass(frozen=True, slots=True)
class ViewCells:
    """What one view does to a map, whatever the map already holds: the cells it frees (flat indices,
    each once, in the order the view first reaches them), the cells it occupies, and the box (x min,
    x max, y min, y max) holding both (empty: ``(nx, -1, ny, -1)``), and the freed cells near the view's
    pose with their room-vote weights (``AgentMap._vote_weights``). Its arrays are read-only."""

    free: np.ndarray
    occupied: np.ndarray
    bbox: tuple[int, int, int, int]
    votes: tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, slots=True)
class FrontierSet:
    """A map's frontiers (``AgentMap.frontiers``) and their cells: ``cells`` (read-only) covers the grid
    box ``window`` (x start, x stop, y start, y stop); every cell outside it is no frontier."""

    frontiers: tuple[Frontier, ...]
    window: tuple[int, int, int, int]
    cells: np.ndarray


_NO_FRONTIERS = FrontierSet((), (0, 0, 0, 0), _NO_CELLS)


def _disc(radius_cells: int) -> np.ndarray:
    r = np.arange(-radius_cells, radius_cells + 1)
    return (r[:, None] ** 2 + r[None, :] ** 2) <= radius_cells**2


class AgentMap:
    """A 2D occupancy map in the agent's own frame of knowledge, plus a voted room label per cell.

    Points below ``floor_z`` mark free cells, points between ``floor_z`` and ``top_z`` mark occupied
    cells, and each pixel column carves free space up to its closest obstacle (or its farthest floor
    point), unless its lowest pixel sees an obstacle that the image cuts off. The agent's own footprint
    is free. Occupied wins over free. ``explored`` is free or occupied; everything else is unknown.
    """

    def __init__(
        self,
        resolution: float = 0.1,
        size_m: float = 40.0,
        origin: tuple[float, float] | None = None,
        *,
        floor_z: float = 0.1,
        top_z: float = 1.9,
        max_range_m: float | None = None,
        agent_radius_m: float = 0.2,
        min_frontier_cells: int = 4,
        max_hole_m2: float = 1.0,
        gain_radius_m: float = 1.5,
        room_label_radius_m: float = 4.0,
        room_label_scale_m: float = 0.75,
        frontier_split_m: float | None = 2.0,
        segments: SegmentParams | None = None,
    ) -> None:
        problems = []
        if not resolution > 0:
            problems.append(Problem("AgentMap", "resolution", f"must be > 0, got {resolution}"))
        if not size_m > resolution:
            problems.append(Problem("AgentMap", "size_m", f"must exceed the resolution, got {size_m}"))
        if not top_z > floor_z:
            problems.append(Problem("AgentMap", "top_z", f"must exceed floor_z={floor_z}, got {top_z}"))
        if problems:
            raise ValidationError("invalid AgentMap settings", problems)
        self.resolution = float(resolution)
        self.size_m = float(size_m)
        self.shape = (round(size_m / resolution), round(size_m / resolution))
        self.floor_z, self.top_z = float(floor_z), float(top_z)
        self.max_range_m = max_range_m
        self.agent_radius_m = float(agent_radius_m)
        self.min_frontier_cells = int(min_frontier_cells)
        self.max_hole_cells = int(max_hole_m2 / resolution**2)
        self.gain_radius_m = float(gain_radius_m)
        self.room_label_radius_m = float(room_label_radius_m)
        self.room_label_scale_m = float(room_label_scale_m)
        self.frontier_split_m = frontier_split_m
        self.segments = segments if segments is not None else SegmentParams()
        self._fixed_origin = origin
        self._gain_disc = _disc(max(1, round(gain_radius_m / resolution)))
        self._seen_free = np.zeros(self.shape, dtype=bool)
        self._seen_occ = np.zeros(self.shape, dtype=bool)
        # Scratch of the view kernel: which cells the current view has listed already.
        self._stamp = np.zeros(self.shape, dtype=np.int32)
        self._occ_stamp = np.zeros(self.shape, dtype=np.int32)
        self._touched = np.zeros(self.shape[0] * self.shape[1], dtype=np.int64)
        #: Optional ``ViewCells`` by view (content key, pose, camera, origin, settings), shared by the maps
        #: of a process's episodes (see ``integrate``'s ``view_key``); None computes every view afresh.
        self.view_memo: BoundedMemo[ViewCells] | None = None
        #: Optional ``FrontierSet`` by map content, shared likewise: with ``view_memo`` the grids are the
        #: union of the views integrated, so the set of their memo keys names them (see ``_frontiers``).
        self.frontier_memo: BoundedMemo[FrontierSet] | None = None
        self.reset()

    # ----------------------------------------------------------------------------------------- state
    def reset(self) -> None:
        """Forgets everything in place (no reallocation of the grids)."""
        fixed = self._fixed_origin
        self.origin: tuple[float, float] | None
        self.origin = None if fixed is None else (float(fixed[0]), float(fixed[1]))
        self._seen_free.fill(False)
        self._seen_occ.fill(False)
        self._stamp.fill(0)
        self._occ_stamp.fill(0)
        self._stamp_id = 0
        self._last_freed = np.zeros(0, dtype=np.int64)
        self._last_step: int | None = None
        self._room_votes: dict[str, np.ndarray] = {}
        self._room_cells: dict[str, np.ndarray] | None = None
        self._spots: list[tuple[int, int, str]] = []  # the camera cell and room label of every labelled view
        self._segments: tuple[tuple[slice, slice], np.ndarray, tuple[str, ...]] | None = None
        self._frontier_cache: FrontierSet | None = None
        # The memo keys of the views integrated since the reset (None once one had no key): the grids
        # and their box are the union of those views' cells, whatever the order or repetition.
        self._views: frozenset[tuple] | None = frozenset()
        # The smallest box (x min, x max, y min, y max, inclusive) holding every explored cell: every
        # grid-wide question is answered inside it, since nothing outside it is known.
        self._bbox = np.array([self.shape[0], -1, self.shape[1], -1], dtype=np.int64)
        self._room_masks: dict[tuple[str, ...], np.ndarray | None] = {}

    @property
    def free(self) -> np.ndarray:
        return self._seen_free & ~self._seen_occ

    @property
    def occupied(self) -> np.ndarray:
        return self._seen_occ.copy()

    @property
    def explored(self) -> np.ndarray:
        return self._seen_free | self._seen_occ

    @property
    def explored_area_m2(self) -> float:
        w = self._window(0)
        if w is None:
            return 0.0
        return float(np.count_nonzero(self._seen_free[w] | self._seen_occ[w])) * self.resolution**2

    def _window(self, pad: int) -> tuple[slice, slice] | None:
        """The explored cells' bounding box grown by ``pad`` cells and clipped to the grid (None: nothing
        explored yet)."""
        x_min, x_max, y_min, y_max = (int(v) for v in self._bbox)
        if x_max < 0:
            return None
        return (slice(max(0, x_min - pad), min(self.shape[0], x_max + pad + 1)),
                slice(max(0, y_min - pad), min(self.shape[1], y_max + pad + 1)))

    def free_in(self, x0: int, x1: int, y0: int, y1: int) -> np.ndarray:
        """``free[x0:x1, y0:y1]`` without building the whole grid (bounds clipped as slicing does)."""
        return self._seen_free[x0:x1, y0:y1] & ~self._seen_occ[x0:x1, y0:y1]

    def explored_in(self, x0: int, x1: int, y0: int, y1: int) -> np.ndarray:
        """``explored[x0:x1, y0:y1]`` without building the whole grid."""
        return self._seen_free[x0:x1, y0:y1] | self._seen_occ[x0:x1, y0:y1]

    # ------------------------------------------------------------------------------------ coordinates
    def _require_origin(self) -> tuple[float, float]:
        if self.origin is None:
            raise ValidationError(
                "the map has no origin yet",
                [Problem("AgentMap", "origin", "not set: pass origin or integrate an observation first")],
            )
        return self.origin

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """The cell holding world point (x, y); it may lie outside the grid (see ``in_bounds``)."""
        x0, y0 = self._require_origin()
        return math.floor((x - x0) / self.resolution), math.floor((y - y0) / self.resolution)

    def cell_to_world(self, ix: int, iy: int) -> tuple[float, float]:
        """The world (x, y) of a cell's centre."""
        x0, y0 = self._require_origin()
        return x0 + (ix + 0.5) * self.resolution, y0 + (iy + 0.5) * self.resolution

    def in_bounds(self, ix: int, iy: int) -> bool:
        return 0 <= ix < self.shape[0] and 0 <= iy < self.shape[1]

    # ------------------------------------------------------------------------------------ integration
    def integrate(self, obs: Observation, room_label: str | None = None, *, view_key: str | None = None) -> None:
        """Adds one observation; with ``room_label`` also votes that label on the cells it freed nearby.

        ``view_key`` names the depth image by its content (a blob's hash): with a ``view_memo`` the
        cells it touches are computed once per view, origin and settings, whichever map asks."""
        depth = np.asarray(obs.depth)
        if depth.ndim != 2 or depth.shape != (obs.intrinsics.height, obs.intrinsics.width):
            raise ValidationError(
                "depth does not match the intrinsics",
                [Problem(f"step {obs.step}", "depth",
                         f"shape {depth.shape} != (height, width) "
                         f"{(obs.intrinsics.height, obs.intrinsics.width)}")],
            )
        if self.origin is None:
            half = self.size_m / 2.0
            self.origin = (obs.pose.x - half, obs.pose.y - half)
        key = self._view_memo_key(obs, view_key)
        cells = self._view_cells(obs, depth, key)
        self._views = None if key is None or self._views is None else self._views | {key}
        self._seen_free.reshape(-1)[cells.free] = True
        self._seen_occ.reshape(-1)[cells.occupied] = True
        b, (x_lo, x_hi, y_lo, y_hi) = self._bbox, cells.bbox
        b[0], b[1], b[2], b[3] = min(b[0], x_lo), max(b[1], x_hi), min(b[2], y_lo), max(b[3], y_hi)
        self._last_freed = cells.free
        self._last_step = obs.step
        self._frontier_cache = None
        self._room_cells = None
        self._segments = None
        self._room_masks = {}
        if room_label:
            self._vote_room(room_label, obs.pose, cells.votes)

    def _view_memo_key(self, obs: Observation, view_key: str | None) -> tuple | None:
        """Everything a view's ``ViewCells`` depend on (None without a ``view_memo`` or a ``view_key``)."""
        if self.view_memo is None or view_key is None:
            return None
        intr, pose = obs.intrinsics, obs.pose
        max_range = self.max_range_m if self.max_range_m is not None else intr.max_depth_m
        return (view_key, float(pose.x), float(pose.y), float(pose.yaw), float(intr.focal_px),
                float(intr.height_m), float(max_range), self.floor_z, self.top_z, self.resolution,
                self._require_origin(), self.shape, self.agent_radius_m, self.room_label_radius_m,
                self.room_label_scale_m)

    def _view_cells(self, obs: Observation, depth: np.ndarray, key: tuple | None) -> ViewCells:
        """The cells ``obs`` touches (``ViewCells``), from the memo when it has them (``key``: its
        ``_view_memo_key``)."""
        intr, pose, origin = obs.intrinsics, obs.pose, self._require_origin()
        max_range = self.max_range_m if self.max_range_m is not None else intr.max_depth_m
        memo = self.view_memo if key is not None else None
        if memo is not None:
            hit = memo.get(key)
            if hit is not None:
                return hit
        self._stamp_id += 1
        occ = np.empty(depth.size, dtype=np.int64)
        bbox = np.array([self.shape[0], -1, self.shape[1], -1], dtype=np.int64)
        n_free, n_occ = view_cells_kernel(
            depth.astype(np.float32, copy=False), float(pose.x), float(pose.y), float(pose.yaw),
            float(intr.focal_px), float(intr.height_m), float(max_range), self.floor_z, self.top_z,
            self.resolution, origin[0], origin[1], self.agent_radius_m, self.shape[0], self.shape[1],
            self._stamp, self._stamp_id, self._occ_stamp, self._touched, occ, bbox,
        )
        free, occupied = self._touched[:n_free].copy(), occ[:n_occ].copy()
        near, weights = self._vote_weights(free, pose)
        for a in (free, occupied, near, weights):
            a.flags.writeable = False
        cells = ViewCells(free, occupied, (int(bbox[0]), int(bbox[1]), int(bbox[2]), int(bbox[3])), (near, weights))
        if memo is not None:
            memo.put(key, cells)
        return cells

    def label_rooms(self, record: SemanticRecord) -> None:
        """Votes ``record.room`` on the cells freed by the most recent ``integrate`` (same step)."""
        if self._last_step is None or record.step != self._last_step:
            raise ValidationError(
                "room label for an observation that was not the last one integrated",
                [Problem("AgentMap.label_rooms", "record.step",
                         f"{record.step} != last integrated step {self._last_step}")],
            )
        if record.room:
            self._vote_room(record.room, record.pose)

    def _vote_weights(self, cells: np.ndarray, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """The cells of ``cells`` within ``room_label_radius_m`` of ``pose`` and their vote weights.

        A vote fades with distance from the agent, so a room seen through a door from outside is
        outvoted as soon as the agent has stood inside it."""
        ix, iy = np.divmod(cells, self.shape[1])
        x0, y0 = self._require_origin()
        res = self.resolution
        dist = np.hypot(x0 + (ix + 0.5) * res - pose.x, y0 + (iy + 0.5) * res - pose.y)
        near = dist <= self.room_label_radius_m
        return cells[near], np.exp(-dist[near] / self.room_label_scale_m).astype(np.float32)

    def _vote_room(self, label: str, pose: Pose, weights: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Votes ``label`` on the cells last freed (``weights``: their ``_vote_weights`` from ``pose``)."""
        near, w = weights if weights is not None else self._vote_weights(self._last_freed, pose)
        votes = self._room_votes.get(label)
        if votes is None:
            votes = self._room_votes[label] = np.zeros(self.shape, dtype=np.float32)
        votes.reshape(-1)[near] += w
        ix, iy = self.world_to_cell(pose.x, pose.y)
        self._spots.append((ix, iy, label))
        self._room_cells = None
        self._segments = None
        self._room_masks = {}

    def view_cells(self) -> np.ndarray:
        """The map cells the camera stood on for every labelled view so far, as a (k, 2) array."""
        if not self._spots:
            return np.zeros((0, 2), dtype=np.int64)
        return np.array([(ix, iy) for ix, iy, _ in self._spots], dtype=np.int64)

    # ---------------------------------------------------------------------------------------- rooms
    def rooms_seen(self) -> set[str]:
        return set(self._room_votes)

    def room_cells(self, label: str) -> np.ndarray:
        """Free cells of room ``label``: those of the segments (``room_segments``) whose views inside gave
        ``label`` most often, and, outside every segment somebody stood in, those whose most-voted room is
        ``label`` (a tie counts for every tied label).

        A vote is ``exp(-distance / room_label_scale_m)`` from each view labelled ``label`` that freed
        the cell within ``room_label_radius_m`` of the agent."""
        full = np.zeros(self.shape, dtype=bool)
        cells = self._room_cells_map().get(label)
        if cells is not None:
            full[self._window(0)] = cells
        return full

    def _segment_grid(self) -> tuple[tuple[slice, slice], np.ndarray, tuple[str, ...]] | None:
        """The room segments of the explored box as a grid of indices into the sorted labels (-1: no
        labelled segment), with the box and the labels; cached until the map changes."""
        if self._segments is None and self._room_votes:
            w = self._window(0)
            if w is not None:
                free = self.free_in(w[0].start, w[0].stop, w[1].start, w[1].stop)
                seg, n = segment_rooms(free, self._seen_occ[w], self.resolution, self.segments)
                spots = [(ix - w[0].start, iy - w[1].start, lab) for ix, iy, lab in self._spots]
                labels = tuple(sorted(self._room_votes))
                index = {lab: i for i, lab in enumerate(labels)}
                named = segment_labels(seg, n, spots, self.segments.majority)[1:]
                lut = np.array([-1] + [index[lab] if lab is not None else -1 for lab in named], dtype=np.int16)
                grid = lut[seg]
                grid.flags.writeable = False
                self._segments = (w, grid, labels)
        return self._segments

    def room_grid(self) -> tuple[tuple[int, int], np.ndarray, tuple[str, ...]] | None:
        """The labelled room segments for others to read: the grid cell of the explored box's corner, the
        box's grid of indices into ``labels`` (-1: none; read-only) and the labels. None before any label."""
        found = self._segment_grid()
        if found is None:
            return None
        w, grid, labels = found
        return (w[0].start, w[1].start), grid, labels

    def _room_cells_map(self) -> dict[str, np.ndarray]:
        """Every label's ``room_cells`` inside the explored box (``_window(0)``: votes fall on freed cells
        only, so there are none outside it); shared arrays, callers copy."""
        if self._room_cells is None:
            self._room_cells = {}
            w = self._window(0)
            found = self._segment_grid()
            if self._room_votes and w is not None and found is not None:
                _, grid, labels = found
                best = self._room_votes[labels[0]][w].copy()
                for k in labels[1:]:
                    np.maximum(best, self._room_votes[k][w], out=best)
                free = self.free_in(w[0].start, w[0].stop, w[1].start, w[1].stop)
                unsegmented = grid < 0
                for i, k in enumerate(labels):
                    v = self._room_votes[k][w]
                    self._room_cells[k] = free & ((grid == i) | (unsegmented & (v > 0) & (v >= best)))
        return self._room_cells

    def room_areas_m2(self) -> dict[str, float]:
        """The free area (m²) whose most-voted room is each label: how much of a room the map has seen."""
        cell = self.resolution * self.resolution
        return {k: float(np.count_nonzero(v)) * cell for k, v in sorted(self._room_cells_map().items())}

    def room_mask(self, labels: tuple[str, ...]) -> np.ndarray | None:
        """The union of ``room_cells`` over ``labels`` (free cells), or None when it is empty; cached until
        the map changes, and read-only (it is shared)."""
        if labels not in self._room_masks:
            cells_map = self._room_cells_map()
            w = self._window(0)
            out = None
            if w is not None:
                part = np.zeros((w[0].stop - w[0].start, w[1].stop - w[1].start), dtype=bool)
                for lab in labels:
                    cells = cells_map.get(lab)
                    if cells is not None:
                        part |= cells
                if part.any():
                    out = np.zeros(self.shape, dtype=bool)
                    out[w] = part
                    out.flags.writeable = False
            self._room_masks[labels] = out
        return self._room_masks[labels]

    def room_explored(self, label: str) -> bool:
        """True when the room has labelled cells and no frontier cell lies within one cell of them."""
        cells = self.room_cells(label)
        if not cells.any():
            return False
        return not bool((ndimage.binary_dilation(cells, structure=_EIGHT) & self._frontier_mask()).any())

    def room_at(self, x: float, y: float) -> str | None:
        """The room of the cell holding (x, y): its labelled segment's, else its most-voted label, else None."""
        return self.rooms_at(np.array([[x, y]], dtype=np.float64))[0]

    def rooms_at(self, points: np.ndarray) -> list[str | None]:
        """``room_at`` for many (x, y) points at once (N x 2)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if not self._room_votes or pts.size == 0:
            return [None] * len(pts)
        ox, oy = self._require_origin()
        ix = np.floor((pts[:, 0] - ox) / self.resolution).astype(np.int64)
        iy = np.floor((pts[:, 1] - oy) / self.resolution).astype(np.int64)
        inside = (ix >= 0) & (ix < self.shape[0]) & (iy >= 0) & (iy < self.shape[1])
        labels = sorted(self._room_votes)
        votes = np.zeros((len(labels), len(pts)), dtype=np.float64)
        cx, cy = np.where(inside, ix, 0), np.where(inside, iy, 0)
        for k, lab in enumerate(labels):
            votes[k] = self._room_votes[lab][cx, cy]
        best = np.argmax(votes, axis=0)
        ok = inside & (votes.max(axis=0) > 0.0)
        found = self._segment_grid()
        if found is not None:
            w, grid, _ = found
            gx, gy = cx - w[0].start, cy - w[1].start
            in_box = inside & (gx >= 0) & (gx < grid.shape[0]) & (gy >= 0) & (gy < grid.shape[1])
            seg = np.full(len(pts), -1, dtype=np.int64)
            seg[in_box] = grid[gx[in_box], gy[in_box]]
            best = np.where(seg >= 0, seg, best)
            ok = ok | (seg >= 0)
        return [labels[b] if o else None for b, o in zip(best.tolist(), ok.tolist(), strict=True)]

    # ------------------------------------------------------------------------------------ frontiers
    def frontiers(self) -> list[Frontier]:
        """Frontier pieces of at least ``min_frontier_cells`` cells, largest first then by cell.

        Clusters (8-connected) smaller than ``min_frontier_cells`` are dropped; the rest are cut into
        pieces by a ``frontier_split_m`` tile grid, each piece one Frontier.
        """
        return list(self._frontiers().frontiers)

    def frontier_cells(self) -> np.ndarray:
        """The cells of the kept frontier clusters as a bool grid."""
        return self._frontier_mask()

    def _frontier_mask(self) -> np.ndarray:
        found = self._frontiers()
        x0, x1, y0, y1 = found.window
        mask = np.zeros(self.shape, dtype=bool)
        mask[x0:x1, y0:y1] = found.cells
        return mask

    def _frontiers(self) -> FrontierSet:
        """The map's ``FrontierSet``: cached until the map changes, and kept in ``frontier_memo`` by the
        frontier settings and the views integrated (other maps of the process that integrated the same
        views, in any order, hold the same grids)."""
        if self._frontier_cache is None:
            memo, key = self.frontier_memo, None
            if memo is not None and self._views is not None:
                key = (self._views, self.max_hole_cells, self.min_frontier_cells, self.gain_radius_m,
                       self.frontier_split_m)
                self._frontier_cache = memo.get(key)
            if self._frontier_cache is None:
                self._frontier_cache = self._compute_frontiers()
                if key is not None:
                    memo.put(key, self._frontier_cache)  # type: ignore[union-attr]
        return self._frontier_cache

    def _compute_frontiers(self) -> FrontierSet:
        r = self._gain_disc.shape[0] // 2
        window = self._window(r + 2)
        if window is None:
            return _NO_FRONTIERS
        x_lo, y_lo = window[0].start, window[1].start
        # Small unknown pockets enclosed by seen space (gaps between far floor samples, the inside of
        # furniture, the gap behind it) cannot be seen into and are not worth a visit.
        unknown, kept, cx, cy, cluster = frontier_kernel(
            self._seen_free, self._seen_occ, x_lo, window[0].stop, y_lo, window[1].stop,
            self.max_hole_cells, self.min_frontier_cells)
        kept.flags.writeable = False
        box = (x_lo, window[0].stop, y_lo, window[1].stop)
        if cx.size == 0:
            return FrontierSet((), box, kept)
        # Long clusters are cut along a tile grid so that each piece has a nearby, reachable centroid.
        tile = max(1, round(self.frontier_split_m / self.resolution)) if self.frontier_split_m else 1 << 20
        pieces = frontier_pieces(unknown, cx, cy, cluster, x_lo, y_lo, tile, self.shape[1] // tile + 1,
                                 self._gain_disc, self.min_frontier_cells)
        # Largest first, then by cell (cells are distinct); world points and gains computed as
        # ``cell_to_world`` and ``n * resolution**2`` compute them, one array operation each.
        ix, iy, size, n_unknown = pieces[np.lexsort((pieces[:, 1], pieces[:, 0], -pieces[:, 2]))].T
        x0, y0 = self._require_origin()
        res = self.resolution
        out = tuple(Frontier(centroid=(wx, wy), size=n, unexplored_gain=g, cell=(i, j))
               for i, j, n, wx, wy, g in zip(ix.tolist(), iy.tolist(), size.tolist(),
                                             (x0 + (ix + 0.5) * res).tolist(), (y0 + (iy + 0.5) * res).tolist(),
                                             (n_unknown * res**2).tolist(), strict=True))
        return FrontierSet(out, box, kept)
