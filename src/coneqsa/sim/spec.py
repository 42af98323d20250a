"""The scene spec of the built-in household simulator: plain JSON a generator writes or a person types.

A scene is a set of axis-aligned rectangular rooms on one floor, doors between rooms that share a
wall, and objects. Walls are not listed: every room edge is a wall except where a door opens in it.
Dumping a loaded spec gives back the same bytes (``dump_scene(load_scene(text)) == text`` for any
text that ``dump_scene`` wrote).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic import ValidationError as PydanticValidationError

from coneqsa.catalog import COLORS, ROOM_TYPES, Vocabulary, builtin_vocabulary
from coneqsa.errors import Problem, SceneSpecError, writing

__all__ = [
    "MAX_SCENE_SIDE_M",
    "SCENE_FORMAT",
    "DoorSpec",
    "ObjectSpec",
    "RoomSpec",
    "SceneSpec",
    "dump_scene",
    "load_scene",
    "pydantic_problems",
    "read_scene",
    "scene_problems",
    "write_scene",
]

SCENE_FORMAT = "coneqsa-scene"

RoomType = Literal[ROOM_TYPES]  # type: ignore[valid-type]
Rect = tuple[float, float, float, float]


#: A scene's rooms fit in a square this many metres a side (a house spans about 15 m, HM3D's tens of
#: metres): the navigation grid of a larger one (0.1 m cells) would not fit in memory.
MAX_SCENE_SIDE_M = 200.0


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class RoomSpec(_Frozen):
    """A rectangular room ``rect = (x0, y0, x1, y1)``; ``name`` is how people call it ("child's bedroom")."""

    id: str = Field(min_length=1)
    type: RoomType
    name: str = Field(min_length=1)
    rect: Rect

    @property
    def area(self) -> float:
        x0, y0, x1, y1 = self.rect
        return (x1 - x0) * (y1 - y0)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        x0, y0, x1, y1 = self.rect
        return x0 + margin <= x <= x1 - margin and y0 + margin <= y <= y1 - margin


class DoorSpec(_Frozen):
    """An opening of ``width`` metres centred at ``center`` in the wall the two ``rooms`` share."""

    id: str = Field(min_length=1)
    rooms: tuple[str, str]
    center: tuple[float, float]
    width: float = Field(default=0.9, gt=0.0)


class ObjectSpec(_Frozen):
    """An object: footprint ``size`` (x, y) centred at ``position``, from ``elevation`` to ``elevation + height``.

    ``on`` names the object it stands on; ``group`` ties objects arranged together (chairs around a
    table); ``state`` and ``color`` must be allowed by its category.
    """

    id: str = Field(min_length=1)
    category: str
    room: str
    position: tuple[float, float]
    size: tuple[float, float]
    height: float = Field(gt=0.0)
    elevation: float = Field(default=0.0, ge=0.0)
    state: str | None = None
    color: str | None = None
    on: str | None = None
    group: str | None = None

    @property
    def top(self) -> float:
        return self.elevation + self.height

    @property
    def footprint(self) -> Rect:
        (x, y), (sx, sy) = self.position, self.size
        return (x - sx / 2, y - sy / 2, x + sx / 2, y + sy / 2)


class SceneSpec(_Frozen):
    format: Literal["coneqsa-scene"] = SCENE_FORMAT
    version: Literal[1] = 1
    id: str = Field(min_length=1)
    seed: int | None = None
    wall_height: float = Field(default=2.6, gt=0.0)
    wall_thickness: float = Field(default=0.1, gt=0.0)
    rooms: tuple[RoomSpec, ...] = Field(min_length=1)
    doors: tuple[DoorSpec, ...] = ()
    objects: tuple[ObjectSpec, ...] = ()

    def room(self, room_id: str) -> RoomSpec:
        for r in self.rooms:
            if r.id == room_id:
                return r
        raise KeyError(room_id)

    def room_at(self, x: float, y: float) -> RoomSpec | None:
        """The room whose rectangle contains (x, y); on a shared edge, the first listed."""
        for r in self.rooms:
            if r.contains(x, y):
                return r
        return None

    @property
    def bounds(self) -> Rect:
        xs0, ys0, xs1, ys1 = zip(*(r.rect for r in self.rooms), strict=True)
        return (min(xs0), min(ys0), max(xs1), max(ys1))


def pydantic_problems(exc: PydanticValidationError, where: str, prefix: str = "") -> list[Problem]:
    """Turn pydantic's errors into our ``Problem`` rows, with a dotted field path."""
    out = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        out.append(Problem(where, f"{prefix}{loc}" if loc else prefix.rstrip(".") or "(root)", err["msg"]))
    return out


def _shared_edge_contains(a: Rect, b: Rect, x: float, y: float, tol: float = 1e-6) -> bool:
    """True when the point lies on an edge that rectangles ``a`` and ``b`` have in common."""
    ax0, ay0, ax1, ay1 = a
    bx0, by0, bx1, by1 = b
    for ex in (ax0, ax1):
        if (abs(ex - bx0) < tol or abs(ex - bx1) < tol) and abs(x - ex) < tol:
            lo, hi = max(ay0, by0), min(ay1, by1)
            if lo - tol <= y <= hi + tol and hi - lo > tol:
                return True
    for ey in (ay0, ay1):
        if (abs(ey - by0) < tol or abs(ey - by1) < tol) and abs(y - ey) < tol:
            lo, hi = max(ax0, bx0), min(ax1, bx1)
            if lo - tol <= x <= hi + tol and hi - lo > tol:
                return True
    return False


