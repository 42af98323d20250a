"""The reasoner's own commonsense: where household things are usually found, written from general knowledge.

This table is the agent's belief, written independently of the catalog's room priors (which are the
world's: the house generator draws each house around them). It uses a coarse verbal scale, like a
person asked "would you find a kettle in a dining room?", and it knows a few rooms by name (a crib is
in a child's bedroom). Nothing here describes a particular scene. ``Commonsense.flat()`` knows nothing
(every room equally likely): the ``blind`` floor method guesses with it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from coneqsa.catalog import ROOM_TYPES

#: Room priors and co-occurrences a table remembers (each a pure function of its two names).
_MEMO_KEPT = 65536

__all__ = ["LEVELS", "UNLISTED", "Commonsense"]

#: The verbal scale, as the chance of finding at least one in a room of that kind.
LEVELS: Mapping[str, float] = MappingProxyType(
    {"always": 0.9, "usually": 0.65, "often": 0.4, "sometimes": 0.2, "rarely": 0.07})
#: Any room the table does not list for a thing: people leave things anywhere.
UNLISTED = 0.02

# One entry per thing: "thing: room = level; room = level", continued on indented lines. Room keys are
# room types, or a room's name when it matters ("child's bedroom"). Written from general knowledge
# of homes, not from the catalog.
_TABLE = """
refrigerator: kitchen = always; laundry room = rarely; dining room = rarely
stove: kitchen = always
oven: kitchen = usually
dishwasher: kitchen = often
kitchen counter: kitchen = always; laundry room = rarely
sink: kitchen = always; bathroom = always; laundry room = sometimes
microwave: kitchen = always; office = rarely; living room = rarely
kettle: kitchen = usually; dining room = sometimes; office = rarely; bedroom = rarely
toaster: kitchen = often
cabinet: kitchen = always; bathroom = usually; laundry room = often; hallway = sometimes; office = often;
    dining room = sometimes; living room = sometimes
fire extinguisher: kitchen = sometimes; hallway = sometimes; laundry room = rarely; office = rarely
trash can: kitchen = always; office = usually; bathroom = usually; bedroom = sometimes; living room = sometimes
dining table: dining room = always; kitchen = often; living room = sometimes
chair: dining room = always; kitchen = often; bedroom = sometimes; office = sometimes; living room = sometimes
vase: living room = often; dining room = often; hallway = sometimes; bedroom = sometimes; kitchen = rarely
candle: living room = often; dining room = often; bathroom = sometimes; bedroom = sometimes
cup: kitchen = usually; dining room = often; office = often; living room = often; bedroom = sometimes
sofa: living room = always; office = rarely; bedroom = rarely
armchair: living room = usually; bedroom = sometimes; office = rarely
coffee table: living room = usually
tv stand: living room = usually; bedroom = sometimes
tv: living room = usually; bedroom = often; kitchen = rarely
bookshelf: living room = often; office = usually; bedroom = often; hallway = rarely; child's bedroom = usually
floor lamp: living room = often; bedroom = sometimes; office = sometimes
plant: living room = usually; hallway = sometimes; office = often; dining room = sometimes; kitchen = sometimes;
    bedroom = sometimes; bathroom = rarely
remote control: living room = usually; bedroom = sometimes
rug: living room = usually; bedroom = often; hallway = often; dining room = sometimes; bathroom = sometimes
space heater: living room = rarely; bedroom = sometimes; office = sometimes; bathroom = sometimes
fan: bedroom = often; living room = sometimes; office = sometimes; kitchen = rarely
guitar: living room = sometimes; bedroom = sometimes; office = rarely
bed: bedroom = always
nightstand: bedroom = always
wardrobe: bedroom = usually; hallway = sometimes
dresser: bedroom = usually; child's bedroom = usually
crib: child's bedroom = usually; bedroom = rarely
teddy bear: child's bedroom = always; bedroom = rarely; living room = rarely
table lamp: bedroom = usually; living room = often; office = often; hallway = rarely
window: living room = always; bedroom = always; kitchen = usually; office = usually; dining room = usually;
    bathroom = often; laundry room = often; hallway = sometimes
toilet: bathroom = always
bathtub: bathroom = often
shower: bathroom = usually
towel: bathroom = always; laundry room = often; kitchen = sometimes; bedroom = rarely
mirror: bathroom = always; bedroom = often; hallway = often; living room = sometimes
first aid kit: bathroom = often; kitchen = sometimes; hallway = rarely; laundry room = rarely
desk: office = always; bedroom = often; child's bedroom = often; living room = rarely
office chair: office = always; bedroom = sometimes
laptop: office = usually; bedroom = often; living room = often; dining room = sometimes; kitchen = rarely
monitor: office = usually; bedroom = sometimes
printer: office = often; bedroom = rarely; hallway = rarely
book: living room = often; bedroom = usually; office = usually; dining room = rarely
backpack: bedroom = often; hallway = often; office = sometimes; living room = sometimes; child's bedroom = usually
shoe rack: hallway = usually; bedroom = rarely
coat rack: hallway = often
umbrella: hallway = often
suitcase: bedroom = sometimes; hallway = rarely
smoke detector: hallway = usually; kitchen = often; bedroom = often; living room = sometimes
washing machine: laundry room = always; bathroom = sometimes; kitchen = sometimes
dryer: laundry room = usually; bathroom = rarely
laundry basket: laundry room = usually; bedroom = often; bathroom = often
ironing board: laundry room = often; bedroom = rarely
iron: laundry room = often; bedroom = rarely
vacuum cleaner: hallway = sometimes; laundry room = sometimes; living room = rarely; bedroom = rarely
toolbox: laundry room = sometimes; hallway = rarely
"""


def _parse(text: str) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    entries: list[str] = []
    for line in text.strip().splitlines():
        if line.startswith(" ") and entries:
            entries[-1] += line
        else:
            entries.append(line)
    for line in entries:
        thing, _, rest = line.partition(":")
        row = {}
        for part in rest.split(";"):
            room, _, level = part.partition("=")
            row[room.strip()] = LEVELS[level.strip()]
        out[thing.strip()] = row
    return out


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
    # Answers already worked out (the table never changes): the reasoners ask the same pairs every step.
    _memo: dict[tuple[str, str, str], float] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def default(cls) -> Commonsense:
        """The table above."""
        return cls(MappingProxyType({k: MappingProxyType(v) for k, v in _parse(_TABLE).items()}))

    @classmethod
    def flat(cls) -> Commonsense:
        """Knows nothing about homes: every thing equally likely in every room."""
        return cls(MappingProxyType({}), unlisted=0.5)

    def knows(self, thing: str | None) -> bool:
        return thing is not None and thing in self.table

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
