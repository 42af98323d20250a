"""The questions a generated scene can host ("drafts"), read off its spec, one enumerator per kind of
template, and how two drafts relate (a shared object or room; one needing the other's answer).

A draft holds the true answer and what it rests on; the generator lays out its choices, gives it an
id and an arrival time. Everything here reads the scene spec: generator-side, never agent input.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from coneqsa.catalog import Category, Vocabulary, builtin_vocabulary
from coneqsa.dataset.slots import Cell
from coneqsa.dataset.templates import Template, state_phrase, state_subject, templates_for
from coneqsa.sim.spec import ObjectSpec, RoomSpec, SceneSpec

__all__ = [
    "Dependents",
    "Draft",
    "Enumerator",
    "Facts",
    "are_related",
    "capacities",
    "dependency_reason",
    "enumerate_drafts",
    "is_prerequisite",
    "needs_answer_of",
]

_NEXT_TO_GAP = 0.5
_NEAR_GAP = 1.5


# ============================================================================================ scene facts
def _plausible(cat: Category, room: RoomSpec) -> bool:
    """Whether a person would expect a ``cat`` object in ``room`` (its prior there is > 0)."""
    return cat.rooms.get(room.type, 0.0) > 0 or cat.extra.get("room_name") == room.name


def _gap(a: ObjectSpec, b: ObjectSpec) -> float:
    """Distance in metres between two footprints (0 when they touch or overlap)."""
    ax0, ay0, ax1, ay1 = a.footprint
    bx0, by0, bx1, by1 = b.footprint
    dx = max(bx0 - ax1, ax0 - bx1, 0.0)
    dy = max(by0 - ay1, ay0 - by1, 0.0)
    return math.hypot(dx, dy)


def _stands_on_floor(cats: Mapping[str, Category], o: ObjectSpec) -> bool:
    cat = cats.get(o.category)
    return cat is not None and cat.placement == "floor" and o.on is None and o.height > 0.05


class Facts:
    """What the scene spec says, indexed for asking questions about it, in the words of ``vocabulary``.

    ``pool`` is what distractors are drawn from: the built-in categories and the user's that this house
    holds, so that a category a user adds changes no question of a house without one."""

    def __init__(self, spec: SceneSpec, vocabulary: Vocabulary | None = None) -> None:
        self.spec = spec
        self.vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
        self.cats = self.vocab.categories
        held = {o.category for o in spec.objects}
        self.pool: dict[str, Category] = {n: c for n, c in self.cats.items() if n not in self.vocab.user or n in held}
        self.rooms = {r.id: r for r in spec.rooms}
        self.by_id = {o.id: o for o in spec.objects}
        self.by_cat: dict[str, list[ObjectSpec]] = {}
        self.by_room_cat: dict[tuple[str, str], list[ObjectSpec]] = {}
        self.on_top: dict[str, list[ObjectSpec]] = {}
        self.groups: dict[str, list[ObjectSpec]] = {}
        for o in spec.objects:
            self.by_cat.setdefault(o.category, []).append(o)
            self.by_room_cat.setdefault((o.room, o.category), []).append(o)
            if o.on is not None:
                self.on_top.setdefault(o.on, []).append(o)
            if o.group is not None:
                self.groups.setdefault(o.group, []).append(o)

    def ref(self, o: ObjectSpec) -> str | None:
        """A phrase naming ``o`` alone ("stove", "lamp in the office"); None when it would be ambiguous."""
        if len(self.by_cat[o.category]) == 1:
            return o.category
        if len(self.by_room_cat[o.room, o.category]) == 1:
            return f"{o.category} in the {self.rooms[o.room].name}"
        return None

    def room_name(self, o: ObjectSpec) -> str:
        return self.rooms[o.room].name


# ============================================================================================ drafts
@dataclass(frozen=True)
class Draft:
    """A question a scene can host, before its choices are laid out and it gets an id and a time.

    ``choice_kind`` is "yes_no", "count" or "pick"; for "pick" the distractors are drawn from the
    tiers in ``pool``, the first tier (the most plausible) first.
    """

    template: Template
    slots: dict[str, str]
    answer: str
    choice_kind: str
    targets: tuple[str, ...]
    rooms: tuple[str, ...]
    object_ids: tuple[str, ...]
    key: tuple[str, ...]
    subject: str | None = None
    pool: tuple[tuple[str, ...], ...] = ()
    weight: float = 1.0
    scope: tuple[str, str] | None = None  # (category, room id) an existence/counting question is about

    @property
    def polarity(self) -> str | None:
        return self.answer.lower() if self.choice_kind == "yes_no" else None


Enumerator = Callable[[Facts, Template, np.random.Generator], Iterator[Draft]]


def _yes_no(flag: bool) -> str:
    return "Yes" if flag else "No"


def _exists_room(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    for room in facts.spec.rooms:
        for cat in t.subjects:
            if not t.suits(cat, room.name):
                continue
            objs = facts.by_room_cat.get((room.id, cat), [])
            if objs or (cat in facts.pool and _plausible(facts.cats[cat], room)):
                yield Draft(t, {"obj": cat, "room": room.name}, _yes_no(bool(objs)), "yes_no", (cat,),
                             (room.id,), tuple(o.id for o in objs), ("exists", cat, room.id),
                             scope=(cat, room.id))


def _exists_house(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    for cat in t.subjects:
        objs = facts.by_cat.get(cat, [])
        if objs or (cat in facts.pool and any(_plausible(facts.cats[cat], r) for r in facts.spec.rooms)):
            yield Draft(t, {"obj": cat}, _yes_no(bool(objs)), "yes_no", (cat,),
                         tuple(sorted({o.room for o in objs})), tuple(o.id for o in objs),
                         ("exists", cat, ""))


def _count_weight(n: int) -> float:
    """Counts of three or more are favoured: a quarter of the answers must be able to stand fourth among
    four ascending counts, and the larger vocabulary offers many things there are one or two of."""
    return 6.0 if n >= 3 else 3.0 if n == 2 else 1.0


def _countable(cat: Category, n: int) -> bool:
    """Worth counting: several are here, or the category comes in numbers (chairs, cups, books)."""
    return n >= 2 or cat.count[1] >= 2


def _count_room(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    for (room_id, cat), objs in facts.by_room_cat.items():
        room = facts.rooms[room_id]
        if t.suits(cat, room.name) and _countable(facts.cats[cat], len(objs)):
            yield Draft(t, {"objs": facts.cats[cat].plural_name, "room": room.name}, str(len(objs)), "count",
                         (cat,), (room_id,), tuple(o.id for o in objs), ("count", cat),
                         weight=_count_weight(len(objs)), scope=(cat, room_id))


def _count_house(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    for cat, objs in facts.by_cat.items():
        if t.suits(cat) and _countable(facts.cats[cat], len(objs)):
            yield Draft(t, {"objs": facts.cats[cat].plural_name}, str(len(objs)), "count", (cat,),
                         tuple(sorted({o.room for o in objs})), tuple(o.id for o in objs), ("count", cat),
                         weight=_count_weight(len(objs)))


def _count_group(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    for group, members in facts.groups.items():
        anchor = facts.by_id.get(group)
        anchor_ref = facts.ref(anchor) if anchor is not None else None
        if anchor is None or anchor_ref is None:
            continue
        for cat in sorted({m.category for m in members}):
            if cat == anchor.category or not t.suits(cat) or facts.cats[cat].count[1] < 2:
                continue
            objs = [m for m in members if m.category == cat]
            yield Draft(t, {"objs": facts.cats[cat].plural_name, "anchor": anchor_ref}, str(len(objs)),
                         "count", (cat, anchor.category), (anchor.room,), tuple(o.id for o in objs),
                         ("count", cat), weight=_count_weight(len(objs)) * 2)


def _active_state(pairs: Sequence[tuple[str, str]], state: str) -> str:
    return next(pair[0] for pair in pairs if state in pair)


def _other_state(pairs: Sequence[tuple[str, str]], state: str) -> str:
    pair = next(p for p in pairs if state in p)
    return pair[1] if state == pair[0] else pair[0]


def _state(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    always_active = t.level == "high"  # safety questions ask about the dangerous state
    for o in facts.spec.objects:
        ref = facts.ref(o)
        if o.state is None or ref is None or not t.suits(o.category, facts.room_name(o)):
            continue
        pairs = facts.vocab.state_pairs
        active = _active_state(pairs, o.state)
        asked = active if always_active or rng.random() < 0.5 else _other_state(pairs, active)
        slots = {"obj": state_subject(o.category, ref, asked), "state": state_phrase(o.category, asked)}
        yield Draft(t, slots, _yes_no(o.state == asked),
                     "yes_no", (o.category,), (o.room,), (o.id,), ("state", o.id), subject=o.id)


def _color(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    for o in facts.spec.objects:
        ref = facts.ref(o)
        if o.color is None or ref is None or not t.suits(o.category, facts.room_name(o)):
            continue
        own = tuple(c for c in facts.cats[o.category].colors if c != o.color)
        rest = tuple(c for c in facts.vocab.colors if c != o.color and c not in own)
        yield Draft(t, {"obj": ref}, o.color, "pick", (o.category,), (o.room,), (o.id,), ("color", o.id),
                     subject=o.id, pool=(own, rest))


def _where(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    names = [r.name for r in facts.spec.rooms]
    absent = tuple(n for n in facts.vocab.room_types if n not in names)
    for cat in t.subjects:
        objs = facts.by_cat.get(cat, [])
        if len(objs) != 1:
            continue
        o = objs[0]
        here = facts.room_name(o)
        others = tuple(n for n in names if n != here)
        yield Draft(t, {"obj": cat}, here, "pick", (cat,), (o.room,), (o.id,), ("where", o.id), subject=o.id,
                     pool=(others, absent))


def _support_pool(pool: Mapping[str, Category], answer_cats: set[str], support: ObjectSpec,
                  devices_only: bool) -> tuple[tuple[str, ...], ...]:
    """Plausible wrong answers to "what is on ``support``": things that could stand there but do not."""
    def ok(c: str) -> bool:
        cat = pool[c]
        return (c not in answer_cats and cat.placement == "surface" and cat.kind == "object"
                and (not devices_only or bool(cat.states)))
    fits = tuple(c for c in pool if ok(c) and support.category in pool[c].on)
    rest = tuple(c for c in pool if ok(c) and c not in fits)
    return (fits, rest)


def _on_top(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    devices_only = t.kind == "on_top_device"
    for support_id, items in facts.on_top.items():
        s = facts.by_id[support_id]
        ref = facts.ref(s)
        if ref is None or not t.suits(s.category, facts.room_name(s)):
            continue
        on_cats = {o.category for o in items}
        eligible = sorted(c for c in on_cats if facts.cats[c].kind in ("object", "light")
                          and (not devices_only or facts.cats[c].states))
        if not eligible:
            continue
        answer = eligible[int(rng.integers(len(eligible)))]
        yield Draft(t, {"obj": ref}, answer, "pick", (s.category,), (s.room,),
                     (s.id, *(o.id for o in items if o.category == answer)), ("on", s.id), subject=s.id,
                     pool=_support_pool(facts.pool, on_cats, s, devices_only))


def _under(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    for o in facts.spec.objects:
        ref = facts.ref(o)
        if o.on is None or ref is None or not t.suits(o.category, facts.room_name(o)):
            continue
        support = facts.by_id[o.on].category
        fits = tuple(c for c in facts.cats[o.category].on if c != support and c in facts.pool)
        rest = tuple(c for c, cat in facts.pool.items() if cat.surface and c != support and c not in fits)
        yield Draft(t, {"obj": ref}, support, "pick", (o.category,), (o.room,), (o.id, o.on),
                     ("under", o.id), subject=o.id, pool=(fits, rest))


def _next_to(facts: Facts, t: Template, rng: np.random.Generator) -> Iterator[Draft]:
    for x in facts.spec.objects:
        ref = facts.ref(x)
        if not _stands_on_floor(facts.cats, x) or ref is None or not t.suits(x.category, facts.room_name(x)):
            continue
        same_room = [o for o in facts.spec.objects if o.room == x.room and o.id != x.id]
        close = sorted((_gap(x, o), o.id, o) for o in same_room
                        if _stands_on_floor(facts.cats, o) and o.category != x.category and _gap(x, o) <= _NEXT_TO_GAP)
        if not close:
            continue
        nearest = close[0][2]
        near = {o.category for o in same_room if _gap(x, o) <= _NEAR_GAP} | {x.category}
        room = facts.rooms[x.room]
        fits = tuple(c for c, cat in facts.pool.items()
                     if cat.placement == "floor" and cat.kind == "object" and c not in near and _plausible(cat, room))
        rest = tuple(c for c, cat in facts.pool.items() if cat.placement == "floor" and cat.kind == "object"
                     and c not in near and c not in fits)
        yield Draft(t, {"obj": ref}, nearest.category, "pick", (x.category,), (x.room,), (x.id, nearest.id),
                     ("next", x.id), subject=x.id, pool=(fits, rest))


_ENUMERATORS: dict[str, Enumerator] = {
    "exists_room": _exists_room, "exists_house": _exists_house,
    "count_room": _count_room, "count_house": _count_house, "count_group": _count_group,
    "state": _state, "color": _color, "where": _where,
    "on_top": _on_top, "on_top_device": _on_top, "under": _under, "next_to": _next_to,
}


def enumerate_drafts(facts: Facts, cells: Sequence[Cell], rng: np.random.Generator) -> dict[Cell, list[Draft]]:
    """Every draft the scene can host for each cell, template by template (``rng`` is drawn in that order)."""
    out: dict[Cell, list[Draft]] = {}
    for cell in cells:
        out[cell] = [d for t in templates_for(*cell, facts.vocab) for d in _ENUMERATORS[t.kind](facts, t, rng)]
    return out


def capacities(drafts: dict[Cell, list[Draft]]) -> dict[Cell, int]:
    """How many distinct questions (by ``key``) each cell can host."""
    return {cell: len({d.key for d in ds}) for cell, ds in drafts.items()}


# ============================================================================================ relations
def are_related(a: Draft, b: Draft) -> bool:
    """Two questions of one household are related when they share an object category or a room."""
    return bool(set(a.targets) & set(b.targets)) or bool(set(a.rooms) & set(b.rooms))


def is_prerequisite(d: Draft) -> bool:
    """Whether another question may need this one's answer: where an object is, or that one is in a room."""
    if d.template.kind == "where":
        return True
    return d.template.kind == "exists_room" and d.answer == "Yes"


