"""The reasoner's own commonsense: where household things are usually found, and which look alike.

The default belief is package data (``data/commonsense_minilm.json``) built offline by
``scripts/build_commonsense.py`` from a public sentence model (MiniLM): each thing's name against each
room's, calibrated into the chance of finding at least one in a room of that kind with constants fitted
to a few general-knowledge facts written in that script. It reads the world's thing *names* only, never
its room priors or detector confusions (the house generator draws each house around those), so the
agent's belief errs where a language model errs (a guitar "in the kitchen"). ``Commonsense.from_table``
is the seam for another source (a model's reasoner may supply its own); ``Commonsense.flat()`` knows
nothing (every room equally likely): the ``blind`` floor method guesses with it. The world's own table,
for the ``coneqsa-world-priors`` bound only, is built in ``runtime/oracle.py``.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from types import MappingProxyType
from typing import Any

from coneqsa.catalog import ROOM_TYPES
from coneqsa.errors import Problem, ValidationError

#: Room priors and co-occurrences a table remembers (each a pure function of its two names).
_MEMO_KEPT = 65536
#: The shipped belief, in the package's data folder.
DATA_FILE = "commonsense_minilm.json"

__all__ = ["DATA_FILE", "UNLISTED", "Commonsense", "shipped", "shipped_home_rooms", "shipped_lookalikes",
           "shipped_similar_labels"]

#: Any thing the table does not list, or a room it cannot place: people leave things anywhere.
UNLISTED = 0.02


@functools.cache
def shipped() -> Mapping[str, Any]:
    """The shipped file's content (header, rooms, confusions), read once per process."""
    text = (resources.files("coneqsa") / "data" / DATA_FILE).read_text(encoding="utf-8")
    body = json.loads(text)
    problems = [Problem(f"coneqsa/data/{DATA_FILE}", key, "missing") for key in ("header", "rooms", "confusions")
                if not isinstance(body.get(key), dict)]
    for thing, row in body.get("rooms", {}).items():
        for room, p in row.items():
            if not (isinstance(p, int | float) and 0.0 <= p <= 1.0):
                problems.append(Problem(f"coneqsa/data/{DATA_FILE}", f"rooms.{thing}.{room}",
                                        f"must be a probability in [0, 1], got {p!r}"))
    if problems:
        raise ValidationError("invalid commonsense data", problems)
    return body


def shipped_lookalikes(thing: str | None) -> tuple[str, ...]:
    """The shipped belief's look-alikes of ``thing`` (the labels a detector may give it instead)."""
    return tuple(shipped()["confusions"].get(thing, ())) if thing is not None else ()


@functools.cache
def shipped_similar_labels() -> Mapping[str, frozenset[str]]:
    """The shipped look-alikes, symmetric: the labels Group Memory's object map may merge."""
    return MappingProxyType(Commonsense.default().similar_labels())


@functools.cache
def shipped_home_rooms() -> Mapping[str, str]:
    """The shipped belief's home rooms (``Commonsense.home_room``) of every thing that has one."""
    cs = Commonsense.default()
    return MappingProxyType({t: room for t in cs.table if (room := cs.home_room(t)) is not None})


def _frozen(table: Mapping[str, Mapping[str, float]]) -> Mapping[str, Mapping[str, float]]:
    return MappingProxyType({str(k).strip().lower(): MappingProxyType({str(r).strip().lower(): float(p)
                                                                       for r, p in v.items()})
                             for k, v in table.items()})


def _room_type(room: str) -> str | None:
    """The room type a room name names: "guest bathroom" -> "bathroom"; None if none does."""
    for t in sorted(ROOM_TYPES, key=len, reverse=True):
        if t in room:
            return t
    return None


