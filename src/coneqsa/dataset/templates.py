"""Question templates of the synthetic CAEQs benchmark, grouped by the paper's urgency rubric (Fig. 4).

A template fixes a question's category, what it asks (its ``kind``), the object categories it may be
about, and its urgency level: general information is low, function medium, safety high. The urgency
value is the template's ``base`` jittered a little, always inside its level's band, so that the
rubric, not chance, decides the level. Phrasings use ``{obj}`` (a referring expression such as "stove"
or "lamp in the office"), ``{a_obj}`` (the same with "a" or "an"), ``{objs}`` (a plural), ``{room}``,
``{anchor}`` and ``{state}``. A question is worded by the template's phrasings or by one of the
independent phrasing families of ``dataset.phrasing`` (the CAEQs style with inline choices among them).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from coneqsa.catalog import Category, Vocabulary, builtin_vocabulary
from coneqsa.dataset.phrasing import render_question
from coneqsa.levels import LEVEL_BANDS, LEVELS, Level, level_of

__all__ = [
    "CHILD_ROOM_WORDS",
    "LEVELS",
    "LEVEL_BANDS",
    "TEMPLATES",
    "Level",
    "Template",
    "level_of",
    "state_phrase",
    "state_subject",
    "templates",
    "templates_for",
]

#: A room whose name holds one of these words is a child's room: its open window is a safety matter.
CHILD_ROOM_WORDS: tuple[str, ...] = ("child", "kid", "baby", "nursery")

_JITTER = 0.05


@dataclass(frozen=True, slots=True)
class Template:
    """One way of asking one kind of question, with its urgency level and the objects it suits.

    ``subjects`` are the object categories it may be about. ``room_words`` (when given) restricts it to
    rooms whose name contains one of them; ``avoid_room_words`` excludes such rooms. ``purpose`` says
    why an urgent question is asked ("need", "guests", "safety", "emergency", "child"), so a phrasing
    family can say so in its own words.
    """

    id: str
    category: str
    kind: str
    level: Level
    base: float
    phrasings: tuple[str, ...]
    subjects: tuple[str, ...]
    room_words: tuple[str, ...] = ()
    avoid_room_words: tuple[str, ...] = ()
    purpose: str = ""
    subject_set: frozenset[str] = field(default=frozenset(), compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "subject_set", frozenset(self.subjects))

    def suits(self, category_name: str, room_name: str | None = None) -> bool:
        if category_name not in self.subject_set:
            return False
        name = (room_name or "").lower()
        if self.room_words and not any(w in name for w in self.room_words):
            return False
        return not (self.avoid_room_words and any(w in name for w in self.avoid_room_words))

    def urgency(self, rng: np.random.Generator) -> float:
        """``base`` plus a small jitter, rounded to 0.01 and kept strictly inside the level's band."""
        lo, hi = LEVEL_BANDS[self.level]
        top = hi if self.level == "high" else hi - 0.01
        value = round(self.base + float(rng.uniform(-_JITTER, _JITTER)), 2)
        return min(max(value, lo + 0.01), top)

    def render(self, rng: np.random.Generator, choices: Sequence[str] | None = None, **slots: str) -> str:
        """The question's text: this template's own phrasings or one of the phrasing families
        (``dataset.phrasing``), drawn from ``rng``; some families write ``choices`` inline."""
        return render_question(self.phrasings, self.kind, self.purpose, slots, rng, choices)


#: Wording of a state for categories where the bare state word reads badly ("running" washing machine).
_STATE_WORDS: dict[tuple[str, str], str] = {
    ("washing machine", "on"): "running",
    ("dryer", "on"): "running",
    ("fan", "on"): "running",
    ("shower", "on"): "running",
}
#: Appliances whose open or closed state is that of their door ("Is the refrigerator door open?").
_DOOR_APPLIANCES: frozenset[str] = frozenset({"refrigerator", "dishwasher", "microwave", "oven"})


def state_phrase(category_name: str, state: str) -> str:
    """How a question names ``state`` of a ``category_name`` object: "running", "open", "on"."""
    return _STATE_WORDS.get((category_name, state), state)


