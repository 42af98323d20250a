"""The offline Parser: question text (and its choices) to kind, targets, object, room, scope and urgency.

It reads only the text and the four choices, never the annotated urgency, category or answer.
Choices written inline in the text ("... A) Yes B) No C) (Do not choose this option) ...") are cut off
and used when no separate choices are given. Contractions are expanded ("Where's", "isn't"); a lead-in
sentence ("I'm in a hurry.") counts for urgency and mentions, the last question sentence for the rest.
Object words resolve against the catalog (``reasoning.vocabulary``), longest phrase first.

The subject is the noun phrase the question asks about: the first one introduced by a determiner
("the", "a", "any", "my", ...) that is not the object of a preposition, or the words after "how many";
of two catalog nouns in a row it is the last, the compound's head ("the TV remote", "my laptop bag").
When it names no catalog object ("How many pillows are on the bed?") ``object`` is None, ``unknown``
holds its words, and the named catalog object is the ``landmark`` only: the agent counts pillows, not beds.

Kind, first rule that fires:
  counting  "how many", "number of", "count";
  color     "what/which colo(u)r(s)", "colo(u)r of";
  location  "where", "which/what room", "in which", "which part of";
  state     "made of" (attribute "material"), or a state word: off, open, closed, shut, running, lit,
            clean, empty, locked, ..., and "on" when it means switched on ("Is the TV on?", "Did I
            turn on the oven?", not "Did I leave my keys on the table?");
  relation  a "what/which" question with a spatial phrase (on, on top of, next to, beside, near,
            under, above, behind, in front of, inside, outside, around), or a yes/no question relating two
            named objects ("Is the remote on the sofa?");
  existence "is there", "are there", "do we have", "can you see/find", "have you seen", ...;
  color     a yes/no question with a colour after the object ("Is the bathtub white?");
  otherwise from the choices (numbers: counting, colours: color, room types: location), else existence.

Negation: "not" between the subject and a binary state flips the asked state ("Is the window not
closed?" asks "open", ``negated`` True); a negative auxiliary opening the question ("Isn't the stove
off?") is rhetorical and flips nothing.

Scope, first rule that fires:
  1. a house-wide word (house, home, apartment, anywhere, everywhere, whole, any/every room): global;
  2. a room is named ("in the kitchen", "the kids' room"): local;
  3. a location question: global (finding the object is a search of the house);
  4. a reference object anchors the question ("around the dining table", "on the desk"): local;
  5. existence or counting with no place named ("Is there a bathtub?"): global;
  6. state, color or relation of one definite object ("Is the stove on?"): local; of a plural or
     quantified object ("Are any windows open?"), or of no named object: global.

Targets: every object category and room named, plus the named room a category implies in the agent's
commonsense (its likeliest room when that is a named one: a crib implies the child's bedroom) and the
room word of a phrase the catalog's name lacks ("the kitchen table" is a dining table in the kitchen).

Open vocabulary. A subject that names no catalog phrase keeps the user's words (``unknown``) and is
read by meaning through the concept index (``reasoning.concepts``): its nearest category at or above
the index's threshold becomes the ``object`` ("duvet" -> a quilt, when the catalog has one), never a
category the question names elsewhere (the cushions on the sofa are not the sofa). Else the question is
not grounded, whatever else it names: ``grounded`` is False and ``ungrounded_reason`` says why and
names the nearest categories ("'scarf' names no thing the perception can label; nearest: towel 0.53").
A question naming no object at all is not grounded either ("Is it raining?").

A lead-in clause before a comma ("My kid got hurt, where is the first aid kit?") counts like a lead-in
sentence when the question proper starts after the comma.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final, Literal

from coneqsa.catalog import COLORS, ROOM_TYPES, STATE_PAIRS, opposite_state
from coneqsa.errors import Problem, ValidationError
from coneqsa.reasoning.commonsense import shipped_home_rooms
from coneqsa.reasoning.concepts import ConceptIndex, ConceptTable
from coneqsa.reasoning.lexicon import lexicon
from coneqsa.reasoning.urgency import UrgencyClassifier, UrgencyEstimator
from coneqsa.reasoning.vocabulary import (
    ROOM_ALIASES,
    Mention,
    phrase_table,
    question_tokens,
    scan,
    split_inline_choices,
)
from coneqsa.text import number_value, singular

__all__ = ["KINDS", "ParsedQuestion", "Parser", "parse_question"]

Kind = Literal["existence", "counting", "state", "color", "location", "relation"]
KINDS: Final[tuple[str, ...]] = ("existence", "counting", "state", "color", "location", "relation")


@dataclass(frozen=True, slots=True)
class ParsedQuestion:
    """What the Parser extracts from one question (see the module docstring for the rules).

    ``room`` is the room as named ("child's bedroom"), ``room_type`` its type ("bedroom").
    ``attribute`` is the asked state ("on", "off", "open", "closed", ...), "color" for colour questions,
    "material" for "made of", or a qualifier of the object in other kinds ("How many red chairs" ->
    "red"). ``urgency`` is an estimate. ``asks`` tells a relation question's unknown side: "subject" for
    "What is on the coffee table?" (object = the reference, coffee table), "reference" for "What is the
    laptop standing on?" (object = laptop, the support is asked), None when both sides are named or
    there is no relation. ``unknown`` is the subject's words when they name no catalog phrase; when the
    concept index read them as a category, ``object`` is that category and ``similarity`` its cosine.
    ``grounded`` is False when the asked thing maps to no category (or nothing is named at all), with
    ``ungrounded_reason`` in words; ``negated`` is True when a "not" flipped the asked state
    (``attribute`` then holds the state that makes the answer "yes").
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
    grounded: bool = True
    unknown: str | None = None
    negated: bool = False
    similarity: float | None = None
    ungrounded_reason: str | None = None


