"""Procedural single-floor houses for the built-in simulator, written as scene specs.

``generate_scene(seed)`` draws everything from ``numpy.random.default_rng(seed)``, so a seed names a
house. Rooms are axis-aligned rectangles tiling one floor: a hallway spine with a row of rooms on
each side, the living room either in a row or across one end of the house (sometimes sharing that
end with the dining room). Every row room has a door to the hallway, so the room graph is connected;
a few open-plan and ensuite doors join neighbours too.

Objects follow the catalog's room priors. Floor objects never overlap, keep the floor in front of
every door clear (``door_clearance`` deep, ``door_radius`` round its centre) and leave the room's
free floor in one piece reachable from its doors (checked on a grid of ``nav_cell`` for a robot of
``robot_radius``); arranged groups keep together (chairs round the dining table, nightstands beside
the bed, coffee table before the sofa, office chair at the desk). Surface objects stand inside the
footprint of a support of an allowed category, wall objects hang on a wall outside every door
opening, ceiling objects stay below the ceiling. All lengths are rounded to centimetres (room edges
to decimetres) so that ``dump_scene`` round-trips byte for byte.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from coneqsa.catalog import CATEGORIES, Category
from coneqsa.errors import Problem, ValidationError
from coneqsa.sim.geometry import cut_span
from coneqsa.sim.spec import DoorSpec, ObjectSpec, RoomSpec, SceneSpec

__all__ = ["SceneGenConfig", "generate_scene"]

Rect = tuple[float, float, float, float]
_TOL = 1e-6


@dataclass(frozen=True)
class SceneGenConfig:
    """The knobs of the house generator; the defaults give 6-11 rooms on roughly 70-160 m2.

    Probabilities are per house (``p_*``); ranges are ``(low, high)`` in metres unless named otherwise.
    """

    #: Total floor area is drawn as rooms x ``area_per_room`` and kept inside ``area_range`` (m2).
    area_range: tuple[float, float] = (70.0, 160.0)
    area_per_room: tuple[float, float] = (11.5, 15.5)
    #: No room is narrower than this on either side (the hallway included).
    min_room_side: float = 2.5
    hallway_width: tuple[float, float] = (2.5, 2.7)
    row_depth: tuple[float, float] = (3.2, 4.5)
    #: Chances of 1, 2 and 3 bedrooms.
    bedroom_counts: tuple[float, float, float] = (0.3, 0.45, 0.25)
    p_dining_room: float = 0.8
    p_office: float = 0.4
    p_laundry_room: float = 0.35
    p_second_bathroom: float = 0.45
    p_living_room_at_end: float = 0.5
    p_dining_beside_living: float = 0.5
    p_open_plan_door: float = 0.4
    p_ensuite_door: float = 0.5
    #: Chance of each child's-bedroom item (crib, teddy bear); a child's bedroom gets at least one.
    p_child_item: float = 0.75
    door_width: float = 0.9
    #: Chance that a door sits near one end of its wall (leaving the middle of the room free).
    p_door_near_corner: float = 0.7
    #: A door centre keeps this far from the ends of the wall segment the two rooms share.
    door_end_margin: float = 0.75
    #: The floor in front of a door stays clear this deep (and 0.1 m wider than the door each side) ...
    door_clearance: float = 1.0
    #: ... and no floor object comes closer than this to a door centre (beside it, along the wall).
    door_radius: float = 0.85
    robot_radius: float = 0.2
    nav_cell: float = 0.1
    #: Extra clearance added to ``robot_radius`` in the generator's own navigability check; with 0 the
    #: check blocks the cells a ``NavGrid`` of the same resolution and radius blocks.
    nav_margin: float = 0.0
    size_jitter: float = 0.15
    #: Optional floor objects stop once this fraction of a room is covered (those every room of its
    #: type has, such as a bed or a toilet, are placed whatever the cover).
    max_floor_cover: float = 0.4
    placement_tries: int = 40
    wall_height: float = 2.6
    wall_thickness: float = 0.1

    def __post_init__(self) -> None:
        problems = []
        for name in ("area_range", "area_per_room", "hallway_width", "row_depth"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                problems.append(Problem("SceneGenConfig", name, f"needs 0 < low <= high, got {(lo, hi)}"))
        if self.hallway_width[0] < self.min_room_side or self.row_depth[0] < self.min_room_side:
            problems.append(Problem("SceneGenConfig", "min_room_side",
                                    "hallway_width and row_depth must not go below min_room_side"))
        if len(self.bedroom_counts) != 3 or any(p < 0 for p in self.bedroom_counts) \
                or not math.isclose(sum(self.bedroom_counts), 1.0):
            problems.append(Problem("SceneGenConfig", "bedroom_counts", "needs 3 chances summing to 1"))
        for name, value in vars(self).items():
            if name.startswith("p_") and not 0.0 <= value <= 1.0:
                problems.append(Problem("SceneGenConfig", name, f"must lie in [0, 1], got {value}"))
        if not 0 < self.door_width < 2 * self.door_end_margin + 0.5:
            problems.append(Problem("SceneGenConfig", "door_width", "must be > 0 and fit its end margins"))
        if self.min_room_side < 2 * self.door_end_margin:
            problems.append(Problem("SceneGenConfig", "door_end_margin", "leaves no room for a door"))
        for name in ("robot_radius", "nav_margin", "door_clearance", "door_radius"):
            if getattr(self, name) < 0:
                problems.append(Problem("SceneGenConfig", name, "must be >= 0"))
        for name in ("nav_cell", "wall_height", "wall_thickness", "max_floor_cover"):
            if not getattr(self, name) > 0:
                problems.append(Problem("SceneGenConfig", name, "must be > 0"))
        if not 0 <= self.size_jitter < 1:
            problems.append(Problem("SceneGenConfig", "size_jitter", "must lie in [0, 1)"))
        if self.placement_tries < 1:
            problems.append(Problem("SceneGenConfig", "placement_tries", "must be >= 1"))
        if problems:
            raise ValidationError("invalid scene generator config", problems)


def generate_scene(seed: int, *, scene_id: str | None = None,
                   config: SceneGenConfig = SceneGenConfig()) -> SceneSpec:
    """The house of ``seed``: the same seed and config always give the same spec."""
    rng = np.random.default_rng(seed)
    plan = _plan_rooms(rng, config)
    rooms, doors = _layout(rng, config, plan)
    bounds = (min(r.rect[0] for r in rooms), min(r.rect[1] for r in rooms),
              max(r.rect[2] for r in rooms), max(r.rect[3] for r in rooms))
    counters: dict[str, int] = {}
    objects: list[ObjectSpec] = []
    for room in rooms:
        room_doors = [d for d in doors if room.id in d.rooms]
        furnisher = _Furnisher(rng, config, room, room_doors, bounds, counters)
        objects.extend(furnisher.furnish())
    return SceneSpec(id=scene_id or f"house-{seed}", seed=seed, wall_height=config.wall_height,
                     wall_thickness=config.wall_thickness, rooms=tuple(rooms), doors=tuple(doors),
                     objects=tuple(objects))


# ============================================================================================ rooms
@dataclass(frozen=True, slots=True)
class _Planned:
    type: str
    name: str

    @property
    def id(self) -> str:
        return self.name.replace("'", "").replace(" ", "_")


#: Preferred width range (m) along the hallway, by room name first, then by room type.
_WIDTH: dict[str, tuple[float, float]] = {
    "living room": (4.0, 5.5), "kitchen": (3.0, 4.2), "dining room": (3.4, 4.4),
    "master bedroom": (3.4, 4.5), "bedroom": (3.0, 3.8), "bathroom": (2.5, 3.0),
    "office": (2.6, 3.4), "laundry room": (2.5, 3.0),
}
#: Narrowest a room of this type may be squeezed (still at least ``min_room_side``).
_MIN_WIDTH: dict[str, float] = {"living room": 3.5, "kitchen": 3.0, "dining room": 3.2,
                                "master bedroom": 3.2, "bedroom": 3.0}
#: West-to-east order along a row: public rooms first, private ones last.
_ROW_RANK: dict[str, int] = {"living room": 0, "dining room": 1, "kitchen": 1, "laundry room": 2,
                             "office": 3, "bedroom": 4, "bathroom": 4}


def _plan_rooms(rng: np.random.Generator, cfg: SceneGenConfig) -> list[_Planned]:
    """Which rooms the house has, with unique names; always 6-11 of them."""
    n_bed = int(rng.choice(3, p=np.asarray(cfg.bedroom_counts))) + 1
    n_bath = 2 if n_bed >= 2 and rng.random() < cfg.p_second_bathroom else 1
    dining = rng.random() < cfg.p_dining_room
    office = rng.random() < cfg.p_office
    laundry = rng.random() < cfg.p_laundry_room
    if 3 + n_bed + n_bath + dining + office + laundry < 6:
        dining = True
    plan = [_Planned("hallway", "hallway"), _Planned("living room", "living room"),
            _Planned("kitchen", "kitchen")]
    if dining:
        plan.append(_Planned("dining room", "dining room"))
    if n_bed == 1:
        plan.append(_Planned("bedroom", "bedroom"))
    else:
        others = ["child's bedroom", "guest bedroom"]
        order = rng.permutation(len(others))
        names = ["master bedroom"] + [others[i] for i in order[: n_bed - 1]]
        plan.extend(_Planned("bedroom", n) for n in names)
    plan.append(_Planned("bathroom", "bathroom"))
    if n_bath == 2:
        plan.append(_Planned("bathroom", "guest bathroom"))
    if office:
        plan.append(_Planned("office", "office"))
    if laundry:
        plan.append(_Planned("laundry room", "laundry room"))
    return plan


def _dm(metres: float) -> int:
    """Metres to whole decimetres, the layout's unit (so that room edges are exact in JSON)."""
    return round(metres * 10)


