"""The Parser's words: question text to tokens, and token runs to catalog objects and rooms.

Everything here is the agent's own reading of English; the dataset generator never imports it, so
the world's phrasings and the agent's patterns stay independent.

- ``split_inline_choices``: "Is X? A) Yes B) No C) ..." -> ("Is X?", ("Yes", "No", ...)), the CAEQs style.
- ``question_tokens``: word tokens with contractions expanded ("where's" -> "where is", "isn't" ->
  "is not", "I'm" -> "i am"); a possessive stays one token ("child's", "kids'").
- ``phrase_table`` / ``scan``: the longest catalog phrase first ("coffee table" beats "table"), over
  names, synonyms, plurals and a few everyday aliases ("gas" for the stove, "lounge" for the living room).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from coneqsa.catalog import ROOM_TYPES
from coneqsa.reasoning.lexicon import lexicon
from coneqsa.text import word_tokens

__all__ = [
    "OBJECT_ALIASES",
    "ROOM_ALIASES",
    "Mention",
    "PhraseTable",
    "phrase_table",
    "question_tokens",
    "scan",
    "split_inline_choices",
]

OBJECT_ALIASES: Final[dict[str, str]] = {
    "gas": "stove", "gas stove": "stove", "burner": "stove", "cooker": "stove",
    "fridge freezer": "refrigerator", "freezer": "refrigerator", "tap": "sink", "faucet": "sink",
    "desk lamp": "table lamp", "bedside lamp": "table lamp", "reading lamp": "table lamp",
    "standing lamp": "floor lamp", "computer": "laptop", "clothes iron": "iron", "sofa bed": "sofa",
    "settee": "sofa", "smoke detectors": "smoke detector", "first aid box": "first aid kit",
    "medical kit": "first aid kit", "tv set": "tv", "telly": "tv", "bookshelves": "bookshelf",
    "kitchen table": "dining table", "waste bin": "trash can", "wastebasket": "trash can",
    "rucksack": "backpack", "schoolbag": "backpack", "luggage": "suitcase", "coffee mug": "cup",
    "bedside cabinet": "nightstand", "night stand": "nightstand", "kitchen sink": "sink",
    "bathroom sink": "sink", "worktop": "kitchen counter", "washbowl": "sink", "bath tub": "bathtub",
    "extinguisher": "fire extinguisher", "clothes rack": "coat rack", "hoodie rack": "coat rack",
    "potted plants": "plant", "flower pot": "plant", "plant pot": "plant", "toy bear": "teddy bear",
    "stuffed bear": "teddy bear", "cot bed": "crib",
}
ROOM_ALIASES: Final[dict[str, tuple[str, str]]] = {  # phrase -> (name, type)
    "lounge": ("living room", "living room"), "sitting room": ("living room", "living room"),
    "family room": ("living room", "living room"), "living area": ("living room", "living room"),
    "study": ("office", "office"), "home office": ("office", "office"), "hall": ("hallway", "hallway"),
    "corridor": ("hallway", "hallway"), "entrance": ("hallway", "hallway"), "entryway": ("hallway", "hallway"),
    "foyer": ("hallway", "hallway"), "utility room": ("laundry room", "laundry room"),
    "laundry": ("laundry room", "laundry room"), "washroom": ("bathroom", "bathroom"),
    "restroom": ("bathroom", "bathroom"), "dining area": ("dining room", "dining room"),
    "nursery": ("nursery", "bedroom"), "guest room": ("guest room", "bedroom"),
    "spare room": ("spare room", "bedroom"), "kids room": ("kids room", "bedroom"),
    "playroom": ("playroom", "bedroom"),
}

_INLINE_CHOICE = re.compile(r"(?:^|\s)\(?([A-D])\)\s*")
_CONTRACTED_BE: Final = frozenset(("where", "what", "which", "who", "how", "there", "here", "it", "that",
                                   "this", "when", "why"))
_NEG_STEMS: Final[dict[str, str]] = {"ca": "can", "wo": "will", "sha": "shall", "ai": "is"}
_SUFFIXES: Final[dict[str, str]] = {"'re": "are", "'m": "am", "'ve": "have", "'ll": "will", "'d": "would"}


def split_inline_choices(text: str) -> tuple[str, tuple[str, ...]]:
    """Cut "A) ... B) ... C) ... D) ..." choices off the end of a question; ``()`` when there are none.

    Only a run A, B, C (, D) in order after the question counts, so "plan A)" inside a sentence stays.
    """
    marks = list(_INLINE_CHOICE.finditer(text))
    for k, m in enumerate(marks):
        if m.group(1) != "A":
            continue
        run = [m]
        for nxt in marks[k + 1:]:
            if nxt.group(1) == "ABCD"[len(run)]:
                run.append(nxt)
            if len(run) == 4:
                break
        if len(run) < 3:
            continue
        ends = [r.start() for r in run[1:]] + [len(text)]
        choices = tuple(text[r.end():e].strip().rstrip(".").strip() for r, e in zip(run, ends, strict=True))
        return text[: m.start()].strip(), choices
    return text.strip(), ()


def question_tokens(text: str) -> list[str]:
    """``word_tokens`` with contractions expanded; a possessive ("mom's", "kids'") stays one token."""
    out: list[str] = []
    for t in word_tokens(text):
        if t.endswith("n't"):
            stem = t[:-3]
            out += [_NEG_STEMS.get(stem, stem), "not"]
        elif t.endswith("'s") and t[:-2] in _CONTRACTED_BE:
            out += [t[:-2], "is"]
        elif t == "let's":
            out += ["let", "us"]
        elif "'" in t and t[t.index("'"):] in _SUFFIXES:
            i = t.index("'")
            out += [t[:i], _SUFFIXES[t[i:]]]
        else:
            out.append(t)
    return out


def _plurals(word: str) -> set[str]:
    out = {word + "s"}
    if word.endswith(("s", "x", "ch", "sh", "z")):
        out.add(word + "es")
    if word.endswith("y") and word[-2:-1] not in "aeiou":
        out.add(word[:-1] + "ies")
    if word.endswith("f"):
        out.add(word[:-1] + "ves")
    return out


#: token tuple -> ("object", category, plural) or ("room", room type or alias, False).
PhraseTable = dict[tuple[str, ...], tuple[str, str, bool]]


def phrase_table() -> PhraseTable:
    """Every catalog phrase the Parser knows, built once per Parser."""
    table: PhraseTable = {}

    def put(phrase: str, entry: tuple[str, str, bool]) -> None:
        table.setdefault(tuple(word_tokens(phrase)), entry)

    for cat in lexicon().values():
        names = (cat.name, *cat.synonyms)
        put(cat.plural, ("object", cat.name, True))  # first: "candles" is also a synonym of candle
        for n in names:
            put(n, ("object", cat.name, False))
        for n in names:
            *head, last = n.split(" ")
            for p in _plurals(last):
                put(" ".join([*head, p]), ("object", cat.name, True))
    for alias, name in OBJECT_ALIASES.items():
        put(alias, ("object", name, False))
        *head, last = alias.split(" ")
        for p in _plurals(last):
            put(" ".join([*head, p]), ("object", name, True))
    for room in ROOM_TYPES:
        put(room, ("room", room, False))
    for alias in ROOM_ALIASES:
        put(alias, ("room", alias, False))
    return table


@dataclass(frozen=True, slots=True)
class Mention:
    """Tokens ``start:end`` name ``name``, an object category or a room (type or alias)."""

    start: int
    end: int
    kind: str  # "object" or "room"
    name: str
    plural: bool


def scan(words: Sequence[str], table: PhraseTable) -> list[Mention]:
    """Left to right, the longest known phrase at each position; unknown words are skipped."""
    longest = max(len(k) for k in table)
    out: list[Mention] = []
    i = 0
    while i < len(words):
        for n in range(min(longest, len(words) - i), 0, -1):
            entry = table.get(tuple(words[i : i + n]))
            if entry is not None:
                out.append(Mention(i, i + n, *entry))
                i += n
                break
        else:
            i += 1
    return out