# --- grammar words ---------------------------------------------------------------------------------

#: Words before a room type that make it a named room ("master bedroom"); possessives always do.
_ROOM_MODIFIERS: Final = frozenset(("master", "guest", "main", "second", "spare", "kids", "baby", "small",
                                    "big", "large", "little", "upstairs", "downstairs", "front", "back",
                                    "children", "boys", "girls", "parents"))
_HOUSE_WIDE: Final = frozenset(("house", "home", "apartment", "flat", "anywhere", "everywhere", "whole"))
_HOUSE_WIDE_PHRASES: Final = ("any room", "every room", "all rooms", "all the rooms", "each room")
_QUANTIFIERS: Final = frozenset(("any", "all", "every", "each", "some", "anything", "something"))
_STATE_MAP: Final[dict[str, str]] = {
    "off": "off", "unplugged": "off", "open": "open", "opened": "open", "ajar": "open", "closed": "closed",
    "shut": "closed", "running": "on", "working": "on", "lit": "on", "burning": "on", "boiling": "on",
    "heating": "on", "plugged": "on", "clean": "clean", "cleaned": "clean", "dirty": "dirty",
    "empty": "empty", "emptied": "empty", "full": "full", "locked": "locked", "unlocked": "unlocked",
    "broken": "broken", "tidy": "clean", "messy": "dirty",
}
_RELATIONS: Final[tuple[tuple[tuple[str, ...], str], ...]] = (  # longest first
    (("in", "front", "of"), "in front of"), (("on", "top", "of"), "on"), (("next", "to"), "next to"),
    (("close", "to"), "next to"), (("on",), "on"), (("beside",), "next to"), (("near",), "next to"),
    (("by",), "next to"), (("under",), "under"), (("underneath",), "under"), (("beneath",), "under"),
    (("below",), "under"), (("above",), "above"), (("behind",), "behind"), (("inside",), "inside"),
    (("outside",), "outside"), (("around",), "around"), (("surrounding",), "around"), (("at",), "at"),
)
_NOUN_START: Final = frozenset(("the", "a", "an", "top", "my", "your", "our", "his", "her", "their", "this",
                                "that", "it", "each", "any", "its", "some", "one", "these", "those"))
_DETERMINERS: Final = frozenset(("the", "a", "an", "any", "some", "my", "our", "your", "his", "her", "their",
                                 "this", "that", "these", "those", "all", "each", "every"))
_PREPOSITIONS: Final = frozenset(("on", "in", "of", "at", "to", "into", "onto", "from", "by", "with", "for",
                                  "near", "behind", "under", "above", "around", "beside", "next", "top",
                                  "inside", "outside", "below", "beneath", "underneath", "about", "during"))