def _layout(rng: np.random.Generator, cfg: SceneGenConfig,
            plan: list[_Planned]) -> tuple[list[RoomSpec], list[DoorSpec]]:
    """Room rectangles around a hallway spine, and doors that connect them all."""
    by_name = {p.name: p for p in plan}
    at_end = rng.random() < cfg.p_living_room_at_end
    stacked = at_end and "dining room" in by_name and rng.random() < cfg.p_dining_beside_living
    column = ([by_name["living room"]] if at_end else []) + ([by_name["dining room"]] if stacked else [])
    in_rows = [p for p in plan if p.type != "hallway" and p not in column]

    pref = {p.name: rng.uniform(*_WIDTH.get(p.name, _WIDTH[p.type])) for p in plan if p.type != "hallway"}
    low = {n: max(cfg.min_room_side, _MIN_WIDTH.get(n, _MIN_WIDTH.get(by_name[n].type, 0.0))) for n in pref}
    rows = _balance_rows(rng, in_rows, pref)

    col_names = [p.name for p in column]
    narrowest = _fit_widths(pref, low, rows, col_names, 0.0)
    min_len = max((narrowest[n] for n in col_names), default=0) + \
        max(sum(narrowest[p.name] for p in row) for row in rows) + 1  # + 1 dm for row equalizing
    target_area = float(np.clip(len(plan) * rng.uniform(*cfg.area_per_room),
                                cfg.area_range[0] + 5, cfg.area_range[1] - 5))
    depths = [_dm(rng.uniform(*cfg.row_depth)) for _ in range(2)] + [_dm(rng.uniform(*cfg.hallway_width))]
    floors = [math.ceil(cfg.row_depth[0] * 10 - 1e-9)] * 2 + [math.ceil(cfg.hallway_width[0] * 10 - 1e-9)]
    while sum(depths) * min_len > target_area * 100:  # too long even with the narrowest rooms: shallower
        k = max(range(3), key=lambda i: depths[i] - floors[i])
        if depths[k] <= floors[k]:
            break
        depths[k] -= 1
    depth_a, depth_b, hall_w = depths
    depth = depth_a + hall_w + depth_b
    target_len = target_area / (depth / 10)
    widths = _fit_widths(pref, low, rows, col_names, target_len)
    col_w = max((widths[n] for n in col_names), default=0)
    _equalize_rows(rows, widths)
    row_len = sum(widths[p.name] for p in rows[0])

    # y: row B at the bottom, the hallway, row A on top (the mirror images come from the flips below).
    y_b, y_h, y_a = 0, depth_b, depth_b + hall_w
    x_start = col_w if at_end else 0
    rects: dict[str, tuple[int, int, int, int]] = {"hallway": (x_start, y_h, x_start + row_len, y_a)}
    if at_end:
        if stacked:
            rects["living room"] = (0, 0, col_w, y_a)
            rects["dining room"] = (0, y_a, col_w, depth)
        else:
            rects["living room"] = (0, 0, col_w, depth)
    for row, (ry0, ry1) in zip(rows, ((y_a, depth), (y_b, y_h)), strict=True):
        x = x_start
        for p in row:
            rects[p.name] = (x, ry0, x + widths[p.name], ry1)
            x += widths[p.name]
    total_w = x_start + row_len
    flip_x, flip_y = rng.random() < 0.5, rng.random() < 0.5
    rooms = []
    for p in plan:
        x0, y0, x1, y1 = rects[p.name]
        if flip_x:
            x0, x1 = total_w - x1, total_w - x0
        if flip_y:
            y0, y1 = depth - y1, depth - y0
        rooms.append(RoomSpec(id=p.id, type=p.type, name=p.name, rect=(x0 / 10, y0 / 10, x1 / 10, y1 / 10)))
    return rooms, _doors(rng, cfg, rooms, stacked)