@dataclass(frozen=True, slots=True)
class Commonsense:
    """Where things are usually found: ``room_prior(thing, room)`` and ``cooccurrence(a, b)``.

    ``table`` maps a thing to the rooms (types, or names such as "child's bedroom") where people expect
    it, with the chance of finding one there; ``unlisted`` is the chance anywhere else.
    """

    table: Mapping[str, Mapping[str, float]]
    unlisted: float = UNLISTED
    #: A thing's look-alikes (labels a detector may give it), from the same source as the table.
    confusions: Mapping[str, tuple[str, ...]] = field(default_factory=lambda: MappingProxyType({}))
    # Answers already worked out (the table never changes): the reasoners ask the same pairs every step.
    _memo: dict[tuple[str, str, str], float] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def default(cls) -> Commonsense:
        """The shipped belief (``data/commonsense_minilm.json``, built from MiniLM): no model needed."""
        body = shipped()
        return cls.from_table(body["rooms"], confusions=body["confusions"])

    @classmethod
    def from_table(cls, table: Mapping[str, Mapping[str, float]], *, unlisted: float = UNLISTED,
                   confusions: Mapping[str, tuple[str, ...] | list[str]] | None = None) -> Commonsense:
        """A belief from any source: thing -> room (type or name) -> chance of at least one there, and
        optionally thing -> look-alike labels. Names are compared lowercased."""
        problems = [Problem("Commonsense.from_table", f"{t}.{r}", f"must be in [0, 1], got {p!r}")
                    for t, row in table.items() for r, p in row.items() if not 0.0 <= float(p) <= 1.0]
        if not 0.0 <= unlisted <= 1.0:
            problems.append(Problem("Commonsense.from_table", "unlisted", f"must be in [0, 1], got {unlisted!r}"))
        if problems:
            raise ValidationError("invalid commonsense table", problems)
        looks = MappingProxyType({str(k).lower(): tuple(str(x).lower() for x in v)
                                  for k, v in (confusions or {}).items()})
        return cls(_frozen(table), unlisted=float(unlisted), confusions=looks)

    @classmethod
    def flat(cls) -> Commonsense:
        """Knows nothing about homes: every thing equally likely in every room."""
        return cls(MappingProxyType({}), unlisted=0.5)

    def knows(self, thing: str | None) -> bool:
        return thing is not None and thing in self.table

    def lookalikes(self, thing: str | None) -> tuple[str, ...]:
        """Labels a detector may give ``thing`` instead (this belief's, never the world's confusions)."""
        return self.confusions.get(thing, ()) if thing is not None else ()

    def similar_labels(self) -> dict[str, frozenset[str]]:
        """The look-alikes made symmetric: what Group Memory's object map may merge, at a cost."""
        out: dict[str, set[str]] = {}
        for a, near in self.confusions.items():
            for b in near:
                out.setdefault(a, set()).add(b)
                out.setdefault(b, set()).add(a)
        return {k: frozenset(v) for k, v in out.items()}

    def home_room(self, thing: str) -> str | None:
        """The named room (not a bare type: "child's bedroom") the table rates likelier for ``thing`` than
        any other room, if there is one: the room a question about the thing also concerns (a crib)."""
        row = self.table.get(thing)
        if not row:
            return None
        best = max(row.values())
        named = sorted(r for r, p in row.items() if p == best and r not in ROOM_TYPES)
        return named[0] if named and all(p < best for r, p in row.items() if r in ROOM_TYPES) else None

    def room_prior(self, thing: str, room: str) -> float:
        """Chance of finding ``thing`` in a room called ``room``: a room's own name ("child's bedroom")
        when the table lists it, else its type ("guest bathroom" -> "bathroom"). A bare type stands for
        any room of that type, so it gets the highest expectation among them (a room labelled "bedroom"
        may be the child's bedroom where the teddy bear is)."""
        key = ("prior", thing, room)
        found = self._memo.get(key)
        if found is None:
            self._bound_memo()
            found = self._memo[key] = self._room_prior(thing, room)
        return found

    def _bound_memo(self) -> None:
        """Keeps the memo bounded: one table serves a whole process, whose labels a model may write freely."""
        if len(self._memo) >= _MEMO_KEPT:
            self._memo.clear()

    def _room_prior(self, thing: str, room: str) -> float:
        row = self.table.get(thing)
        if row is None:
            return self.unlisted
        name = room.strip().lower()
        if name in row and name not in ROOM_TYPES:
            return row[name]
        rtype = _room_type(name)
        if rtype is None:
            return self.unlisted
        if name != rtype:
            return row.get(rtype, self.unlisted)
        return max([row.get(rtype, self.unlisted)] + [v for k, v in row.items() if _room_type(k) == rtype])

    def cooccurrence(self, a: str, b: str) -> float:
        """Cosine similarity of two things' room expectations: how often they share a room."""
        key = ("cooccurrence", a, b)
        found = self._memo.get(key)
        if found is None:
            self._bound_memo()
            found = self._memo[key] = self._cooccurrence(a, b)
        return found

    def _cooccurrence(self, a: str, b: str) -> float:
        pa, pb = self.table.get(a), self.table.get(b)
        if not pa or not pb:
            return 0.0
        dot = sum(v * pb.get(k, 0.0) for k, v in pa.items())
        na = sum(v * v for v in pa.values()) ** 0.5
        nb = sum(v * v for v in pb.values()) ** 0.5
        return dot / (na * nb)