_SPAN_STOP: Final = frozenset((
    "is", "are", "was", "were", "be", "been", "am", "there", "do", "does", "did", "have", "has", "had", "can",
    "could", "should", "would", "will", "standing", "sitting", "placed", "lying", "kept", "located", "left",
    "turned", "switched", "still", "made", "that", "which", "who", "together", "right", "now", "currently",
    "anywhere", "somewhere", "today", "here", "not", "so", "if", "whether", "please", "close", "or", "and",
    "you", "i", "we", "at", "this", "these", "those", "used", "gone", "look", "looks", "seem", "seems",
    "sleeping", "playing", "hanging", "charging", "done", "ready", "coming", "doing",
    *(w for phrase, _ in _RELATIONS for w in phrase[:1]), "in", "of", "to", "into", "onto", "from", "with",
    "for", "about",
))
_CONTINUE: Final = frozenset(("of", "or", "and"))  # "door of the fridge", "plates or bowls"
_ATTRIBUTE_NOUNS: Final = frozenset(("color", "colour", "colors", "colours", "number", "kind", "type", "state",
                                     "material", "amount", "shape", "size"))
_PRONOUNS: Final = frozenset(("it", "one", "ones", "them", "anything", "something", "everything", "things",
                              "thing", "stuff", "what", "which"))
_COLOR_PHRASES: Final = ("what color", "what colour", "which color", "which colour", "color of", "colour of",
                         "what colors", "what colours", "which colors", "which colours")
_EXISTENCE_OPENERS: Final = ("is there", "are there", "do we have", "do you have", "does the", "do i have",
                             "can you see", "can you find", "have we got", "could you see", "could you find",
                             "do you see", "did you see", "have you seen", "can i find", "any ")
_LEADING_AUX: Final = frozenset(("is", "are", "was", "were", "do", "does", "did", "can", "could", "has",
                                 "have", "will", "would", "should"))
_SENTENCE_END = re.compile(r"[.!?:;]+\s+")
_NOTHING_NAMED: Final = "the question names no thing the perception can label"
#: Words that open a question; a sentence opening otherwise may hold one after a comma.
_OPENERS: Final = frozenset((*_LEADING_AUX, "where", "what", "which", "how", "who", "when", "why", "tell", "count",
                             "any", "please", "find", "check", "show", "am", "there"))
_CLAUSE_QUESTION = re.compile(r",\s+(?=(?:where|what|which|how|is|are|can|could|do|does|did|has|have|was|were|"
                              r"will|would|should)\b)", re.IGNORECASE)


def _state_on(words: Sequence[str], i: int, wh: bool, object_starts: set[int]) -> bool:
    """Whether ``words[i] == "on"`` means switched on rather than placed on ("left on the counter")."""
    before = words[i - 1] if i else ""
    after = words[i + 1] if i + 1 < len(words) else ""
    if before in ("turned", "switched", "turn", "switch", "turning", "switching", "put"):
        return after not in _NOUN_START or before != "put"
    if after in _NOUN_START or after.endswith(("'s", "'")) or (i + 1) in object_starts:
        return False
    return not (wh and not after)  # "What is the laptop sitting on?", "Tell me what it stands on."


def _find_relation(
    words: Sequence[str], q0: int, objects: Sequence[Mention], wh: bool
) -> tuple[str, int, int] | None:
    """The first spatial phrase of the question sentence that is not a state word: (relation, start, end)."""
    starts = {m.start for m in objects}
    for i in range(q0, len(words)):
        for phrase, rel in _RELATIONS:
            n = len(phrase)
            if tuple(words[i : i + n]) != phrase:
                continue
            if any(m.start <= i < m.end for m in objects) or (phrase == ("on",) and _state_on(words, i, wh, starts)):
                continue
            if phrase in (("at",), ("by",)) and not any(m.start >= i + 1 for m in objects):
                continue  # "at the moment", "by now"
            return rel, i, i + n
    return None


def _kind_from_choices(choices: Sequence[str]) -> Kind | None:
    real = [c.strip().lower().rstrip(".") for c in choices if c.strip() and not c.strip().startswith("(")]
    if not real:
        return None
    if all(c.isdigit() or number_value(c) is not None or c == "none" for c in real):
        return "counting"
    if all(c in COLORS for c in real):
        return "color"
    if any(c in ("yes", "no") for c in real):
        return "existence"
    if sum(any(r in c for r in ROOM_TYPES) for c in real) >= max(1, len(real) - 1):
        return "location"
    return None