def _balance_rows(rng: np.random.Generator, rooms: list[_Planned],
                  pref: dict[str, float]) -> tuple[list[_Planned], list[_Planned]]:
    """Two rows of similar length (widest first to the shorter row), each ordered public to private."""
    order = sorted(rng.permutation(len(rooms)).tolist(), key=lambda i: -pref[rooms[i].name])
    rows: tuple[list[_Planned], list[_Planned]] = ([], [])
    lengths = [0.0, 0.0]
    for i in order:
        k = 0 if lengths[0] <= lengths[1] else 1
        rows[k].append(rooms[i])
        lengths[k] += pref[rooms[i].name]
    for row in rows:
        row.sort(key=lambda p: _ROW_RANK[p.type])
    return rows


def _fit_widths(pref: dict[str, float], low: dict[str, float], rows: tuple[list[_Planned], list[_Planned]],
                column: list[str], target_len: float) -> dict[str, int]:
    """Widths (dm) scaled together, none below its floor, so the house is about ``target_len`` long."""

    def length(s: float) -> float:
        w = {n: max(low[n], pref[n] * s) for n in pref}
        col = max((w[n] for n in column), default=0.0)
        return col + max(sum(w[p.name] for p in row) for row in rows)

    lo, hi = 0.2, 5.0
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if length(mid) < target_len else (lo, mid)
    widths = {n: max(_dm(max(low[n], pref[n] * lo)), math.ceil(low[n] * 10 - 1e-9)) for n in pref}
    if len(column) == 2:  # the stacked living and dining rooms share one width
        widths[column[0]] = widths[column[1]] = max(widths[n] for n in column)
    return widths


