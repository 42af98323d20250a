"""Phrasing families: several independent ways the synthetic world words one question.

A template (``dataset.templates``) fixes what a question asks; a family decides how it is said. Each
family was written on its own, from how people talk about a household, without reading the agent's
parser (``reasoning.parsing`` / ``reasoning.vocabulary``), so that the benchmark does not flatter it:

- ``plain``: the template's own phrasings ("Is there a kettle in the kitchen?");
- ``caeqs``: the style of the authors' CAEQs questions: "Where can you find ...?", "Is there any ...
  in the ...?", "Is the door of the ... open?", a lead-in such as "I'm in a hurry.", and the four
  choices written inline after the question ("A) Yes B) No C) (Do not choose this option) D) ...");
- ``chatty``: spoken English with contractions and possessives ("Where's the remote?", "Did I leave
  the iron on?", "What colour's the rug?");
- ``indirect``: requests and negated checks ("Please count the chairs in the office.", "Is it true
  that the stove is not off?").

Families may name an object by a catalog synonym ("fridge", "couch") when that synonym cannot be read
as another category. A purpose (why the question is urgent: "need", "guests", "safety", "emergency",
"child") may add a lead-in sentence; "child" always does, since a window alone is no safety matter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from coneqsa.catalog import CATEGORIES

__all__ = ["FAMILIES", "Family", "render_question"]

_LETTERS = ("A", "B", "C", "D")
#: The wording of the state opposite to a slot's state word ("running" -> "off").
_OPPOSITE = {"on": "off", "off": "on", "open": "closed", "closed": "open", "running": "off"}


@dataclass(frozen=True, slots=True)
class Family:
    """Phrasings by template kind, lead-ins by purpose, and whether the choices are written inline."""

    name: str
    by_kind: dict[str, tuple[str, ...]]
    lead_ins: dict[str, tuple[str, ...]] = field(default_factory=dict)
    inline_choices: bool = False
    synonyms: bool = True
    door_of: bool = False  # "refrigerator door" -> "door of the refrigerator"


_CAEQS = Family(
    "caeqs",
    {
        "exists_room": ("Is there {a_obj} in the {room}?", "Is there any {obj} in the {room}?",
                        "Can you see {a_obj} in the {room}?"),
        "exists_house": ("Is there {a_obj} in the house?", "Can you find {a_obj} in this house?"),
        "count_room": ("How many {objs} are there in the {room}?",),
        "count_house": ("How many {objs} are there in the house?",),
        "count_group": ("How many {objs} are there around the {anchor}?", "How many {objs} are around the {anchor}?"),
        "state": ("Is the {obj} {state}?", "Could you check if the {obj} is {state}?"),
        "color": ("What color is the {obj}?", "What is the color of the {obj}?"),
        "where": ("Where can you find the {obj}?", "Where can I find the {obj}?"),
        "on_top": ("What can you see on the {obj}?", "What is placed on the {obj}?"),
        "on_top_device": ("Which device can you see on the {obj}?",),
        "under": ("What is the {obj} placed on?",),
        "next_to": ("What can you see next to the {obj}?",),
    },
    lead_ins={"need": ("I'm in a hurry.",), "emergency": ("I'm in a hurry.", "It is an emergency."),
              "guests": ("Some guests are coming.",), "child": ("My child is sleeping in there.",)},
    inline_choices=True,
    door_of=True,
)

_CHATTY = Family(
    "chatty",
    {
        "exists_room": ("Do we have {a_obj} in the {room}?", "Got {a_obj} in the {room} by any chance?",
                        "I wonder, is there {a_obj} in the {room}?"),
        "exists_house": ("Do we own {a_obj}?", "Have we got {a_obj} anywhere?"),
        "count_room": ("How many {objs} have we got in the {room}?",
                       "Could you tell me how many {objs} the {room} has?"),
        "count_house": ("How many {objs} do we have altogether in the house?",),
        "count_group": ("How many {objs} have been put around the {anchor}?",),
        "state": ("Did I leave the {obj} {state}?", "Hey, is the {obj} {state} right now?",
                  "I can't remember: is the {obj} {state}?"),
        "color": ("What colour's the {obj}?", "Remind me, what colour is the {obj}?"),
        "where": ("Where's the {obj}?", "Where did the {obj} end up?", "Any idea where the {obj} is?"),
        "on_top": ("What's on the {obj}?", "What's sitting on top of the {obj}?"),
        "on_top_device": ("Which gadget is sitting on the {obj}?",),
        "under": ("What's the {obj} sitting on?", "What's holding up the {obj}?"),
        "next_to": ("What's right beside the {obj}?", "What stands close to the {obj}?"),
    },
    lead_ins={"need": ("I need it for work.", "I'm running late."), "emergency": ("It's urgent!", "Someone got hurt."),
              "guests": ("We've got people coming over.",), "safety": ("Just to be safe.",),
              "child": ("The child's asleep next to it.",)},
)

_INDIRECT = Family(
    "indirect",
    {
        "exists_room": ("Could you find out whether the {room} contains {a_obj}?",
                        "Please check if there is {a_obj} in the {room}."),
        "exists_house": ("Please check whether this home has {a_obj}.",),
        "count_room": ("Please count the {objs} in the {room}.",
                       "I'd like to know the number of {objs} in the {room}."),
        "count_house": ("Tell me how many {objs} this home has.",),
        "count_group": ("Please count how many {objs} stand around the {anchor}.",),
        "state": ("Is it true that the {obj} is not {other}?", "Please confirm whether the {obj} is {state}.",
                  "Would you check that the {obj} isn't {other}?"),
        "color": ("Please tell me the colour of the {obj}.", "I'd like to know what colour the {obj} is."),
        "where": ("Please find out which room the {obj} is in.", "Tell me where the {obj} is kept."),
        "on_top": ("Please tell me what is lying on the {obj}.",),
        "on_top_device": ("Tell me which appliance stands on the {obj}.",),
        "under": ("Tell me what the {obj} is resting on.",),
        "next_to": ("Please tell me what is next to the {obj}.",),
    },
    lead_ins={"need": ("I need it for work.",), "emergency": ("This is an emergency.",),
              "guests": ("We are having people over.",), "safety": ("This is a safety check.",),
              "child": ("This is about the child's safety.",)},
)

#: The families besides ``plain`` (which is the template's own phrasings), in a fixed order.
FAMILIES: tuple[Family, ...] = (_CAEQS, _CHATTY, _INDIRECT)


def _looks_plural(phrase: str) -> bool:
    """ "tissues", "sneakers": a synonym that would read "a tissues" or "the tissues is" is not swapped in."""
    last = phrase.rsplit(" ", 1)[-1]
    return last.endswith("s") and not last.endswith(("ss", "us", "is"))


def _safe_synonyms() -> dict[str, tuple[str, ...]]:
    """Per category, the synonyms no other category's name or synonym ends with ("lamp", "table" are out)."""
    names = {c.name: (c.name, *c.synonyms) for c in CATEGORIES.values()}
    out: dict[str, tuple[str, ...]] = {}
    for cat, own in names.items():
        others = [n for other, ns in names.items() if other != cat for n in ns]
        plural = CATEGORIES[cat].plural_name
        safe = tuple(s for s in own[1:]
                     if s != plural and not any(o == s or o.endswith(" " + s) for o in others)
                     and (not _looks_plural(s) or _looks_plural(cat)))
        if safe:
            out[cat] = safe
    return out