def _question_start(body: str) -> int:
    """Character offset of the last sentence that asks (holds a "?"), else of the last sentence (a request);
    past a lead-in clause ("My kid got hurt, where is ...") when the sentence does not open as a question."""
    starts = [0] + [m.end() for m in _SENTENCE_END.finditer(body) if m.end() < len(body)]
    asking = [s for s in starts if "?" in body[s:]]
    start = asking[-1] if asking else starts[-1]
    first = question_tokens(body[start:])[:1]
    if first and first[0] not in _OPENERS:
        m = _CLAUSE_QUESTION.search(body, start)
        if m is not None:
            return m.end()
    return start


@dataclass(frozen=True, slots=True)
class _Subject:
    mention: Mention | None  # the catalog object the subject names
    unknown: str | None  # its words, when it names none
    start: int
    end: int


def _subject(
    words: Sequence[str], q0: int, objects: Sequence[Mention], rooms: Sequence[Mention]
) -> _Subject | None:
    """The noun phrase asked about (see the module docstring); None when the subject is a wh-word.

    A phrase that names only a room or the house ("Does the kitchen have a sink?") is not the subject:
    the search goes on after it.
    """
    found = _subject_from(words, q0, objects)
    while found is not None and found.mention is None and _names_a_place(words[found.start:found.end], rooms,
                                                                         found.start):
        found = _subject_from(words, found.end, objects)
    return found


def _names_a_place(span: Sequence[str], rooms: Sequence[Mention], start: int) -> bool:
    if set(span) & _HOUSE_WIDE:
        return True
    return any(start <= m.start < start + len(span) for m in rooms)


def _subject_from(words: Sequence[str], q0: int, objects: Sequence[Mention]) -> _Subject | None:
    start = None
    for i in range(q0, len(words)):
        w, prev = words[i], words[i - 1] if i > q0 else ""
        if (w == "many" and prev == "how") or (w == "of" and prev == "number") or (w == "count" and i == q0):
            start = i + 1
            break
        if w in _DETERMINERS and prev not in _PREPOSITIONS:
            start = i
            break
        nxt = words[i + 1] if i + 1 < len(words) else ""
        if w == "there" and prev in ("is", "are") and nxt and not (
                {nxt} & (_DETERMINERS | _SPAN_STOP | _PRONOUNS | _QUANTIFIERS | _STATE_MAP.keys())):
            start = i + 1  # "Is there water on the floor?": a bare noun after "is there"
            break
    if start is None:
        return None
    while start < len(words) and (words[start] in _DETERMINERS or words[start] in ("there", "are", "is")):
        start += 1
    # "the colour of the walls": the asked attribute is not the subject
    if start + 1 < len(words) and words[start] in _ATTRIBUTE_NOUNS and words[start + 1] == "of":
        start += 2
        while start < len(words) and words[start] in _DETERMINERS:
            start += 1
    end = start
    while end < len(words) and end - start < 6:
        w = words[end]
        inside = any(m.start <= end < m.end for m in objects)
        if w in _CONTINUE and end > start and not inside:
            end += 1
            while end < len(words) and words[end] in _DETERMINERS:
                end += 1
            continue
        if not inside and (w in _SPAN_STOP or w in _STATE_MAP or w in _LEADING_AUX):
            break
        end += 1
    while end > start and words[end - 1] in (*COLORS, *_CONTINUE, *_DETERMINERS):
        end -= 1  # "Is the bathtub white?"
    span = [w for w in words[start:end] if w not in _DETERMINERS]
    if not span or all(w in _PRONOUNS for w in span):
        return None
    named = [m for m in objects if start <= m.start < end]
    if named:
        head = named[0]
        for m in named[1:]:  # a compound's head is its last noun: "the TV remote", "my laptop bag"
            if m.start != head.end:
                break
            head = m
        return _Subject(head, None, start, head.end)
    return _Subject(None, " ".join(span), start, end)