def _equalize_rows(rows: tuple[list[_Planned], list[_Planned]], widths: dict[str, int]) -> None:
    """Widen rooms of the shorter row, a decimetre at a time, until both rows end together."""
    lens = [sum(widths[p.name] for p in row) for row in rows]
    short = rows[0] if lens[0] < lens[1] else rows[1]
    growable = [p for p in short if p.type not in ("bathroom", "laundry room")] or short
    growable = sorted(growable, key=lambda p: -widths[p.name])
    for i in range(abs(lens[0] - lens[1])):
        widths[growable[i % len(growable)].name] += 1


def _shared_segment(a: Rect, b: Rect) -> tuple[str, float, float, float] | None:
    """The wall two rectangles share: ("x", x, y_lo, y_hi) or ("y", y, x_lo, x_hi); None if none."""
    for ea in (a[0], a[2]):
        for eb in (b[0], b[2]):
            if abs(ea - eb) < _TOL:
                lo, hi = max(a[1], b[1]), min(a[3], b[3])
                if hi - lo > _TOL:
                    return ("x", ea, lo, hi)
    for ea in (a[1], a[3]):
        for eb in (b[1], b[3]):
            if abs(ea - eb) < _TOL:
                lo, hi = max(a[0], b[0]), min(a[2], b[2])
                if hi - lo > _TOL:
                    return ("y", ea, lo, hi)
    return None


#: A door "near a corner" is at most this many 5 cm steps beyond its end margin.
_NEAR_CORNER_STEPS = 6


