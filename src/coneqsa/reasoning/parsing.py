"""The offline Parser: question text (and its choices) to kind, targets, object, room, scope and urgency.

It reads only the text and the four choices, never the annotated urgency, category or answer. Object
words are resolved against the catalog (names, synonyms, plurals, and a few everyday aliases such as
"gas" for the stove), rooms against the room types (and aliases such as "lounge"), longest phrase
first, so "coffee table" beats "table" and "office chair" beats "office".

Kind, first rule that fires:
  counting  "how many", "number of", "count";
  color     "what/which colo(u)r", "colo(u)r of";
  location  "where", "which/what room", "in which", "which part of";
  state     a state word: off, open, closed, shut, running, working, lit, burning, boiling, plugged in,
            and "on" when it means switched on (not followed by a noun phrase: "Is the TV on?",
            "Is the stove on in the kitchen?", but not "Is the cup on the table?");
  relation  a "what/which" question with a spatial phrase (on, on top of, next to, beside, near,
            under, above, behind, in front of, inside, around), or a yes/no question relating two
            named objects ("Is the remote on the sofa?");
  existence "is there", "are there", "do we have", "does ... have", "can you see/find";
  color     a yes/no question with a colour after the object ("Is the bathtub white?");
  otherwise from the choices (numbers: counting, colours: color, room types: location), else existence.

Scope, first rule that fires:
  1. a house-wide word (house, home, apartment, anywhere, everywhere, whole, any/every room): global;
  2. a room is named ("in the kitchen", "the child's bedroom"): local;
  3. a location question: global (finding the object is a search of the house);
  4. a reference object anchors the question ("around the dining table", "on the desk"): local;
  5. existence or counting with no place named ("Is there a bathtub?"): global;
  6. state, color or relation of one definite object ("Is the stove on?"): local; of a plural or
     quantified object ("Are any windows open?"), or of no named object: global.

Targets: every object category and room named, plus the room a category implies in the catalog (a
crib implies the child's bedroom). ``object`` is the subject when one is named, else the reference
object ("What is on the coffee table?" -> coffee table); ``landmark`` is the reference object when the
subject is also named ("How many chairs are around the dining table?" -> chair, dining table).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, Literal

from coneqsa.catalog import CATEGORIES, COLORS, ROOM_TYPES
from coneqsa.errors import Problem, ValidationError
from coneqsa.reasoning.urgency import UrgencyClassifier, UrgencyEstimator, tokenize

__all__ = ["KINDS", "ParsedQuestion", "Parser", "parse_question"]

Kind = Literal["existence", "counting", "state", "color", "location", "relation"]
KINDS: Final[tuple[str, ...]] = ("existence", "counting", "state", "color", "location", "relation")


@dataclass(frozen=True, slots=True)
class ParsedQuestion:
    """What the Parser extracts from one question (see the module docstring for the rules).

    ``room`` is the room as named ("child's bedroom"), ``room_type`` its type ("bedroom").
    ``attribute`` is the asked state ("on", "off", "open", "closed"), "color" for colour questions, or a
    qualifier of the object in other kinds ("How many red chairs" -> "red"). ``urgency`` is an estimate.
    ``asks`` tells a relation question's unknown side: "subject" for "What is on the coffee table?"
    (object = the reference, coffee table), "reference" for "What is the laptop standing on?" (object =
    laptop, the support is asked), None when both sides are named or there is no relation.
    """

    kind: Kind
    targets: frozenset[str]
    object: str | None
    room: str | None
    room_type: str | None
    landmark: str | None
    attribute: str | None
    relation: str | None
    scope: Literal["local", "global"]
    urgency: float
    asks: Literal["subject", "reference"] | None = None


# --- vocabulary ------------------------------------------------------------------------------------

_OBJECT_ALIASES: Final[dict[str, str]] = {
    "gas": "stove", "gas stove": "stove", "burner": "stove", "cooker": "stove",
    "fridge freezer": "refrigerator", "freezer": "refrigerator", "tap": "sink", "faucet": "sink",
    "desk lamp": "table lamp", "bedside lamp": "table lamp", "computer": "laptop", "clothes iron": "iron",
    "sofa bed": "sofa", "smoke detectors": "smoke detector", "first aid box": "first aid kit",
}
_ROOM_ALIASES: Final[dict[str, tuple[str, str]]] = {  # phrase -> (name, type)
    "lounge": ("living room", "living room"), "study": ("office", "office"),
    "home office": ("office", "office"), "hall": ("hallway", "hallway"), "corridor": ("hallway", "hallway"),
    "utility room": ("laundry room", "laundry room"),
    "washroom": ("bathroom", "bathroom"), "restroom": ("bathroom", "bathroom"),
    "nursery": ("nursery", "bedroom"),
}
#: Words before a room type that make it a named room ("master bedroom"); possessives always do.
_ROOM_MODIFIERS: Final = frozenset(("master", "guest", "main", "second", "spare", "kids", "baby", "small",
                                    "big", "large", "little", "upstairs", "downstairs", "front", "back"))
_HOUSE_WIDE: Final = frozenset(("house", "home", "apartment", "flat", "anywhere", "everywhere", "whole"))
_HOUSE_WIDE_PHRASES: Final = ("any room", "every room", "all rooms", "all the rooms", "each room")
_QUANTIFIERS: Final = frozenset(("any", "all", "every", "each", "some", "anything", "something"))
_STATE_MAP: Final[dict[str, str]] = {
    "off": "off", "unplugged": "off", "open": "open", "opened": "open", "ajar": "open", "closed": "closed",
    "shut": "closed", "running": "on", "working": "on", "lit": "on", "burning": "on", "boiling": "on",
    "heating": "on", "plugged": "on",
}
_RELATIONS: Final[tuple[tuple[tuple[str, ...], str], ...]] = (  # longest first
    (("in", "front", "of"), "in front of"), (("on", "top", "of"), "on"), (("next", "to"), "next to"),
    (("close", "to"), "next to"), (("on",), "on"), (("beside",), "next to"), (("near",), "next to"),
    (("under",), "under"), (("underneath",), "under"), (("beneath",), "under"), (("below",), "under"),
    (("above",), "above"), (("behind",), "behind"), (("inside",), "inside"), (("around",), "around"),
    (("surrounding",), "around"), (("at",), "at"),
)
_NOUN_START: Final = frozenset(("the", "a", "an", "top", "my", "your", "our", "his", "her", "their", "this",
                                "that", "it", "each", "any", "its", "some"))
_NUMBER_WORDS: Final = frozenset(("zero", "none", "one", "two", "three", "four", "five", "six", "seven",
                                  "eight", "nine", "ten"))


def _plurals(word: str) -> set[str]:
    out = {word + "s"}
    if word.endswith(("s", "x", "ch", "sh", "z")):
        out.add(word + "es")
    if word.endswith("y") and word[-2:-1] not in "aeiou":
        out.add(word[:-1] + "ies")
    if word.endswith("f"):
        out.add(word[:-1] + "ves")
    return out


def _phrase_table() -> dict[tuple[str, ...], tuple[str, str, bool]]:
    """token tuple -> ("object", category, plural) or ("room", type, False); built per Parser."""
    table: dict[tuple[str, ...], tuple[str, str, bool]] = {}

    def put(phrase: str, entry: tuple[str, str, bool]) -> None:
        table.setdefault(tuple(tokenize(phrase)), entry)

    for cat in CATEGORIES.values():
        names = (cat.name, *cat.synonyms)
        put(cat.plural_name, ("object", cat.name, True))  # first: "candles" is also a synonym of candle
        for n in names:
            put(n, ("object", cat.name, False))
        for n in names:
            *head, last = n.split(" ")
            for p in _plurals(last):
                put(" ".join([*head, p]), ("object", cat.name, True))
    for alias, name in _OBJECT_ALIASES.items():
        put(alias, ("object", name, False))
        *head, last = alias.split(" ")
        for p in _plurals(last):
            put(" ".join([*head, p]), ("object", name, True))
    for room in ROOM_TYPES:
        put(room, ("room", room, False))
    for alias in _ROOM_ALIASES:
        put(alias, ("room", alias, False))
    return table


@dataclass(frozen=True, slots=True)
class _Mention:
    start: int
    end: int
    kind: str  # "object" or "room"
    name: str
    plural: bool


def _scan(words: Sequence[str], table: dict[tuple[str, ...], tuple[str, str, bool]]) -> list[_Mention]:
    longest = max(len(k) for k in table)
    out: list[_Mention] = []
    i = 0
    while i < len(words):
        for n in range(min(longest, len(words) - i), 0, -1):
            entry = table.get(tuple(words[i : i + n]))
            if entry is not None:
                out.append(_Mention(i, i + n, *entry))
                i += n
                break
        else:
            i += 1
    return out


def _state_on(words: Sequence[str], i: int) -> bool:
    """Whether ``words[i] == "on"`` means switched on rather than placed on."""
    before = words[i - 1] if i else ""
    after = words[i + 1] if i + 1 < len(words) else ""
    if before in ("turned", "switched", "left"):
        return True
    if after in _NOUN_START or after == "top":
        return False
    return not (words[0] in ("what", "which") and not after)  # "What is the laptop sitting on?"


def _find_relation(words: Sequence[str], objects: Sequence[_Mention]) -> tuple[str, int, int] | None:
    """The first spatial phrase that is not a state word: (relation, start, end)."""
    i = 0
    while i < len(words):
        for phrase, rel in _RELATIONS:
            n = len(phrase)
            if tuple(words[i : i + n]) != phrase:
                continue
            inside_mention = any(m.start <= i < m.end for m in objects)
            if inside_mention or (phrase == ("on",) and _state_on(words, i)):
                continue
            if phrase == ("at",) and not any(m.start >= i + 1 for m in objects):
                continue  # "at the moment"
            return rel, i, i + n
        i += 1
    return None


def _kind_from_choices(choices: Sequence[str]) -> Kind | None:
    real = [c.strip().lower() for c in choices if c.strip() and not c.strip().startswith("(")]
    if not real:
        return None
    if all(c.isdigit() or c in _NUMBER_WORDS for c in real):
        return "counting"
    if all(c in COLORS for c in real):
        return "color"
    if any(c in ("yes", "no") for c in real):
        return "existence"
    if sum(any(r in c for r in ROOM_TYPES) for c in real) >= max(1, len(real) - 1):
        return "location"
    return None


class Parser:
    """The offline Parser; holds its vocabulary and urgency estimator, so build it once and reuse it."""

    def __init__(self, urgency: UrgencyEstimator | None = None) -> None:
        if urgency is None:
            urgency = UrgencyClassifier.from_examples()
        self._urgency: UrgencyEstimator = urgency
        self._table = _phrase_table()

    def parse(self, text: str, choices: Sequence[str] = ()) -> ParsedQuestion:
        if not isinstance(text, str) or not text.strip():
            raise ValidationError("cannot parse question", [Problem("parse_question", "text", "is empty")])
        words = tokenize(text)
        mentions = _scan(words, self._table)
        objects = [m for m in mentions if m.kind == "object"]
        rooms = [self._room(words, m) for m in mentions if m.kind == "room"]
        joined = " ".join(words)
        has = set(words)

        relation = _find_relation(words, objects)
        subject, landmark = self._roles(objects, relation)
        state = self._state(words, objects)
        kind = self._kind(words, joined, has, objects, subject, relation, state, choices)

        attribute: str | None
        if kind == "color":
            attribute = "color"
        elif state is not None:
            attribute = state
        else:
            attribute = next((w for w in words[: subject.start] if w in COLORS), None) if subject else None

        # With no named subject the reference object is what the question is about ("What is on the desk?").
        main = subject or landmark
        landmark_name = landmark.name if subject is not None and landmark is not None else None
        anchored = landmark is not None
        scope = self._scope(kind, has, joined, bool(rooms), anchored, main)

        targets = {m.name for m in objects} | {name for name, _ in rooms}
        for m in objects:
            implied = CATEGORIES[m.name].extra.get("room_name")
            if implied:
                targets.add(implied)
        u = float(self._urgency.estimate(text))
        if not 0.0 <= u <= 1.0:
            problem = Problem("parse_question", "urgency", f"estimate {u!r} is not in [0, 1]")
            raise ValidationError("bad urgency estimate", [problem])
        asks: Literal["subject", "reference"] | None = None
        if kind == "relation" and relation is not None and main is not None:
            if subject is None:
                asks = "subject"
            elif landmark is None:
                asks = "reference"
        return ParsedQuestion(
            kind=kind,
            targets=frozenset(targets),
            object=main.name if main else None,
            room=rooms[0][0] if rooms else None,
            room_type=rooms[0][1] if rooms else None,
            landmark=landmark_name,
            attribute=attribute,
            relation=relation[0] if relation and (landmark is not None or kind == "relation") else None,
            scope=scope,
            urgency=u,
            asks=asks,
        )

    # --- pieces ------------------------------------------------------------------------------------

    @staticmethod
    def _room(words: Sequence[str], m: _Mention) -> tuple[str, str]:
        name, rtype = _ROOM_ALIASES.get(m.name, (m.name, m.name))
        before = words[m.start - 1] if m.start else ""
        if m.name in ROOM_TYPES and (before.endswith(("'s", "'")) or before in _ROOM_MODIFIERS):
            name = f"{before} {m.name}"
        return name, rtype

    @staticmethod
    def _roles(
        objects: Sequence[_Mention], relation: tuple[str, int, int] | None
    ) -> tuple[_Mention | None, _Mention | None]:
        if relation is None:
            return (objects[0] if objects else None), None
        _, start, end = relation
        before = [m for m in objects if m.end <= start]
        after = [m for m in objects if m.start >= end]
        return (before[0] if before else None), (after[0] if after else None)

    @staticmethod
    def _state(words: Sequence[str], objects: Sequence[_Mention]) -> str | None:
        in_object = {i for m in objects for i in range(m.start, m.end)}
        for i, w in enumerate(words):
            if i in in_object:
                continue
            if w == "on" and _state_on(words, i):
                return "on"
            if w in _STATE_MAP:
                return _STATE_MAP[w]
        return None

    @staticmethod
    def _kind(
        words: Sequence[str],
        joined: str,
        has: set[str],
        objects: Sequence[_Mention],
        subject: _Mention | None,
        relation: tuple[str, int, int] | None,
        state: str | None,
        choices: Sequence[str],
    ) -> Kind:
        first = words[0] if words else ""
        if "how many" in joined or "number of" in joined or first == "count":
            return "counting"
        if any(p in joined for p in ("what color", "what colour", "which color", "which colour",
                                     "color of", "colour of", "what's the color", "what's the colour")):
            return "color"
        if "where" in has or any(p in joined for p in ("which room", "what room", "in which", "which part")):
            return "location"
        if state is not None:
            return "state"
        if relation is not None and first in ("what", "which", "what's"):
            return "relation"
        if joined.startswith(("is there", "are there", "do we have", "do you have", "does the", "do i have",
                              "can you see", "can you find", "have we got")) or "is there" in joined:
            return "existence"
        if relation is not None and len(objects) >= 2:
            return "relation"
        if first in ("is", "are") and subject is not None and any(w in COLORS for w in words[subject.end :]):
            return "color"
        return _kind_from_choices(choices) or "existence"

    @staticmethod
    def _scope(
        kind: str, has: set[str], joined: str, room_named: bool, anchored: bool, main: _Mention | None
    ) -> Literal["local", "global"]:
        if has & _HOUSE_WIDE or any(p in joined for p in _HOUSE_WIDE_PHRASES):
            return "global"
        if room_named:
            return "local"
        if kind == "location":
            return "global"
        if anchored:
            return "local"
        if kind in ("existence", "counting"):
            return "global"
        if main is None or main.plural or has & _QUANTIFIERS:
            return "global"
        return "local"


def parse_question(
    text: str, choices: Sequence[str] = (), *, urgency: UrgencyEstimator | None = None
) -> ParsedQuestion:
    """Parse one question. Without ``urgency`` a classifier is trained on the shipped examples for this
    call alone; a caller parsing many questions should hold a ``Parser`` instead."""
    return Parser(urgency).parse(text, choices)