def state_subject(category_name: str, ref: str, state: str) -> str:
    """The thing whose ``state`` a question asks about: the object's phrase ``ref``, or its door.

    "refrigerator" becomes "refrigerator door" and "refrigerator in the kitchen" becomes "refrigerator
    door in the kitchen" when the state is open or closed.
    """
    if category_name not in _DOOR_APPLIANCES or state not in ("open", "closed"):
        return ref
    return category_name + " door" + ref[len(category_name):]


def _safety_item(c: Category) -> bool:
    return c.urgency == "high" and not c.states and c.kind != "hazard"


def _hazard(c: Category) -> bool:
    return c.urgency == "high" and bool(c.states)


def _present_danger(c: Category) -> bool:
    """Smoke, fire, water on the floor: asked whether they are there, for safety."""
    return c.kind == "hazard" and c.urgency == "high"


def _countable_kind(c: Category) -> bool:
    return c.kind not in ("surface", "hazard")


def _device(c: Category) -> bool:
    return bool(c.states) and c.urgency in ("medium", "high")


def _multi_colour(c: Category) -> bool:
    return len(c.colors) >= 2


_FUNCTIONAL_COUNT = ("chair", "armchair", "office chair", "cup", "towel", "table lamp", "floor lamp",
                     "window")
_FUNCTIONAL_MOVABLE = ("remote control", "laptop", "vacuum cleaner", "toolbox", "umbrella", "backpack",
                       "suitcase")
_CHILD = CHILD_ROOM_WORDS