def scene_problems(spec: SceneSpec, where: str = "", vocabulary: Vocabulary | None = None) -> list[Problem]:
    """Every consistency problem of a structurally valid spec (ids, rooms, doors, categories, objects);
    categories are those of ``vocabulary`` (default the built-in one)."""
    where = where or f"scene {spec.id}"
    known = (vocabulary if vocabulary is not None else builtin_vocabulary()).categories
    problems: list[Problem] = []
    rooms = {}
    for i, r in enumerate(spec.rooms):
        x0, y0, x1, y1 = r.rect
        if not (x1 > x0 and y1 > y0):
            problems.append(Problem(where, f"rooms[{i}].rect", f"room {r.id!r} has x1 <= x0 or y1 <= y0"))
        if r.id in rooms:
            problems.append(Problem(where, f"rooms[{i}].id", f"duplicate room id {r.id!r}"))
        rooms[r.id] = r
    bx0, by0, bx1, by1 = spec.bounds
    if max(bx1 - bx0, by1 - by0) > MAX_SCENE_SIDE_M:
        problems.append(Problem(where, "rooms", f"the rooms span {bx1 - bx0:.0f} m x {by1 - by0:.0f} m; a scene "
                                               f"fits in {MAX_SCENE_SIDE_M:.0f} m x {MAX_SCENE_SIDE_M:.0f} m"))
    for i, a in enumerate(spec.rooms):
        for b in spec.rooms[i + 1:]:
            ox = min(a.rect[2], b.rect[2]) - max(a.rect[0], b.rect[0])
            oy = min(a.rect[3], b.rect[3]) - max(a.rect[1], b.rect[1])
            if ox > 1e-6 and oy > 1e-6:
                problems.append(Problem(where, "rooms", f"rooms {a.id!r} and {b.id!r} overlap"))
    door_ids: set[str] = set()
    for i, d in enumerate(spec.doors):
        if d.id in door_ids:
            problems.append(Problem(where, f"doors[{i}].id", f"duplicate door id {d.id!r}"))
        door_ids.add(d.id)
        missing = [r for r in d.rooms if r not in rooms]
        if missing:
            problems.append(Problem(where, f"doors[{i}].rooms", f"unknown room {missing[0]!r}"))
            continue
        a, b = rooms[d.rooms[0]], rooms[d.rooms[1]]
        if not _shared_edge_contains(a.rect, b.rect, *d.center):
            problems.append(Problem(where, f"doors[{i}].center",
                                    f"door {d.id!r} is not on a wall shared by {a.id!r} and {b.id!r}"))
    objects = {}
    for i, o in enumerate(spec.objects):
        f = f"objects[{i}]"
        if o.id in objects:
            problems.append(Problem(where, f"{f}.id", f"duplicate object id {o.id!r}"))
        objects[o.id] = o
        cat = known.get(o.category)
        if cat is None:
            problems.append(Problem(where, f"{f}.category", f"unknown object category {o.category!r}"))
        elif o.state is not None and o.state not in cat.states:
            allowed = ", ".join(cat.states) or "none"
            problems.append(Problem(where, f"{f}.state",
                                    f"{o.category} cannot be {o.state!r} (allowed: {allowed})"))
        if o.color is not None and o.color not in COLORS:
            problems.append(Problem(where, f"{f}.color", f"unknown colour {o.color!r}"))
        if any(not math.isfinite(v) or v <= 0 for v in o.size):
            problems.append(Problem(where, f"{f}.size", "sizes must be positive"))
        room = rooms.get(o.room)
        if room is None:
            problems.append(Problem(where, f"{f}.room", f"unknown room {o.room!r}"))
        fx0, fy0, fx1, fy1 = o.footprint
        inside = [r.id for r in spec.rooms if r.contains(fx0, fy0, -1e-6) and r.contains(fx1, fy1, -1e-6)]
        if not inside:
            problems.append(Problem(where, f"{f}.position", f"object {o.id!r} lies outside every room"))
        elif room is not None and room.id not in inside:
            problems.append(Problem(where, f"{f}.room", f"object {o.id!r} is not inside room {o.room!r}"))
        if o.top > spec.wall_height + 1e-6:
            problems.append(Problem(where, f"{f}.height", f"object {o.id!r} reaches above the ceiling"))
    for i, o in enumerate(spec.objects):
        if o.on is not None and o.on not in objects:
            problems.append(Problem(where, f"objects[{i}].on", f"unknown supporting object {o.on!r}"))
    return problems


def load_scene(text: str | bytes, where: str = "", vocabulary: Vocabulary | None = None) -> SceneSpec:
    """Parse and check a scene spec (its categories those of ``vocabulary``, default the built-in one);
    raise ``SceneSpecError`` listing every problem."""
    where = where or "scene"
    try:
        spec = SceneSpec.model_validate_json(text)
    except PydanticValidationError as exc:
        raise SceneSpecError(f"invalid scene spec ({where})", pydantic_problems(exc, where)) from None
    problems = scene_problems(spec, where, vocabulary)
    if problems:
        raise SceneSpecError(f"invalid scene spec ({where})", problems)
    return spec


def dump_scene(spec: SceneSpec) -> str:
    """Canonical JSON text of a spec: the form that round-trips byte for byte."""
    return json.dumps(spec.model_dump(mode="json"), indent=1, sort_keys=False) + "\n"


def read_scene(path: str | Path, vocabulary: Vocabulary | None = None) -> SceneSpec:
    path = Path(path)
    return load_scene(path.read_bytes(), where=str(path), vocabulary=vocabulary)


def write_scene(spec: SceneSpec, path: str | Path) -> None:
    """Write ``dump_scene(spec)`` to ``path``; a failure is an ``OutputError`` naming it."""
    with writing(path):
        Path(path).write_text(dump_scene(spec))