_SYNONYMS = _safe_synonyms()


def _rename(phrase: str, rng: np.random.Generator) -> str:
    """Swap the leading category name of ``phrase`` for a safe synonym, half of the time."""
    for cat in sorted(_SYNONYMS, key=len, reverse=True):
        rest = phrase[len(cat):]
        # the phrase names this category ("floor in the kitchen"), not a longer one ("floor lamp")
        if phrase.startswith(cat) and (rest in ("", " door") or rest.startswith((" in the ", " door in the "))):
            if rng.random() < 0.5:
                syns = _SYNONYMS[cat]
                return syns[int(rng.integers(len(syns)))] + phrase[len(cat):]
            return phrase
    return phrase


#: Names said without "a": a mass ("smoke", "food") or a plural-only word ("shoes", "scissors"), and their
#: synonyms ("flames", "shattered glass").
_MASS = frozenset(n for c in CATEGORIES.values() if c.plural_name == c.name for n in (c.name, *c.synonyms))


def _article(phrase: str) -> str:
    if any(phrase == m or phrase.startswith(m + " ") for m in _MASS):
        return "any " + phrase
    return ("an " if phrase[:1].lower() in "aeiou" else "a ") + phrase


def _door_of(phrase: str) -> str:
    """ "refrigerator door in the kitchen" -> "door of the refrigerator in the kitchen"."""
    head, sep, rest = phrase.partition(" door")
    if not sep or (rest and not rest.startswith(" ")):
        return phrase
    return f"door of the {head}{rest}"


def _inline(choices: Sequence[str], rng: np.random.Generator) -> str:
    body = " ".join(f"{letter}) {c}" for letter, c in zip(_LETTERS, choices, strict=True))
    return body + ("." if rng.random() < 0.5 else "")


def render_question(
    own: Sequence[str], kind: str, purpose: str, slots: dict[str, str], rng: np.random.Generator,
    choices: Sequence[str] | None = None,
) -> str:
    """One wording of a question: the template's own phrasings (``own``) or one family, drawn uniformly.

    ``slots`` are the template slots (obj, objs, room, anchor, state); ``choices``, when given, are
    written inline by families that do so.
    """
    pick = int(rng.integers(len(FAMILIES) + 1))
    if pick == 0 or kind not in FAMILIES[pick - 1].by_kind:
        articled = {"a_obj": _article(slots["obj"])} if "obj" in slots else {}
        return own[int(rng.integers(len(own)))].format(**slots, **articled)
    family = FAMILIES[pick - 1]
    values = dict(slots)
    for key in ("obj", "anchor"):
        if key in values and family.synonyms:
            values[key] = _rename(values[key], rng)
    if "obj" in values:
        if family.door_of:
            values["obj"] = _door_of(values["obj"])
        values["a_obj"] = _article(values["obj"])
    if "state" in values:
        values["other"] = _OPPOSITE.get(values["state"], values["state"])
    phrasings = family.by_kind[kind]
    text = phrasings[int(rng.integers(len(phrasings)))].format(**values)
    leads = family.lead_ins.get(purpose, ())
    if leads and (purpose == "child" or rng.random() < 0.7):
        text = f"{leads[int(rng.integers(len(leads)))]} {text}"
    if family.inline_choices and choices is not None:
        text = f"{text} {_inline(choices, rng)}"
    return text