def _build(vocabulary: Vocabulary) -> tuple[Template, ...]:
    world = vocabulary.world_categories()

    def _names(pred) -> tuple[str, ...]:
        return tuple(c.name for c in world if pred(c))

    present = _names(lambda c: not _safety_item(c) and c.kind != "surface")  # hazards too, asked in passing
    general = _names(lambda c: not _safety_item(c) and _countable_kind(c))
    surfaces = _names(lambda c: c.surface)
    supported = _names(lambda c: c.placement == "surface" and c.kind != "hazard")
    standing = _names(lambda c: c.placement == "floor" and c.size[2] > 0.05 and c.kind != "hazard")
    movable_low = _names(lambda c: c.movable and c.urgency != "high")
    return (
        # --- existence ---------------------------------------------------------------------------
        Template("existence.room.low", "existence", "exists_room", "low", 0.12, (
            "Is there {a_obj} in the {room}?",
            "Does the {room} have {a_obj}?",
            "Can you check whether there is {a_obj} in the {room}?",
            "Is {a_obj} in the {room}?"), present),
        Template("existence.house.low", "existence", "exists_house", "low", 0.1, (
            "Is there {a_obj} anywhere in the house?",
            "Does this house have {a_obj}?",
            "Is there {a_obj} somewhere in this home?"), present),
        Template("existence.room.medium", "existence", "exists_room", "medium", 0.45, (
            "I need to use {a_obj}: is there one in the {room}?",
            "Is there {a_obj} in the {room} that I could use?",
            "Can I use {a_obj} in the {room}? Is there one?"), _names(_device), purpose="need"),
        Template("existence.room.high", "existence", "exists_room", "high", 0.82, (
            "Is there {a_obj} in the {room}?",
            "In case of an emergency, is there {a_obj} in the {room}?",
            "For safety, can you check whether the {room} has {a_obj}?"), _names(_safety_item), purpose="safety"),
        Template("existence.hazard.high", "existence", "exists_room", "high", 0.88, (
            "Is there {a_obj} in the {room}?",
            "Can you check whether there is {a_obj} in the {room}?",
            "Is there {a_obj} in the {room}? I am worried."), _names(_present_danger), purpose="safety"),
        Template("existence.house.high", "existence", "exists_house", "high", 0.78, (
            "Is there {a_obj} anywhere in the house?",
            "In case of an emergency, does this house have {a_obj}?"), _names(_safety_item), purpose="safety"),
        # --- counting ----------------------------------------------------------------------------
        Template("counting.group.low", "counting", "count_group", "low", 0.15, (
            "How many {objs} are around the {anchor}?",
            "How many {objs} are at the {anchor}?",
            "Can you count the {objs} around the {anchor}?"), general),
        Template("counting.room.low", "counting", "count_room", "low", 0.12, (
            "How many {objs} are there in the {room}?",
            "How many {objs} does the {room} have?",
            "Can you count the {objs} in the {room}?"), general),
        Template("counting.house.low", "counting", "count_house", "low", 0.1, (
            "How many {objs} are there in the house?",
            "How many {objs} are in this home in total?"), general),
        Template("counting.group.medium", "counting", "count_group", "medium", 0.4, (
            "We are expecting guests: how many {objs} are around the {anchor}?",
            "How many {objs} at the {anchor} can people use?"), _FUNCTIONAL_COUNT, purpose="guests"),
        Template("counting.room.medium", "counting", "count_room", "medium", 0.38, (
            "We are expecting guests: how many {objs} are there in the {room}?",
            "How many {objs} in the {room} can we use?"), _FUNCTIONAL_COUNT, purpose="guests"),
        # --- state (attributes included) ---------------------------------------------------------
        Template("state.hazard.high", "state", "state", "high", 0.86, (
            "Is the {obj} {state}?",
            "Did someone leave the {obj} {state}?",
            "Is the {obj} still {state}?"), _names(_hazard), purpose="safety"),
        Template("state.child_window.high", "state", "state", "high", 0.8, (
            "Is the {obj} {state}?",
            "For the child's safety, is the {obj} {state}?"), ("window",), room_words=_CHILD, purpose="child"),
        Template("state.device.medium", "state", "state", "medium", 0.45, (
            "Is the {obj} {state}?",
            "Can you check whether the {obj} is {state}?",
            "Is the {obj} {state} at the moment?"),
            _names(lambda c: bool(c.states) and c.urgency == "medium" and c.name != "window")),
        Template("state.window.medium", "state", "state", "medium", 0.4, (
            "Is the {obj} {state}?",
            "Can you check whether the {obj} is {state}?"), ("window",), avoid_room_words=_CHILD),
        Template("state.binary.low", "state", "state", "low", 0.15, (
            "Is the {obj} {state}?",
            "Could you tell me whether the {obj} is {state}?"),
            _names(lambda c: bool(c.states) and c.urgency == "low")),
        Template("state.color.low", "state", "color", "low", 0.1, (
            "What color is the {obj}?",
            "What is the colour of the {obj}?",
            "Which color does the {obj} have?"), _names(lambda c: _multi_colour(c) and c.kind != "hazard")),
        # --- location ----------------------------------------------------------------------------
        Template("location.room.low", "location", "where", "low", 0.15, (
            "Where is the {obj}?",
            "In which room is the {obj}?",
            "Which room has the {obj}?"), movable_low),
        Template("location.room.medium", "location", "where", "medium", 0.45, (
            "I need the {obj}. Where is it?",
            "Where can I find the {obj}? I need to use it.",
            "Which room should I go to for the {obj}? I need it."), _FUNCTIONAL_MOVABLE, purpose="need"),
        Template("location.room.high", "location", "where", "high", 0.85, (
            "Where is the {obj}?",
            "Someone is hurt: where is the {obj}?",
            "Quickly, which room is the {obj} in?"), _names(lambda c: c.movable and c.urgency == "high"),
            purpose="emergency"),
        # --- relation ----------------------------------------------------------------------------
        Template("relation.on.low", "relation", "on_top", "low", 0.15, (
            "What is on the {obj}?",
            "What is on top of the {obj}?",
            "What can you see on the {obj}?"), surfaces),
        Template("relation.under.low", "relation", "under", "low", 0.12, (
            "What is the {obj} standing on?",
            "What is the {obj} placed on?"), supported),
        Template("relation.next.low", "relation", "next_to", "low", 0.12, (
            "What is next to the {obj}?",
            "What is beside the {obj}?"), standing),
        Template("relation.on.medium", "relation", "on_top_device", "medium", 0.42, (
            "Which appliance is on the {obj}?",
            "What device is on the {obj}? I want to use it."), surfaces),
    )


@functools.cache
def templates(vocabulary: Vocabulary) -> tuple[Template, ...]:
    """Every template, its subjects drawn from the vocabulary's world categories (built once per vocabulary)."""
    return _build(vocabulary)


TEMPLATES: tuple[Template, ...] = templates(builtin_vocabulary())


@functools.cache
def templates_for(category: str, level: str, vocabulary: Vocabulary | None = None) -> tuple[Template, ...]:
    """The templates of one (question category, urgency level) cell."""
    pool = templates(vocabulary if vocabulary is not None else builtin_vocabulary())
    return tuple(t for t in pool if t.category == category and t.level == level)
