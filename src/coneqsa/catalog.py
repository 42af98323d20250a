"""The household vocabulary: room types, categories of things, their sizes, states, colours and room priors.

The table is data (``coneqsa/data/household.toml``, its header says where the names and priors come
from), loaded and validated once (``builtin_vocabulary``) into a frozen ``Vocabulary``. A user's own file
of extra categories (``load_vocabulary``) gives a new ``Vocabulary`` with the built-in one unchanged, so
nothing a user adds reaches a run that does not pass it. The world side reads it: the scene generator
(where things go), the simulated annotator (which labels it confuses), the dataset generator (what
questions can be asked). ``CATEGORIES`` and the other module names are the built-in vocabulary's, kept
for the code that reads the catalog by name.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, get_args

from coneqsa.errors import UnknownNameError, VocabularyError

__all__ = [
    "CATEGORIES",
    "COLORS",
    "KINDS",
    "PLACEMENTS",
    "ROOM_TYPES",
    "STATE_PAIRS",
    "Category",
    "Vocabulary",
    "builtin_vocabulary",
    "category",
    "category_names",
    "load_vocabulary",
    "opposite_state",
    "parse_vocabulary",
]

Placement = Literal["floor", "surface", "wall", "ceiling", "cover", "lining"]
Kind = Literal["object", "hazard", "light", "fixture", "surface"]
Urgency = Literal["low", "medium", "high"]
PLACEMENTS: tuple[str, ...] = get_args(Placement)
KINDS: tuple[str, ...] = get_args(Kind)
_URGENCIES: tuple[str, ...] = get_args(Urgency)


@dataclass(frozen=True, slots=True)
class Category:
    """A kind of thing a question may be about: an object, a hazard, a light, a fixture or a surface.

    ``size`` is (x, y, height) in metres before jitter. ``rooms`` maps a room type to the chance that a
    room of that type holds at least one; ``count`` is the (min, max) number placed when it does.
    ``on`` lists the categories it may stand on when ``placement`` is "surface". ``similar`` are the
    labels a detector confuses it with. ``movable`` objects are the subjects of location questions.
    ``urgency`` is the rubric level of questions about its state: "low" general information, "medium"
    function, "high" safety (the paper's Fig. 4). ``kind`` says what sort of target it is; "cover" and
    "lining" placements are room-sized slabs (a floor, a wall) that the camera sees like any box.
    """

    name: str
    size: tuple[float, float, float]
    placement: Placement
    rooms: dict[str, float]
    count: tuple[int, int] = (1, 1)
    states: tuple[str, ...] = ()
    colors: tuple[str, ...] = ()
    on: tuple[str, ...] = ()
    surface: bool = False
    tall: bool = False
    movable: bool = False
    similar: tuple[str, ...] = ()
    synonyms: tuple[str, ...] = ()
    urgency: Urgency = "low"
    plural: str = ""
    elevation: float = 0.0
    extra: dict[str, str] = field(default_factory=dict)
    kind: Kind = "object"

    @property
    def plural_name(self) -> str:
        return self.plural or (self.name + "s")


@dataclass(frozen=True, slots=True, eq=False)
class Vocabulary:
    """The categories in use, with the room types, colours and state pairs they are written in.

    ``user`` names the categories a user's file added; of those, ``in_houses`` the ones its file lets
    into generated houses (the others only name things, e.g. for a dataset the user wrote).
    ``digest`` identifies the whole table (categories, priors, order) for run manifests.
    """

    categories: Mapping[str, Category]
    room_types: tuple[str, ...]
    colors: tuple[str, ...]
    state_pairs: tuple[tuple[str, str], ...]
    user: frozenset[str] = frozenset()
    in_houses: frozenset[str] = frozenset()
    sources: tuple[str, ...] = ()
    digest: str = ""

    def __eq__(self, other: object) -> bool:  # the digest covers every field that matters
        return isinstance(other, Vocabulary) and other.digest == self.digest

    def __hash__(self) -> int:
        return hash(self.digest)

    def category(self, name: str) -> Category:
        try:
            return self.categories[name]
        except KeyError:
            raise UnknownNameError("object category", name, self.categories) from None

    def world_categories(self) -> tuple[Category, ...]:
        """The categories generated houses are drawn from: the built-in ones and the user's ``in_houses``."""
        return tuple(c for n, c in self.categories.items() if n not in self.user or n in self.in_houses)

    def opposite_state(self, state: str) -> str:
        for a, b in self.state_pairs:
            if state == a:
                return b
            if state == b:
                return a
        raise UnknownNameError("state", state, [s for pair in self.state_pairs for s in pair])

    @property
    def is_builtin(self) -> bool:
        return not self.user

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:  # a mapping proxy does not pickle; its dict does
        return _rebuild, (dict(self.categories), self.room_types, self.colors, self.state_pairs, self.user,
                          self.in_houses, self.sources, self.digest)


def _rebuild(categories: dict[str, Category], *rest: Any) -> Vocabulary:
    return Vocabulary(MappingProxyType(categories), *rest)


# ================================================================================================ loading
_FIELDS = frozenset({"kind", "size", "placement", "rooms", "count", "states", "colors", "on", "surface", "tall",
                     "movable", "similar", "synonyms", "urgency", "plural", "elevation", "extra"})
_USER_FIELDS = _FIELDS | {"name", "in_houses"}
_PLAIN_WORDS = re.compile(r"^[a-z0-9][a-z0-9 '\-]*[a-z0-9]$|^[a-z0-9]$")
_MAX_SIZE_M = 50.0
_MAX_COUNT = 50


def _fail(where: str, entry: str, fld: str, reason: str) -> VocabularyError:
    return VocabularyError(where, entry, fld, reason)


def _words(value: Any, where: str, entry: str, fld: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise _fail(where, entry, fld, f"must be a list of strings, got {value!r:.60}")
    return tuple(value)


def _number(value: Any, where: str, entry: str, fld: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(where, entry, fld, f"must be a finite number, got {value!r:.60}")
    return float(value)


def _category(name: str, raw: Any, where: str, room_types: tuple[str, ...], colors: tuple[str, ...],
              states: frozenset[str], allowed: frozenset[str]) -> Category:
    """One entry checked field by field; the first problem found is raised naming the field."""
    entry = f"category {name!r}"
    if not isinstance(raw, dict):
        raise _fail(where, entry, "", "must be a table of fields")
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise _fail(where, entry, unknown[0], f"unknown field (known: {', '.join(sorted(allowed))})")
    if not _PLAIN_WORDS.match(name):
        raise _fail(where, entry, "name", "must be plain lower-case words (letters, digits, spaces, ' and -)")
    for required in ("size", "placement", "rooms"):
        if required not in raw:
            what = {"size": "[x, y, height] in metres", "placement": f"one of {', '.join(PLACEMENTS)}",
                    "rooms": "a table room type -> prior in [0, 1] (may be empty)"}[required]
            raise _fail(where, entry, required, f"missing: every category needs a {required} ({what})")
    size = raw["size"]
    if not isinstance(size, list) or len(size) != 3:
        raise _fail(where, entry, "size", f"must be [x, y, height] in metres, got {size!r:.60}")
    dims = tuple(_number(v, where, entry, "size") for v in size)
    if not all(0.0 < v <= _MAX_SIZE_M for v in dims):
        raise _fail(where, entry, "size", f"each length must be in (0, {_MAX_SIZE_M:g}] metres, got {list(dims)}")
    placement = raw["placement"]
    if placement not in PLACEMENTS:
        raise _fail(where, entry, "placement", f"must be one of {', '.join(PLACEMENTS)}, got {placement!r:.60}")
    kind = raw.get("kind", "object")
    if kind not in KINDS:
        raise _fail(where, entry, "kind", f"must be one of {', '.join(KINDS)}, got {kind!r:.60}")
    rooms_raw = raw["rooms"]
    if not isinstance(rooms_raw, dict):
        raise _fail(where, entry, "rooms", "must be a table room type -> prior in [0, 1]")
    rooms: dict[str, float] = {}
    for room, p in rooms_raw.items():
        if room not in room_types:
            raise _fail(where, entry, f"rooms.{room}", f"unknown room type {room!r} (known: {', '.join(room_types)})")
        prior = _number(p, where, entry, f"rooms.{room}")
        if not 0.0 <= prior <= 1.0:
            raise _fail(where, entry, f"rooms.{room}", f"prior must be in [0, 1], got {prior:g}")
        rooms[room] = prior
    count = raw.get("count", [1, 1])
    if (not isinstance(count, list) or len(count) != 2 or not all(isinstance(v, int) and not isinstance(v, bool)
                                                               for v in count)
            or not 1 <= count[0] <= count[1] <= _MAX_COUNT):
        raise _fail(where, entry, "count",
                    f"must be [min, max] with 1 <= min <= max <= {_MAX_COUNT}, got {count!r:.60}")
    st = _words(raw.get("states", []), where, entry, "states")
    bad = [s for s in st if s not in states]
    if bad:
        raise _fail(where, entry, "states", f"unknown state {bad[0]!r} (known: {', '.join(sorted(states))})")
    col = _words(raw.get("colors", []), where, entry, "colors")
    bad = [c for c in col if c not in colors]
    if bad:
        raise _fail(where, entry, "colors", f"unknown colour {bad[0]!r} (known: {', '.join(colors)})")
    on = _words(raw.get("on", []), where, entry, "on")
    if placement == "surface" and not on:
        raise _fail(where, entry, "on", "a category placed on a surface needs the categories it stands on")
    flags = {}
    for flag in ("surface", "tall", "movable", "in_houses"):
        v = raw.get(flag, False)
        if not isinstance(v, bool):
            raise _fail(where, entry, flag, f"must be true or false, got {v!r:.60}")
        flags[flag] = v
    similar = _words(raw.get("similar", []), where, entry, "similar")
    synonyms = _words(raw.get("synonyms", []), where, entry, "synonyms")
    for s in synonyms:
        if not _PLAIN_WORDS.match(s):
            raise _fail(where, entry, "synonyms", f"{s!r} is not plain lower-case words")
    urgency = raw.get("urgency", "low")
    if urgency not in _URGENCIES:
        raise _fail(where, entry, "urgency", f"must be one of {', '.join(_URGENCIES)}, got {urgency!r:.60}")
    plural = raw.get("plural", "")
    if not isinstance(plural, str) or (plural and not _PLAIN_WORDS.match(plural)):
        raise _fail(where, entry, "plural", f"must be plain lower-case words, got {plural!r:.60}")
    elevation = _number(raw.get("elevation", 0.0), where, entry, "elevation")
    if not 0.0 <= elevation <= _MAX_SIZE_M:
        raise _fail(where, entry, "elevation", f"must be in [0, {_MAX_SIZE_M:g}] metres, got {elevation:g}")
    extra = raw.get("extra", {})
    if not isinstance(extra, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in extra.items()):
        raise _fail(where, entry, "extra", "must be a table of strings")
    return Category(name=name, size=dims, placement=placement, rooms=rooms, count=(count[0], count[1]), states=st,
                    colors=col, on=on, surface=flags["surface"], tall=flags["tall"], movable=flags["movable"],
                    similar=similar, synonyms=synonyms, urgency=urgency, plural=plural, elevation=elevation,
                    extra=dict(extra), kind=kind)


def _entries(data: Any, where: str) -> list[tuple[str, Any]]:
    """(name, fields) of each category: ``[category.NAME]`` tables or ``[[category]]`` with a ``name``."""
    if not isinstance(data, dict):
        raise _fail(where, "", "", "must be a TOML document")
    unknown = sorted(set(data) - {"category", "room_types", "colors", "state_pairs"})
    if unknown:
        raise _fail(where, "", unknown[0], "unknown top-level key (known: category, room_types, colors, state_pairs)")
    raw = data.get("category", {})
    if isinstance(raw, dict):
        return list(raw.items())
    if not isinstance(raw, list):
        raise _fail(where, "", "category", "must be [category.NAME] tables or [[category]] entries")
    out, seen = [], set()
    for i, entry in enumerate(raw):
        name = entry.get("name") if isinstance(entry, dict) else None
        if not isinstance(name, str) or not name:
            raise _fail(where, f"category #{i + 1}", "name", "missing: every [[category]] entry needs a name")
        if name in seen:
            raise _fail(where, f"category {name!r}", "name", f"duplicate name {name!r} in this file")
        seen.add(name)
        out.append((name, {k: v for k, v in entry.items() if k != "name"}))
    return out


def _check_references(cats: Mapping[str, Category], names: list[str], where: str) -> None:
    """``on`` supports and ``similar`` labels name known categories; no synonym is another's name."""
    for name in names:
        c = cats[name]
        entry = f"category {name!r}"
        for fld, refs in (("on", c.on), ("similar", c.similar)):
            bad = [r for r in refs if r not in cats or r == name]
            if bad:
                raise _fail(where, entry, fld, f"{bad[0]!r} is not another category of the vocabulary")
        clash = [s for s in c.synonyms if s in cats and s != name]
        if clash:
            raise _fail(where, entry, "synonyms", f"{clash[0]!r} is the name of another category")


def _digest(cats: Mapping[str, Category], room_types: tuple[str, ...], colors: tuple[str, ...],
            pairs: tuple[tuple[str, str], ...], in_houses: frozenset[str]) -> str:
    rows = [[c.name, c.kind, list(c.size), c.placement, sorted(c.rooms.items()), list(c.count), list(c.states),
             list(c.colors), list(c.on), c.surface, c.tall, c.movable, list(c.similar), list(c.synonyms), c.urgency,
             c.plural, c.elevation, sorted(c.extra.items()), c.name in in_houses] for c in cats.values()]
    blob = json.dumps([list(room_types), list(colors), [list(p) for p in pairs], rows], separators=(",", ":"))
    return "sha256:" + hashlib.sha256(blob.encode()).hexdigest()


def parse_vocabulary(data: Any, where: str, base: Vocabulary | None = None) -> Vocabulary:
    """A vocabulary from a parsed TOML document; with ``base``, the document adds categories to it
    (a user's file: no room types, colours or states of its own, no name that ``base`` has)."""
    if base is None:
        room_types = tuple(_words(data.get("room_types", []), where, "", "room_types"))
        colors = tuple(_words(data.get("colors", []), where, "", "colors"))
        pairs_raw = data.get("state_pairs", [])
        if not isinstance(pairs_raw, list) or not all(isinstance(p, list) and len(p) == 2 for p in pairs_raw):
            raise _fail(where, "", "state_pairs", "must be a list of [state, opposite] pairs")
        pairs = tuple((str(a), str(b)) for a, b in pairs_raw)
        if not room_types:
            raise _fail(where, "", "room_types", "missing: the built-in vocabulary lists its room types")
        allowed = _FIELDS
    else:
        for key in ("room_types", "colors", "state_pairs"):
            if key in data:
                raise _fail(where, "", key, "a user's vocabulary adds categories only; room types, colours and "
                                            "states are the built-in ones")
        room_types, colors, pairs = base.room_types, base.colors, base.state_pairs
        allowed = _USER_FIELDS
    states = frozenset(s for p in pairs for s in p)
    cats: dict[str, Category] = dict(base.categories) if base is not None else {}
    added, in_houses = [], set()
    for name, raw in _entries(data, where):
        if name in cats:
            raise _fail(where, f"category {name!r}", "name",
                        f"duplicate name: {name!r} is already a category of the built-in vocabulary")
        cats[name] = _category(name, raw, where, room_types, colors, states, allowed)
        added.append(name)
        if base is not None and raw.get("in_houses", False):
            in_houses.add(name)
    if not added:
        raise _fail(where, "", "category", "no categories: the file adds none")
    _check_references(cats, added, where)
    user = (base.user if base else frozenset()) | (frozenset(added) if base is not None else frozenset())
    houses = (base.in_houses if base else frozenset()) | frozenset(in_houses)
    sources = (*(base.sources if base else ()), where)
    return Vocabulary(categories=MappingProxyType(cats), room_types=room_types, colors=colors, state_pairs=pairs,
                      user=user, in_houses=houses, sources=sources,
                      digest=_digest(cats, room_types, colors, pairs, houses))


def _read_toml(path: Path, where: str) -> Any:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise _fail(where, "", "", f"cannot read the file: {exc.strerror or exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise _fail(where, "", "", f"not valid TOML: {exc}") from exc


@functools.cache
def builtin_vocabulary() -> Vocabulary:
    """The built-in household vocabulary (``coneqsa/data/household.toml``), loaded and validated once."""
    ref = resources.files("coneqsa") / "data" / "household.toml"
    with resources.as_file(ref) as path:
        return parse_vocabulary(_read_toml(Path(path), "household.toml"), "household.toml")


def load_vocabulary(path: str | Path | None, base: Vocabulary | None = None) -> Vocabulary:
    """The built-in vocabulary (or ``base``) with a user's file of extra categories added; ``None``: unchanged.

    Errors are one line naming the file, the entry and the field (``VocabularyError``)."""
    start = base if base is not None else builtin_vocabulary()
    if path is None:
        return start
    p = Path(path)
    return parse_vocabulary(_read_toml(p, str(p)), str(p), base=start)


# ================================================================================================ names
_BUILTIN = builtin_vocabulary()
ROOM_TYPES: tuple[str, ...] = _BUILTIN.room_types
COLORS: tuple[str, ...] = _BUILTIN.colors
#: Binary states; a question "Is the X on?" has the other member of its pair as the alternative.
STATE_PAIRS: tuple[tuple[str, str], ...] = _BUILTIN.state_pairs
#: The built-in categories by name (read-only), in the data file's order.
CATEGORIES: Mapping[str, Category] = _BUILTIN.categories


def opposite_state(state: str) -> str:
    return _BUILTIN.opposite_state(state)


def category(name: str) -> Category:
    """The category named ``name``; an unknown name lists the known ones."""
    return _BUILTIN.category(name)


def category_names() -> tuple[str, ...]:
    return tuple(CATEGORIES)