def _door(rng: np.random.Generator, cfg: SceneGenConfig, a: RoomSpec, b: RoomSpec,
          door_id: str) -> DoorSpec | None:
    """A door on the wall ``a`` and ``b`` share, centred on a 5 cm step; None if the wall is too short."""
    seg = _shared_segment(a.rect, b.rect)
    if seg is None:
        return None
    axis, c, lo, hi = seg
    first = math.ceil((lo + cfg.door_end_margin) * 20 - 1e-6)
    last = math.floor((hi - cfg.door_end_margin) * 20 + 1e-6)
    if last < first:
        return None
    if rng.random() < cfg.p_door_near_corner:
        near = min(last - first, _NEAR_CORNER_STEPS)
        step = int(rng.integers(0, near + 1))
        along = (first + step if rng.random() < 0.5 else last - step) / 20
    else:
        along = int(rng.integers(first, last + 1)) / 20
    center = (c, along) if axis == "x" else (along, c)
    return DoorSpec(id=door_id, rooms=(a.id, b.id), center=center, width=cfg.door_width)


def _doors(rng: np.random.Generator, cfg: SceneGenConfig, rooms: list[RoomSpec],
           stacked: bool) -> list[DoorSpec]:
    """One door from every room to the hallway (or to the living room for a stacked dining room),
    then open-plan doors among kitchen, dining and living room and an ensuite bathroom door."""
    by_id = {r.id: r for r in rooms}
    hall = by_id["hallway"]
    doors: list[DoorSpec] = []

    def add(a: RoomSpec, b: RoomSpec) -> bool:
        if any({a.id, b.id} == set(d.rooms) for d in doors):
            return False
        door = _door(rng, cfg, a, b, f"door_{len(doors) + 1}")
        if door is not None:
            doors.append(door)
        return door is not None

    for room in rooms:
        if room is hall:
            continue
        if not add(room, hall) and not (stacked and room.type == "dining room"):
            problem = Problem("scene generator layout", room.id, "shares no wall with the hallway")
            raise ValidationError("scene generator produced a bad layout", [problem])
    if stacked:
        add(by_id["dining_room"], by_id["living_room"])
    public = [by_id[i] for i in ("kitchen", "dining_room", "living_room") if i in by_id]
    for i, a in enumerate(public):
        for b in public[i + 1:]:
            if rng.random() < cfg.p_open_plan_door:
                add(a, b)
    if "master_bedroom" in by_id and rng.random() < cfg.p_ensuite_door:
        for bath in ("bathroom", "guest_bathroom"):
            if bath in by_id and add(by_id["master_bedroom"], by_id[bath]):
                break
    return doors


# ========================================================================================== objects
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


@dataclass(frozen=True, slots=True)
class _Box:
    """An object being placed: rounded centre and footprint size, vertical extent, relations."""

    category: str
    cx: float
    cy: float
    sx: float
    sy: float
    height: float
    elevation: float = 0.0
    on: str | None = None
    group: str | None = None

    @property
    def rect(self) -> Rect:
        return (self.cx - self.sx / 2, self.cy - self.sy / 2, self.cx + self.sx / 2, self.cy + self.sy / 2)

    @property
    def top(self) -> float:
        return self.elevation + self.height


def _overlap_2d(a: Rect, b: Rect) -> bool:
    return min(a[2], b[2]) - max(a[0], b[0]) > _TOL and min(a[3], b[3]) - max(a[1], b[1]) > _TOL


def _overlap_3d(a: _Box, b: _Box) -> bool:
    return _overlap_2d(a.rect, b.rect) and min(a.top, b.top) - max(a.elevation, b.elevation) > _TOL


def _inside(inner: Rect, outer: Rect, margin: float = 0.0) -> bool:
    return (inner[0] >= outer[0] + margin - _TOL and inner[1] >= outer[1] + margin - _TOL
            and inner[2] <= outer[2] - margin + _TOL and inner[3] <= outer[3] - margin + _TOL)


def _point_rect_distance(x: float, y: float, r: Rect) -> float:
    return math.hypot(max(r[0] - x, 0.0, x - r[2]), max(r[1] - y, 0.0, y - r[3]))


def _r2(v: float) -> float:
    return float(round(v, 2)) + 0.0


@dataclass(frozen=True, slots=True)
class _Wall:
    """A room edge: ``side`` 0 south (y = y0), 1 north, 2 west (x = x0), 3 east; ``lo..hi`` along it."""

    side: int
    lo: float
    hi: float
    exterior: bool
    openings: tuple[tuple[float, float], ...]  # door openings along the edge

    @property
    def length(self) -> float:
        return self.hi - self.lo