def needs_answer_of(dependent: Draft, prereq: Draft) -> bool:
    """Whether answering ``dependent`` needs what ``prereq`` finds (where the object is, that it is there)."""
    kind = dependent.template.kind
    if kind in ("state", "color", "under"):
        return dependent.subject is not None and dependent.subject in prereq.object_ids
    if kind == "count_room" and prereq.template.kind == "exists_room":
        return dependent.scope == prereq.scope
    return False


_SUBJECT_KINDS = ("state", "color", "under")


class Dependents:
    """The drafts of one list that need a given draft's answer (``needs_answer_of``), in list order, found
    through an index of the list by subject and scope rather than by testing every draft."""

    def __init__(self, drafts: Sequence[Draft]) -> None:
        self._drafts = tuple(drafts)
        self._by_subject: dict[str, list[int]] = {}
        self._by_scope: dict[tuple[str, str] | None, list[int]] = {}
        for i, d in enumerate(self._drafts):
            if d.template.kind in _SUBJECT_KINDS and d.subject is not None:
                self._by_subject.setdefault(d.subject, []).append(i)
            elif d.template.kind == "count_room":
                self._by_scope.setdefault(d.scope, []).append(i)

    def of(self, prereq: Draft) -> list[Draft]:
        """``[d for d in drafts if needs_answer_of(d, prereq)]``."""
        hits = {i for oid in prereq.object_ids for i in self._by_subject.get(oid, ())}
        if prereq.template.kind == "exists_room":
            hits.update(self._by_scope.get(prereq.scope, ()))
        return [self._drafts[i] for i in sorted(hits)]


def dependency_reason(prereq: Draft) -> str:
    if prereq.template.kind == "where":
        return "needs the location of the object it asks about"
    return "needs to know that the object is in the room"