class Parser:
    """The offline Parser; holds its vocabulary, concept index and urgency estimator, so build it once and
    reuse it. ``concepts``: None for the shipped table (``ConceptTable.shipped()``). ``home_rooms``: the
    named room a thing implies (None: the shipped commonsense's, ``shipped_home_rooms``)."""

    def __init__(self, urgency: UrgencyEstimator | None = None, concepts: ConceptIndex | None = None,
                 home_rooms: Mapping[str, str] | None = None) -> None:
        self._home_rooms: Mapping[str, str] = shipped_home_rooms() if home_rooms is None else home_rooms
        if urgency is None:
            urgency = UrgencyClassifier.from_examples()
        self._urgency: UrgencyEstimator = urgency
        self._table = phrase_table()
        self._concepts: ConceptIndex = concepts if concepts is not None else ConceptTable.shipped()

    def parse(self, text: str, choices: Sequence[str] = ()) -> ParsedQuestion:
        if not isinstance(text, str) or not text.strip():
            raise ValidationError("cannot parse question", [Problem("parse_question", "text", "is empty")])
        body, inline = split_inline_choices(text)
        choices = tuple(choices) or inline
        if not body:
            raise ValidationError("cannot parse question", [Problem("parse_question", "text", "holds only choices")])
        words = question_tokens(body)
        q0 = min(len(question_tokens(body[: _question_start(body)])), max(len(words) - 1, 0))
        wh = any(w in ("what", "which") for w in words[q0:])
        mentions = scan(words, self._table)
        objects = [m for m in mentions if m.kind == "object"]
        rooms = self._rooms(words, mentions)
        qwords = words[q0:]
        joined = " ".join(qwords)
        has = set(words)

        relation = _find_relation(words, q0, objects, wh)
        subj = _subject(words, q0, objects, [m for m in mentions if m.kind == "room"])
        similarity: float | None = None
        reason: str | None = None
        if subj is not None and subj.mention is None and subj.unknown:
            subj, similarity, reason = self._by_meaning(subj, objects)
            if subj.mention is not None:
                objects = sorted([*objects, subj.mention], key=lambda m: m.start)
        subject, landmark = self._roles(objects, relation, subj)
        state, negated = self._state(words, q0, objects, wh)
        color_after = subject is not None and any(w in COLORS for w in words[subject.end:])
        kind = self._kind(qwords, joined, objects, color_after, relation, state, wh, choices)

        attribute: str | None
        if kind == "color":
            attribute = "color"
        elif state is not None:
            attribute = state
        else:
            head = subject.start if subject is not None else (subj.end if subj is not None else 0)
            lo = subj.start if subj is not None else 0
            attribute = next((w for w in words[lo:head] if w in COLORS), None)

        unknown = subj.unknown if subj is not None else None
        # With no named subject the reference object is what the question is about ("What is on the desk?"),
        # unless the subject is a thing the catalog does not know ("How many pillows are on the bed?").
        main = subject or (landmark if unknown is None else None)
        landmark_name = landmark.name if landmark is not None and (subject is not None or unknown) else None
        scope = self._scope(kind, has, joined, bool(rooms), landmark is not None, main or landmark)

        targets = {m.name for m in objects} | {name for name, _ in rooms}
        for m in objects:
            implied = self._home_rooms.get(m.name)
            if implied:
                targets.add(implied)
        u = float(self._urgency.estimate(body))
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
            grounded=reason is None and bool(objects),
            unknown=unknown,
            negated=negated,
            similarity=similarity,
            ungrounded_reason=reason if reason is not None or objects else _NOTHING_NAMED,
        )

    # --- pieces ------------------------------------------------------------------------------------

    def _by_meaning(self, subj: _Subject, objects: Sequence[Mention]) -> tuple[_Subject, float | None, str | None]:
        """The subject read as its nearest category by meaning (with the similarity), or kept unknown with
        the reason it cannot be perceived. A category named elsewhere in the question is not the subject."""
        words = subj.unknown or ""
        near = self._concepts.nearest(words)
        named = {m.name for m in objects}
        threshold = float(getattr(self._concepts, "threshold", 1.0))
        for name, sim in near:
            if sim >= threshold and name not in named and name in lexicon():
                last = words.split(" ")[-1]
                mention = Mention(subj.start, subj.end, "object", name, singular(last) != last)
                return _Subject(mention, subj.unknown, subj.start, subj.end), sim, None
        nearest = ", ".join(f"{c} {s:.2f}" for c, s in near[:2]) if near else "none in the concept index"
        return subj, None, f"'{words}' names no thing the perception can label; nearest: {nearest}"

    @staticmethod
    def _rooms(words: Sequence[str], mentions: Sequence[Mention]) -> list[tuple[str, str]]:
        """(name as named, type) of each room mentioned, in order; "the kids' room" is a bedroom."""
        found: list[tuple[int, str, str]] = []
        for m in mentions:
            if m.kind != "room":
                continue
            name, rtype = ROOM_ALIASES.get(m.name, (m.name, m.name))
            before = words[m.start - 1] if m.start else ""
            if m.name in ROOM_TYPES and (before.endswith(("'s", "'")) or before in _ROOM_MODIFIERS):
                name = f"{before} {m.name}"
            found.append((m.start, name, rtype))
        taken = {m.start for m in mentions}
        for i in range(1, len(words)):
            if words[i] == "room" and words[i - 1].endswith(("'s", "'")) and i - 1 not in taken:
                found.append((i - 1, f"{words[i - 1]} room", "bedroom"))
        if not found:  # "the kitchen table": a room word that the category's own name lacks
            for m in mentions:
                if m.kind != "object":
                    continue
                own = set(lexicon()[m.name].name.split(" "))
                for k in range(m.start, m.end):
                    if words[k] in ROOM_TYPES and words[k] not in own:
                        found.append((k, words[k], words[k]))
        return [(name, rtype) for _, name, rtype in sorted(found)]

    @staticmethod
    def _roles(
        objects: Sequence[Mention], relation: tuple[str, int, int] | None, subj: _Subject | None
    ) -> tuple[Mention | None, Mention | None]:
        """(subject, reference object) among the catalog mentions."""
        if subj is not None:
            others = [m for m in objects if m is not subj.mention]
            if relation is not None:
                after = [m for m in others if m.start >= relation[2]]
                reference = after[0] if after else None
            else:
                reference = others[0] if subj.mention is None and others else None
            return subj.mention, reference
        if relation is None:
            return (objects[0] if objects else None), None
        _, start, end = relation
        before = [m for m in objects if m.end <= start]
        after = [m for m in objects if m.start >= end]
        return (before[0] if before else None), (after[0] if after else None)

    @staticmethod
    def _state(words: Sequence[str], q0: int, objects: Sequence[Mention], wh: bool) -> tuple[str | None, bool]:
        """The asked state and whether "not" negates it (then the state returned is already flipped)."""
        in_object = {i for m in objects for i in range(m.start, m.end)}
        starts = {m.start for m in objects}
        binary = {s for pair in STATE_PAIRS for s in pair}
        for i in range(q0, len(words)):
            w = words[i]
            if i in in_object:
                continue
            if w == "on" and _state_on(words, i, wh, starts):
                state = "on"
            elif w in _STATE_MAP and not (w in ("open", "full") and i + 1 < len(words) and words[i + 1] == "of"):
                state = _STATE_MAP[w]
            else:
                continue
            k = i - 1
            while k > q0 and words[k] in ("still", "yet", "been", "turned", "switched", "left", "being"):
                k -= 1
            negated = k > q0 + 1 and words[k] in ("not", "never") and state in binary
            return (opposite_state(state) if negated else state), negated
        return None, False

    @staticmethod
    def _kind(
        words: Sequence[str],
        joined: str,
        objects: Sequence[Mention],
        color_after: bool,
        relation: tuple[str, int, int] | None,
        state: str | None,
        wh: bool,
        choices: Sequence[str],
    ) -> Kind:
        first = words[0] if words else ""
        has = set(words)
        if "how many" in joined or "number of" in joined or first == "count":
            return "counting"
        if any(p in joined for p in _COLOR_PHRASES):
            return "color"
        if "where" in has or any(p in joined for p in ("which room", "what room", "in which", "which part")):
            return "location"
        if state is not None or "made of" in joined:
            return "state"
        if relation is not None and wh:
            return "relation"
        if joined.startswith(_EXISTENCE_OPENERS) or "is there" in joined or "are there" in joined:
            return "existence"
        by_choices = _kind_from_choices(choices)
        if relation is not None and len(objects) >= 2 and by_choices in (None, "existence"):
            return "relation"
        if first in ("is", "are") and color_after:
            return "color"
        return by_choices or "existence"

    @staticmethod
    def _scope(
        kind: str, has: set[str], joined: str, room_named: bool, anchored: bool, main: Mention | None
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