def _ceil2(v: float) -> float:
    return math.ceil(v * 100 - 1e-6) / 100


def _floor2(v: float) -> float:
    return math.floor(v * 100 + 1e-6) / 100


def _against(rect: Rect, side: int, t: float, offset: float, along: float, depth: float
             ) -> tuple[float, float, float, float]:
    """Centre and footprint (cx, cy, sx, sy) of a box ``along`` x ``depth`` whose back is at least
    ``offset`` from wall ``side`` (the centre rounded away from the wall), centred at ``t`` along it."""
    x0, y0, x1, y1 = rect
    if side == 0:
        return t, _ceil2(y0 + offset + depth / 2), along, depth
    if side == 1:
        return t, _floor2(y1 - offset - depth / 2), along, depth
    if side == 2:
        return _ceil2(x0 + offset + depth / 2), t, depth, along
    return _floor2(x1 - offset - depth / 2), t, depth, along


_OPPOSITE = (1, 0, 3, 2)


class _Furnisher:
    """Places one room's objects; holds what is placed so far and the room's navigation raster.

    ``counters`` (category -> last number used) is shared by the rooms of a house so ids are unique.
    """

    def __init__(self, rng: np.random.Generator, cfg: SceneGenConfig, room: RoomSpec, doors: list[DoorSpec],
                 house: Rect, counters: dict[str, int]) -> None:
        self.rng, self.cfg, self.room, self.doors, self.house = rng, cfg, room, doors, house
        self.counters = counters
        self.placed: list[tuple[str, _Box]] = []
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

    # ---------------------------------------------------------------------------- geometry
    def _walls(self) -> list[_Wall]:
        x0, y0, x1, y1 = self.room.rect
        hx0, hy0, hx1, hy1 = self.house
        lines = ((y0, x0, x1, abs(y0 - hy0) < _TOL), (y1, x0, x1, abs(y1 - hy1) < _TOL),
                 (x0, y0, y1, abs(x0 - hx0) < _TOL), (x1, y0, y1, abs(x1 - hx1) < _TOL))
        out = []
        for side, (c, lo, hi, ext) in enumerate(lines):
            openings = []
            for d in self.doors:
                across, along = (d.center[1], d.center[0]) if side < 2 else d.center
                if abs(across - c) < _TOL and lo - _TOL <= along <= hi + _TOL:
                    openings.append((along - d.width / 2, along + d.width / 2))
            out.append(_Wall(side, lo, hi, ext, tuple(sorted(openings))))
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
    def _fits(self, boxes: Sequence[_Box]) -> bool:
        """Candidate floor boxes lie inside the room, clear of each other, of placed floor objects and
        of the doors, under the cover limit."""
        rect = self.room.rect
        floor = [b for _, b in self.placed if b.elevation == 0.0]
        area = self.cover
        for i, b in enumerate(boxes):
            r = b.rect
            if not _inside(r, rect, self.gap):
                return False
            if any(_overlap_2d(r, o.rect) for o in floor) or any(_overlap_2d(r, o.rect) for o in boxes[:i]):
                return False
            if any(_point_rect_distance(*d.center, r) < self.cfg.door_radius for d in self.doors):
                return False
            if any(_overlap_2d(r, z) for z in self.door_zones):
                return False
            area += b.sx * b.sy
        return area <= self.cover_limit * self.room.area + _TOL

    def _navigable(self, boxes: Sequence[_Box]) -> bool:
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

    def _clear_3d(self, box: _Box, support: str | None = None) -> bool:
        return all(oid == support or not _overlap_3d(box, o) for oid, o in self.placed)

    def _accept(self, boxes: Sequence[_Box]) -> list[str]:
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
        a, d, h = (max(0.01, _r2(v * self.rng.uniform(1 - j, hi))) for v in cat.size)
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

    def _free_spans(self, wall: _Wall, along: float, depth: float) -> list[tuple[float, float]]:
        """Centre positions along ``wall`` where an ``along`` x ``depth`` box against it overlaps no floor
        object and keeps the doors clear (the navigability check comes later)."""
        lo, hi = wall.lo + self.gap + along / 2, wall.hi - self.gap - along / 2
        near, far = self.gap, self.gap + depth
        room_depth = self._perp_along(wall.side, self.room.rect)[1]
        if hi < lo or far + self.gap > room_depth + _TOL:
            return []
        holes = []
        for r in [o.rect for _, o in self.placed if o.elevation == 0.0] + self.door_zones:
            p0, p1, a0, a1 = self._perp_along(wall.side, r)
            if min(p1, far) - max(p0, near) > _TOL:
                holes.append((a0 - along / 2 - 0.01, a1 + along / 2 + 0.01))
        clear = self.cfg.door_radius
        for d in self.doors:
            q, _, p, _ = self._perp_along(wall.side, (*d.center, *d.center))
            dp = max(0.0, near - q, q - far)
            if dp < clear:
                half = along / 2 + math.sqrt(clear**2 - dp**2) + 0.01
                holes.append((p - half, p + half))
        spans = cut_span((lo, hi), sorted(holes), keep_points=True)
        return [(_ceil2(a), _floor2(b)) for a, b in spans if _floor2(b) >= _ceil2(a)]

    def _wall_spans(self, along: float, depth: float) -> list[tuple[_Wall, float, float]]:
        """Every free stretch of centre positions, on every wall, for a box standing against it."""
        return [(w, a, b) for w in self.walls for a, b in self._free_spans(w, along, depth)]

    def _wall_spot(self, spans: list[tuple[_Wall, float, float]], corner_p: float) -> tuple[_Wall, float]:
        """A wall and a centre position on it drawn from ``spans`` (not empty), longer stretches likelier.

        With ``corner_p`` the box is pushed to the end of a free stretch: into a corner or up against
        a neighbour, as kitchen units and cupboards stand in a row."""
        weights = np.array([b - a + 0.05 for _, a, b in spans])
        wall, a, b = spans[int(self.rng.choice(len(spans), p=weights / weights.sum()))]
        if self.rng.random() < corner_p:
            return wall, (a if self.rng.random() < 0.5 else b)
        return wall, min(max(_r2(self.rng.uniform(a, b)), a), b)

    def _along(self, lo: float, hi: float, along: float) -> float | None:
        """A centre position, to the centimetre, for an object ``along`` long on the stretch ``lo..hi``
        of a wall, clear of the walls at both ends; None when it does not fit."""
        lo, hi = _ceil2(lo + self.gap + along / 2), _floor2(hi - self.gap - along / 2)
        if hi < lo:
            return None
        return min(max(_r2(self.rng.uniform(lo, hi)), lo), hi)

    def _box(self, cat: str, cx: float, cy: float, sx: float, sy: float, h: float, elevation: float = 0.0,
             on: str | None = None, group: str | None = None) -> _Box:
        return _Box(cat, _r2(cx), _r2(cy), sx, sy, h, elevation, on, group)

    def _wall_box(self, cat: str, wall: _Wall, t: float, offset: float, size: tuple[float, float, float],
                  elevation: float = 0.0, group: str | None = None) -> _Box:
        """A box of ``size`` (along, depth, height), its back ``offset`` from ``wall``, centred at ``t``."""
        cx, cy, sx, sy = _against(self.room.rect, wall.side, t, offset, size[0], size[1])
        return self._box(cat, cx, cy, sx, sy, size[2], elevation=elevation, group=group)

    def _try(self, make: Callable[[], list[_Box] | None]) -> list[str] | None:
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

        def make() -> list[_Box] | None:
            wall, t = self._wall_spot(spans, corner_p)
            return [self._wall_box(cat.name, wall, t, self.gap, size)]

        return self._try(make) is not None

    def _room_for(self, area: float) -> bool:
        return self.cover + area <= self.cover_limit * self.room.area + _TOL

    def _centred(self, cat: Category) -> bool:
        """A free-standing object near the middle, its long side mostly along the room's."""
        a, d, h = self._size(cat)
        x0, y0, x1, y1 = self.room.rect
        long_x = (x1 - x0) >= (y1 - y0)

        def make() -> list[_Box] | None:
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
        gap = _r2(self.rng.uniform(0.04, 0.12))
        chair = chairs[0].name if chairs else ""
        for k in range(len(chairs), -1 if alone else min(1, len(chairs) - 1), -1):
            def make(k: int = k) -> list[_Box] | None:
                return self._dining_set(table.name, tsize, chair, csize, k, gap, long_x)

            if self._try(make) is not None:
                break
        return []

    def _dining_set(self, table: str, tsize: tuple[float, float, float], chair: str,
                    csize: tuple[float, float, float], k: int, gap: float, long_x: bool) -> list[_Box] | None:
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
        cx, cy = _r2(cx), _r2(cy)

        def put(cat: str, u: float, v: float, a: float, b: float, h: float, group: str | None = None) -> _Box:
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

        def make(members: list[int]) -> Callable[[], list[_Box] | None]:
            def inner() -> list[_Box] | None:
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
                        opposite = self.walls[_OPPOSITE[wall.side]]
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
            box = self._box(cat.name, cx, cy, sx, sy, h, elevation=_r2(s.top), on=sid)
            if (_inside(box.rect, s.rect) and box.top <= self.cfg.wall_height + _TOL
                    and self._clear_3d(box, support=sid)):
                self._accept([box])
                return True
        return False

    def _on_wall(self, cat: Category) -> bool:
        a, d, h = self._size(cat)
        elevation = _r2(max(0.0, min(cat.elevation, self.cfg.wall_height - h)))
        spans = []
        for w in self.walls:
            if cat.name == "window" and not w.exterior:
                continue
            holes = [(lo - 0.1, hi + 0.1) for lo, hi in w.openings]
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
            if _inside(box.rect, self.room.rect) and self._clear_3d(box):
                self._accept([box])
                return True
        return False

    def _on_ceiling(self, cat: Category) -> bool:
        a, d, h = self._size(cat)
        elevation = _r2(max(0.0, min(cat.elevation, self.cfg.wall_height - h)))
        x0, y0, x1, y1 = self.room.rect
        for _ in range(self.cfg.placement_tries):
            cx, cy = self._spread(x0, x1, a / 2 + 0.3), self._spread(y0, y1, d / 2 + 0.3)
            if cx is None or cy is None:
                return False
            box = self._box(cat.name, cx, cy, a, d, h, elevation=elevation)
            if box.top <= self.cfg.wall_height + _TOL and self._clear_3d(box):
                self._accept([box])
                return True
        return False

    # ---------------------------------------------------------------------------- the room
    def _inventory(self) -> list[Category]:
        """Object instances drawn from the room priors, in catalog order."""
        out: list[Category] = []
        child_items: list[Category] = []
        for cat in CATEGORIES.values():
            if cat.extra.get("room_name") == self.room.name:
                p = self.cfg.p_child_item
                child_items.append(cat)
            else:
                p = cat.rooms.get(self.room.type, 0.0)
            if p > 0 and self.rng.random() < p:
                out.extend([cat] * int(self.rng.integers(cat.count[0], cat.count[1] + 1)))
        if child_items and not any(c in child_items for c in out):
            out.append(child_items[int(self.rng.integers(len(child_items)))])
        names = {c.name for c in out}
        if "dining table" in names and "chair" not in names:  # a dining table always has chairs
            chair = CATEGORIES["chair"]
            out.extend([chair] * int(self.rng.integers(chair.count[0], chair.count[1] + 1)))
        return out

    def furnish(self) -> list[ObjectSpec]:
        """Place the room's inventory: the furniture every room of this type has first, arranged
        groups before loose pieces, big before small; then surface, wall and ceiling objects."""
        todo = self._inventory()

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
                               ("ceiling", self._on_ceiling)):
            for cat in todo:
                if cat.placement == placement:
                    put(cat)
        return [self._spec(oid, b) for oid, b in self.placed]

    def _floor_piece(self, cat: Category) -> bool:
        if cat.name in _CENTRED or cat.name == "office chair":
            return self._centred(cat)
        return self._against_wall(cat)

    def _spec(self, oid: str, b: _Box) -> ObjectSpec:
        cat = CATEGORIES[b.category]
        state = str(cat.states[int(self.rng.integers(len(cat.states)))]) if cat.states else None
        color = str(cat.colors[int(self.rng.integers(len(cat.colors)))]) if cat.colors else None
        return ObjectSpec(id=oid, category=b.category, room=self.room.id, position=(b.cx, b.cy),
                          size=(b.sx, b.sy), height=b.height, elevation=b.elevation, state=state,
                          color=color, on=b.on, group=b.group)


