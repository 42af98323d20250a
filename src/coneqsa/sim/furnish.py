"""Placing one room's objects: floor pieces, arranged groups, surface, wall and ceiling objects.

Floor objects never overlap, keep the floor in front of every door clear (``door_clearance`` deep,
``door_radius`` round its centre) and leave the room's free floor in one piece reachable from its doors
(checked on a grid of ``nav_cell`` for a robot of ``robot_radius``); arranged groups keep together
(chairs round the dining table, nightstands beside the bed, coffee table before the sofa, office chair
at the desk). Surface objects stand inside the footprint of a support of an allowed category, wall
objects hang on a wall outside every door opening (windows and exterior doors on an outside wall),
ceiling objects stay below the ceiling; the floor ("cover") is a slab over the room and a wall ("lining")
a thin slab over the room's longest stretch of wall without a door, clear of the floor so that it blocks
no path; both are placed last and collide with nothing. Lengths are
rounded to centimetres so that ``dump_scene`` round-trips byte for byte. What a room holds is decided
before (``coneqsa.sim.placement``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy import ndimage

from coneqsa.catalog import Category, Vocabulary, builtin_vocabulary
from coneqsa.sim.boxes import (
    OPPOSITE,
    Box,
    Wall,
    against,
    ceil2,
    floor2,
    inside,
    overlap_2d,
    overlap_3d,
    point_rect_distance,
    r2,
)
from coneqsa.sim.geometry import cut_span
from coneqsa.sim.scenegen_config import TOL, Rect, SceneGenConfig
from coneqsa.sim.spec import DoorSpec, ObjectSpec, RoomSpec

__all__ = ["Furnisher"]


#: Floor categories placed free-standing near the room centre rather than against a wall.
_CENTRED = frozenset({"dining table", "rug", "coffee table"})
#: Chance that an object standing against a wall is pushed to the end of its free stretch of wall
#: (into a corner or up to a neighbour); other big objects 0.15, small ones ``_SMALL_CORNER_P``.
_CORNER_P: dict[str, float] = {
    "shower": 0.9, "bathtub": 0.8, "toilet": 0.5, "sink": 0.6, "refrigerator": 0.6, "kitchen counter": 0.8,
    "stove": 0.6, "oven": 0.7, "dishwasher": 0.7, "cabinet": 0.5, "washing machine": 0.6, "dryer": 0.7,
    "wardrobe": 0.5, "bookshelf": 0.4,
}
_SMALL_CORNER_P = 0.4
#: Objects no taller than this are driven over (rugs), as the navigation grid does.
_FLAT = 0.05
#: Surface objects keep this far inside their support's edges.
_SUPPORT_MARGIN = 0.02



class Furnisher:
    """Places one room's objects; holds what is placed so far and the room's navigation raster.

    ``counters`` (category -> last number used) is shared by the rooms of a house so ids are unique.
    """

    def __init__(self, rng: np.random.Generator, cfg: SceneGenConfig, room: RoomSpec, doors: list[DoorSpec],
                 house: Rect, counters: dict[str, int], inventory: Sequence[Category],
                 vocabulary: Vocabulary | None = None) -> None:
        self.rng, self.cfg, self.room, self.doors, self.house = rng, cfg, room, doors, house
        self.vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
        self.inventory = tuple(inventory)
        self.counters = counters
        self.placed: list[tuple[str, Box]] = []
        x0, y0, x1, y1 = self.room.rect
        c = self.cfg.nav_cell
        self.gap = self.cfg.wall_thickness / 2
        self.inflate = self.cfg.robot_radius + self.cfg.nav_margin
        self.xs = x0 + (np.arange(max(1, math.ceil((x1 - x0) / c - 1e-9))) + 0.5) * c
        self.ys = y0 + (np.arange(max(1, math.ceil((y1 - y0) / c - 1e-9))) + 0.5) * c
        self.walls = self._walls()
        self.blocked = np.zeros((len(self.ys), len(self.xs)), dtype=bool)
        for w in self.walls:  # wall boxes wall_thickness thick, centred on the edge, doors cut out
            for a, b in cut_span((w.lo, w.hi), w.openings):
                self.blocked |= self._near(self._wall_rect(w.side, a, b), self.inflate)
        self.seeds = [self._seed_cell(d) for d in self.doors]
        self.door_zones = [self._door_zone(w.side, lo, hi) for w in self.walls for lo, hi in w.openings]
        self.cover = 0.0
        self.cover_limit = cfg.max_floor_cover
        self.shrink = False
        self.surfaces: list[tuple[str, Box]] = []  # floor and wall slabs: seen, never in the way

    # ---------------------------------------------------------------------------- geometry
    def _walls(self) -> list[Wall]:
        x0, y0, x1, y1 = self.room.rect
        hx0, hy0, hx1, hy1 = self.house
        lines = ((y0, x0, x1, abs(y0 - hy0) < TOL), (y1, x0, x1, abs(y1 - hy1) < TOL),
                 (x0, y0, y1, abs(x0 - hx0) < TOL), (x1, y0, y1, abs(x1 - hx1) < TOL))
        out = []
        for side, (c, lo, hi, ext) in enumerate(lines):
            openings = []
            for d in self.doors:
                across, along = (d.center[1], d.center[0]) if side < 2 else d.center
                if abs(across - c) < TOL and lo - TOL <= along <= hi + TOL:
                    openings.append((along - d.width / 2, along + d.width / 2))
            out.append(Wall(side, lo, hi, ext, tuple(sorted(openings))))
        return out

    def _wall_rect(self, side: int, a: float, b: float) -> Rect:
        x0, y0, x1, y1 = self.room.rect
        g = self.gap
        if side < 2:
            y = (y0, y1)[side]
            return (a, y - g, b, y + g)
        x = (x0, x1)[side - 2]
        return (x - g, a, x + g, b)

    def _near(self, r: Rect, dist: float) -> np.ndarray:
        """Cells whose centre is closer than ``dist`` to rectangle ``r`` (the test NavGrid makes)."""
        dx = np.maximum(np.maximum(r[0] - self.xs, self.xs - r[2]), 0.0)
        dy = np.maximum(np.maximum(r[1] - self.ys, self.ys - r[3]), 0.0)
        return dy[:, None] ** 2 + dx[None, :] ** 2 < dist**2 - 1e-9

    def _door_zone(self, side: int, lo: float, hi: float) -> Rect:
        """The floor kept clear in front of a door opening ``lo..hi`` in wall ``side``."""
        x0, y0, x1, y1 = self.room.rect
        a, b, c = lo - 0.1, hi + 0.1, self.cfg.door_clearance
        return ((a, y0, b, y0 + c), (a, y1 - c, b, y1), (x0, a, x0 + c, b), (x1 - c, a, x1, b))[side]

    def _seed_cell(self, door: DoorSpec) -> tuple[int, int]:
        col = int(np.argmin(np.abs(self.xs - np.clip(door.center[0], self.xs[0], self.xs[-1]))))
        row = int(np.argmin(np.abs(self.ys - np.clip(door.center[1], self.ys[0], self.ys[-1]))))
        return row, col

    # ---------------------------------------------------------------------------- checks
    def _fits(self, boxes: Sequence[Box]) -> bool:
        """Candidate floor boxes lie inside the room, clear of each other, of placed floor objects and
        of the doors, under the cover limit."""
        rect = self.room.rect
        floor = [b for _, b in self.placed if b.elevation == 0.0]
        area = self.cover
        for i, b in enumerate(boxes):
            r = b.rect
            if not inside(r, rect, self.gap):
                return False
            if any(overlap_2d(r, o.rect) for o in floor) or any(overlap_2d(r, o.rect) for o in boxes[:i]):
                return False
            if any(point_rect_distance(*d.center, r) < self.cfg.door_radius for d in self.doors):
                return False
            if any(overlap_2d(r, z) for z in self.door_zones):
                return False
            area += b.sx * b.sy
        return area <= self.cover_limit * self.room.area + TOL

    def _navigable(self, boxes: Sequence[Box]) -> bool:
        """With ``boxes`` added, the room's free floor stays in one piece that reaches every door."""
        blocked = self.blocked.copy()
        for b in boxes:
            if b.height > _FLAT:
                blocked |= self._near(b.rect, self.inflate)
        return self._connected(~blocked)

    def _connected(self, free: np.ndarray) -> bool:
        if not all(free[s] for s in self.seeds):
            return False
        _, n = ndimage.label(free)
        return n == 1

    def _clear_3d(self, box: Box, support: str | None = None) -> bool:
        return all(oid == support or not overlap_3d(box, o) for oid, o in self.placed)

    def _accept(self, boxes: Sequence[Box]) -> list[str]:
        ids = []
        for b in boxes:
            n = self.counters.get(b.category, 0) + 1
            self.counters[b.category] = n
            oid = f"{b.category.replace(' ', '_')}_{n}"
            self.placed.append((oid, b))
            ids.append(oid)
            if b.elevation == 0.0:
                self.cover += b.sx * b.sy
                if b.height > _FLAT:
                    self.blocked |= self._near(b.rect, self.inflate)
        return ids

    # ---------------------------------------------------------------------------- candidates
    def _size(self, cat: Category) -> tuple[float, float, float]:
        """(along, depth, height) jittered by up to ``size_jitter`` (never up while ``shrink``), rounded
        to centimetres."""
        j = self.cfg.size_jitter
        hi = 1.0 if self.shrink else 1 + j
        a, d, h = (max(0.01, r2(v * self.rng.uniform(1 - j, hi))) for v in cat.size)
        return a, d, h

    def _perp_along(self, side: int, r: Rect) -> tuple[float, float, float, float]:
        """Rectangle ``r`` seen from wall ``side``: (distance range from the wall, extent along it)."""
        x0, y0, x1, y1 = self.room.rect
        if side == 0:
            return r[1] - y0, r[3] - y0, r[0], r[2]
        if side == 1:
            return y1 - r[3], y1 - r[1], r[0], r[2]
        if side == 2:
            return r[0] - x0, r[2] - x0, r[1], r[3]
        return x1 - r[2], x1 - r[0], r[1], r[3]

    def _free_spans(self, wall: Wall, along: float, depth: float) -> list[tuple[float, float]]:
        """Centre positions along ``wall`` where an ``along`` x ``depth`` box against it overlaps no floor
        object and keeps the doors clear (the navigability check comes later)."""
        lo, hi = wall.lo + self.gap + along / 2, wall.hi - self.gap - along / 2
        near, far = self.gap, self.gap + depth
        room_depth = self._perp_along(wall.side, self.room.rect)[1]
        if hi < lo or far + self.gap > room_depth + TOL:
            return []
        holes = []
        for r in [o.rect for _, o in self.placed if o.elevation == 0.0] + self.door_zones:
            p0, p1, a0, a1 = self._perp_along(wall.side, r)
            if min(p1, far) - max(p0, near) > TOL:
                holes.append((a0 - along / 2 - 0.01, a1 + along / 2 + 0.01))
        clear = self.cfg.door_radius
        for d in self.doors:
            q, _, p, _ = self._perp_along(wall.side, (*d.center, *d.center))
            dp = max(0.0, near - q, q - far)
            if dp < clear:
                half = along / 2 + math.sqrt(clear**2 - dp**2) + 0.01
                holes.append((p - half, p + half))
        spans = cut_span((lo, hi), sorted(holes), keep_points=True)
        return [(ceil2(a), floor2(b)) for a, b in spans if floor2(b) >= ceil2(a)]

    def _wall_spans(self, along: float, depth: float) -> list[tuple[Wall, float, float]]:
        """Every free stretch of centre positions, on every wall, for a box standing against it."""
        return [(w, a, b) for w in self.walls for a, b in self._free_spans(w, along, depth)]

    def _wall_spot(self, spans: list[tuple[Wall, float, float]], corner_p: float) -> tuple[Wall, float]:
        """A wall and a centre position on it drawn from ``spans`` (not empty), longer stretches likelier.

        With ``corner_p`` the box is pushed to the end of a free stretch: into a corner or up against
        a neighbour, as kitchen units and cupboards stand in a row."""
        weights = np.array([b - a + 0.05 for _, a, b in spans])
        wall, a, b = spans[int(self.rng.choice(len(spans), p=weights / weights.sum()))]
        if self.rng.random() < corner_p:
            return wall, (a if self.rng.random() < 0.5 else b)
        return wall, min(max(r2(self.rng.uniform(a, b)), a), b)

    def _along(self, lo: float, hi: float, along: float) -> float | None:
        """A centre position, to the centimetre, for an object ``along`` long on the stretch ``lo..hi``
        of a wall, clear of the walls at both ends; None when it does not fit."""
        lo, hi = ceil2(lo + self.gap + along / 2), floor2(hi - self.gap - along / 2)
        if hi < lo:
            return None
        return min(max(r2(self.rng.uniform(lo, hi)), lo), hi)

    def _box(self, cat: str, cx: float, cy: float, sx: float, sy: float, h: float, elevation: float = 0.0,
             on: str | None = None, group: str | None = None) -> Box:
        return Box(cat, r2(cx), r2(cy), sx, sy, h, elevation, on, group)

    def _wall_box(self, cat: str, wall: Wall, t: float, offset: float, size: tuple[float, float, float],
                  elevation: float = 0.0, group: str | None = None) -> Box:
        """A box of ``size`` (along, depth, height), its back ``offset`` from ``wall``, centred at ``t``."""
        cx, cy, sx, sy = against(self.room.rect, wall.side, t, offset, size[0], size[1])
        return self._box(cat, cx, cy, sx, sy, size[2], elevation=elevation, group=group)

    def _try(self, make: Callable[[], list[Box] | None]) -> list[str] | None:
        """Candidates from ``make`` until one fits and keeps the room navigable, which is placed.

        Gives up after ``placement_tries`` candidates that fit but block the floor, or eight times as
        many that do not fit (those are cheap to reject)."""
        tries = self.cfg.placement_tries
        blocking = 0
        for _ in range(8 * tries):
            boxes = make()
            if not boxes or not self._fits(boxes):
                continue
            if self._navigable(boxes):
                return self._accept(boxes)
            blocking += 1
            if blocking >= tries:
                break
        return None

    # ---------------------------------------------------------------------------- floor objects
    def _against_wall(self, cat: Category) -> bool:
        size = self._size(cat)
        corner_p = _CORNER_P.get(cat.name, _SMALL_CORNER_P if size[0] * size[1] < 0.3 else 0.15)
        spans = self._wall_spans(size[0], size[1])
        if not spans or not self._room_for(size[0] * size[1]):
            return False

        def make() -> list[Box] | None:
            wall, t = self._wall_spot(spans, corner_p)
            return [self._wall_box(cat.name, wall, t, self.gap, size)]

        return self._try(make) is not None

    def _room_for(self, area: float) -> bool:
        return self.cover + area <= self.cover_limit * self.room.area + TOL

    def _centred(self, cat: Category) -> bool:
        """A free-standing object near the middle, its long side mostly along the room's."""
        a, d, h = self._size(cat)
        x0, y0, x1, y1 = self.room.rect
        long_x = (x1 - x0) >= (y1 - y0)

        def make() -> list[Box] | None:
            sx, sy = (a, d) if long_x == (self.rng.random() < 0.85) else (d, a)
            cx = self._spread(x0, x1, sx / 2 + self.gap)
            cy = self._spread(y0, y1, sy / 2 + self.gap)
            return None if cx is None or cy is None else [self._box(cat.name, cx, cy, sx, sy, h)]

        return self._try(make) is not None

    def _spread(self, lo: float, hi: float, half: float) -> float | None:
        """A coordinate near the middle of ``lo..hi`` leaving ``half`` to each end."""
        slack = (hi - lo) / 2 - half
        if slack < 0:
            return None
        return (lo + hi) / 2 + float(self.rng.uniform(-1, 1)) * slack * 0.9

    def _dining(self, table: Category, chairs: list[Category], alone: bool) -> list[Category]:
        """Dining table near the middle with as many of ``chairs`` round it as fit; chairs that find no
        seat are left out of the house (a spare chair against the wall would belong to no group), so
        nothing is returned for later placement. Unless ``alone``, a table that cannot have two chairs
        is left out too (a kitchen table squeezed in without chairs would look odd)."""
        x0, y0, x1, y1 = self.room.rect
        tsize = self._size(table)
        csize = self._size(chairs[0]) if chairs else (0.0, 0.0, 0.0)
        long_x = (x1 - x0) >= (y1 - y0)
        gap = r2(self.rng.uniform(0.04, 0.12))
        chair = chairs[0].name if chairs else ""
        for k in range(len(chairs), -1 if alone else min(1, len(chairs) - 1), -1):
            def make(k: int = k) -> list[Box] | None:
                return self._dining_set(table.name, tsize, chair, csize, k, gap, long_x)

            if self._try(make) is not None:
                break
        return []

    def _dining_set(self, table: str, tsize: tuple[float, float, float], chair: str,
                    csize: tuple[float, float, float], k: int, gap: float, long_x: bool) -> list[Box] | None:
        """A table and ``k`` chairs ``gap`` from its edges: on the long sides first, then at the ends."""
        ta, td, th = tsize
        cs, ch = max(csize[0], csize[1]), csize[2]
        n_end = 2 if k >= 6 else 1 if k in (3, 5) else 0
        n_side = k - n_end
        us = [0.0] if n_side <= 2 else [-ta / 4, ta / 4]
        if len(us) == 2 and ta / 2 < cs + 0.02:
            return None
        ends = [-1, 1] if n_end == 2 else [int(self.rng.choice([-1, 1]))] if n_end == 1 else []
        lx = (self.rng.random() < 0.9) == long_x
        half_u = ta / 2 + (gap + cs if ends else 0.0)
        half_v = td / 2 + (gap + cs if n_side else 0.0)
        hx, hy = (half_u, half_v) if lx else (half_v, half_u)
        x0, y0, x1, y1 = self.room.rect
        cx, cy = self._spread(x0, x1, hx + self.gap), self._spread(y0, y1, hy + self.gap)
        if cx is None or cy is None:
            return None
        cx, cy = r2(cx), r2(cy)

        def put(cat: str, u: float, v: float, a: float, b: float, h: float, group: str | None = None) -> Box:
            if lx:
                return self._box(cat, cx + u, cy + v, a, b, h, group=group)
            return self._box(cat, cx + v, cy + u, b, a, h, group=group)

        group = f"dining_table_{self.counters.get(table, 0) + 1}"
        seats = [(u, s * (td / 2 + gap + cs / 2)) for s in (-1, 1) for u in us][:n_side]
        seats += [(s * (ta / 2 + gap + cs / 2), 0.0) for s in ends]
        return [put(table, 0.0, 0.0, ta, td, th)] + [put(chair, u, v, cs, cs, ch, group) for u, v in seats]

    def _anchored(self, anchor: Category, satellites: list[tuple[Category, str]]) -> list[Category]:
        """An object against a wall with satellites arranged relative to it; returns those left over.

        ``beside`` satellites stand against the same wall next to the anchor (nightstands), ``front``
        ones before it (coffee table, office chair), ``facing`` ones against the opposite wall (TV stand).
        """
        size = self._size(anchor)
        sat_sizes = [self._size(c) for c, _ in satellites]
        gap_front = {"coffee table": 0.4, "office chair": 0.08}
        group = f"{anchor.name.replace(' ', '_')}_{self.counters.get(anchor.name, 0) + 1}"
        beside_sides = list(self.rng.permutation([-1, 1]))
        spans = self._wall_spans(size[0], size[1])
        if not spans:
            return [c for c, _ in satellites]

        def make(members: list[int]) -> Callable[[], list[Box] | None]:
            def inner() -> list[Box] | None:
                wall, t = self._wall_spot(spans, 0.1)
                boxes = [self._wall_box(anchor.name, wall, t, self.gap, size)]
                n_beside = 0
                for i in members:
                    cat, how = satellites[i]
                    a, d, h = sat_sizes[i]
                    if how == "beside":
                        side = beside_sides[n_beside % 2]
                        n_beside += 1
                        ts = t + side * (size[0] / 2 + 0.04 + a / 2)
                        boxes.append(self._wall_box(cat.name, wall, ts, self.gap, (a, d, h), group=group))
                    elif how == "front":
                        off = self.gap + size[1] + gap_front.get(cat.name, 0.1)
                        boxes.append(self._wall_box(cat.name, wall, t, off, (a, d, h), group=group))
                    else:
                        opposite = self.walls[OPPOSITE[wall.side]]
                        boxes.append(self._wall_box(cat.name, opposite, t, self.gap, (a, d, h)))
                return boxes
            return inner

        for n in range(len(satellites), -1, -1):
            if self._try(make(list(range(n)))) is not None:
                return [c for c, _ in satellites[n:]]
        return [c for c, _ in satellites]

    # ---------------------------------------------------------------------------- other placements
    def _on_support(self, cat: Category) -> bool:
        supports = [(oid, b) for oid, b in self.placed if b.category in cat.on and b.on is None]
        if not supports:
            return False
        a, d, h = self._size(cat)
        m = _SUPPORT_MARGIN
        for _ in range(self.cfg.placement_tries):
            sid, s = supports[int(self.rng.integers(len(supports)))]
            sx, sy = (a, d) if s.sx >= s.sy else (d, a)
            if sx > s.sx - 2 * m or sy > s.sy - 2 * m:
                sx, sy = sy, sx
                if sx > s.sx - 2 * m or sy > s.sy - 2 * m:
                    continue
            x0, y0, x1, y1 = s.rect
            cx = self.rng.uniform(x0 + m + sx / 2, max(x0 + m + sx / 2, x1 - m - sx / 2))
            cy = self.rng.uniform(y0 + m + sy / 2, max(y0 + m + sy / 2, y1 - m - sy / 2))
            box = self._box(cat.name, cx, cy, sx, sy, h, elevation=r2(s.top), on=sid)
            if (inside(box.rect, s.rect) and box.top <= self.cfg.wall_height + TOL
                    and self._clear_3d(box, support=sid)):
                self._accept([box])
                return True
        return False

    def _on_wall(self, cat: Category) -> bool:
        a, d, h = self._size(cat)
        elevation = r2(max(0.0, min(cat.elevation, self.cfg.wall_height - h)))
        pad = self.cfg.door_radius if elevation < _FLAT else 0.1  # a door leaf at floor level keeps doors clear
        spans = []
        for w in self.walls:
            if (cat.name == "window" or cat.extra.get("exterior") == "yes") and not w.exterior:
                continue
            holes = [(lo - pad, hi + pad) for lo, hi in w.openings]
            spans.extend((w, lo, hi) for lo, hi in cut_span((w.lo, w.hi), holes) if hi - lo >= a + 2 * self.gap)
        if not spans:
            return False
        lengths = np.array([hi - lo for _, lo, hi in spans])
        for _ in range(self.cfg.placement_tries):
            w, lo, hi = spans[int(self.rng.choice(len(spans), p=lengths / lengths.sum()))]
            t = self._along(lo, hi, a)
            if t is None:
                continue
            box = self._wall_box(cat.name, w, t, self.gap, (a, d, h), elevation=elevation)
            if elevation < _FLAT and any(point_rect_distance(*dr.center, box.rect) < self.cfg.door_radius
                                         for dr in self.doors):
                continue
            if inside(box.rect, self.room.rect) and self._clear_3d(box):
                self._accept([box])
                return True
        return False

    def _on_ceiling(self, cat: Category) -> bool:
        a, d, h = self._size(cat)
        elevation = r2(max(0.0, min(cat.elevation, self.cfg.wall_height - h)))
        x0, y0, x1, y1 = self.room.rect
        for _ in range(self.cfg.placement_tries):
            cx, cy = self._spread(x0, x1, a / 2 + 0.3), self._spread(y0, y1, d / 2 + 0.3)
            if cx is None or cy is None:
                return False
            box = self._box(cat.name, cx, cy, a, d, h, elevation=elevation)
            if box.top <= self.cfg.wall_height + TOL and self._clear_3d(box):
                self._accept([box])
                return True
        return False

    def _cover(self, cat: Category) -> None:
        """A slab ``cat.size[2]`` high over the room's floor inside its walls."""
        x0, y0, x1, y1 = self.room.rect
        g = ceil2(self.gap)
        h = max(0.01, r2(min(cat.size[2], self.cfg.wall_height)))
        self._accept_surface(self._box(cat.name, (x0 + x1) / 2, (y0 + y1) / 2, r2(x1 - x0 - 2 * g),
                                       r2(y1 - y0 - 2 * g), h))

    def _lining(self, cat: Category) -> None:
        """A slab ``cat.size[1]`` thick over the longest stretch of this room's walls without a door,
        from just above the floor (so it blocks no path) to just below the ceiling."""
        spans = [(b - a, w, a, b) for w in self.walls for a, b in cut_span((w.lo, w.hi), w.openings)]
        spans = [s for s in spans if s[0] > 2 * self.gap + 0.1]
        if not spans:
            return
        _, wall, a, b = max(spans, key=lambda s: (round(s[0], 6), -s[1].side))
        lo, hi = ceil2(a + self.gap), floor2(b - self.gap)
        elevation = 0.06
        height = r2(self.cfg.wall_height - 2 * elevation)
        depth = max(0.01, r2(cat.size[1]))
        t = r2((lo + hi) / 2)
        box = self._wall_box(cat.name, wall, t, self.gap, (r2(hi - lo), depth, height), elevation=elevation)
        self._accept_surface(box)

    def _accept_surface(self, box: Box) -> None:
        n = self.counters.get(box.category, 0) + 1
        self.counters[box.category] = n
        self.surfaces.append((f"{box.category.replace(' ', '_')}_{n}", box))

    # ---------------------------------------------------------------------------- the room
    def furnish(self) -> list[ObjectSpec]:
        """Place the room's inventory: the furniture every room of this type has first, arranged
        groups before loose pieces, big before small; then surface, wall and ceiling objects."""
        todo = list(self.inventory)

        def take(name: str, n: int) -> list[Category]:
            got = [c for c in todo if c.name == name][:n]
            for c in got:
                todo.remove(c)
            return got

        def essential(cat: Category) -> bool:  # what every room of its type, or of its name, has
            return cat.rooms.get(self.room.type, 0.0) >= 1.0 or cat.extra.get("room_name") == self.room.name

        groups: list[tuple[Category, Callable[[], list[Category]]]] = []
        for table in take("dining table", 1):
            chairs = take("chair", 99)
            groups.append((table, lambda t=table, c=chairs: self._dining(t, c, essential(t))))
        for bed in take("bed", 1):
            sats = [(c, "beside") for c in take("nightstand", 2)]
            groups.append((bed, lambda a=bed, s=sats: self._anchored(a, s)))
        for sofa in take("sofa", 1):
            sats = [(c, "front") for c in take("coffee table", 1)]
            sats += [(c, "facing") for c in take("tv stand", 1)]
            groups.append((sofa, lambda a=sofa, s=sats: self._anchored(a, s)))
        for desk in take("desk", 1):
            sats = [(c, "front") for c in take("office chair", 1)]
            groups.append((desk, lambda a=desk, s=sats: self._anchored(a, s)))

        def area(c: Category) -> float:
            return -c.size[0] * c.size[1]

        loose = sorted((c for c in todo if c.placement == "floor"), key=area)
        leftovers: list[Category] = []
        # What every room of this type has may fill it (navigability still rules); what does not fit
        # gets a second try at a size jittered only downwards.
        self.cover_limit = math.inf
        for place_group in [g for a, g in groups if essential(a)]:
            before = len(self.placed)
            left = place_group()
            if len(self.placed) == before:
                self.shrink = True
                left = place_group()
                self.shrink = False
            leftovers += left
        for cat in [c for c in loose if essential(c)]:
            if not self._floor_piece(cat):
                self.shrink = True
                self._floor_piece(cat)
                self.shrink = False
        self.cover_limit = self.cfg.max_floor_cover
        for place_group in [g for a, g in groups if not essential(a)]:
            leftovers += place_group()
        for cat in sorted(leftovers + [c for c in loose if not essential(c)], key=area):
            self._floor_piece(cat)
        for placement, put in (("surface", self._on_support), ("wall", self._on_wall),
                               ("ceiling", self._on_ceiling), ("cover", self._cover), ("lining", self._lining)):
            for cat in todo:
                if cat.placement == placement:
                    put(cat)
        return [self._spec(oid, b) for oid, b in self.placed + self.surfaces]

    def _floor_piece(self, cat: Category) -> bool:
        if cat.name in _CENTRED or cat.name == "office chair":
            return self._centred(cat)
        return self._against_wall(cat)

    def _spec(self, oid: str, b: Box) -> ObjectSpec:
        cat = self.vocab.categories[b.category]
        state = str(cat.states[int(self.rng.integers(len(cat.states)))]) if cat.states else None
        color = str(cat.colors[int(self.rng.integers(len(cat.colors)))]) if cat.colors else None
        return ObjectSpec(id=oid, category=b.category, room=self.room.id, position=(b.cx, b.cy),
                          size=(b.sx, b.sy), height=b.height, elevation=b.elevation, state=state,
                          color=color, on=b.on, group=b.group)
