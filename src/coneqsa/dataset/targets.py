"""What a question is about, in coarse groups: furniture and appliances, small objects, or things that
are not objects (surfaces, lights, hazards, doors and windows); and which category a question's text names.

Used by the dataset generator to ask about the groups in the proportions real CAEQs questions show
(``benchmarks/vocabulary_stats.py`` measures both), never by the agent.
"""

from __future__ import annotations

import re
from functools import cache

from coneqsa.catalog import Category, Vocabulary, builtin_vocabulary

__all__ = ["PROPORTION_WEIGHTS", "TARGET_GROUPS", "mentioned_category", "proportion_weight", "question_kind",
           "target_group"]

#: The coarse groups, in report order.
TARGET_GROUPS: tuple[str, ...] = ("furniture/appliance", "small object", "non-object")
_SMALL_M = 0.5


def target_group(cat: Category) -> str:
    """"non-object" for hazards, lights, fixtures and surfaces; "small object" for a thing that stands on
    another and is under half a metre, or a movable thing of under 0.2 m2; else "furniture/appliance"."""
    if cat.kind != "object":
        return "non-object"
    sx, sy, h = cat.size
    if cat.placement == "surface" and max(sx, sy) < _SMALL_M and h < _SMALL_M:
        return "small object"
    if cat.movable and sx * sy < 0.2:
        return "small object"
    return "furniture/appliance"


#: How much likelier the generator picks a question about each group (and each kind of non-object) than
#: the drafts' own weights say, tuned by hand so that a generated test split's shares come near those of
#: the real CAEQs sample (``benchmarks/vocabulary_stats.py`` prints both).
PROPORTION_WEIGHTS: dict[str, float] = {"furniture/appliance": 1.3, "small object": 0.4, "non-object": 1.5,
                                        "hazard": 30.0, "light": 0.5, "fixture": 0.4, "surface": 1.5}


def proportion_weight(cat: Category) -> float:
    """The generator's weight for a question about ``cat``: its group's, times its kind's for a non-object."""
    w = PROPORTION_WEIGHTS[target_group(cat)]
    return w * PROPORTION_WEIGHTS[cat.kind] if cat.kind != "object" else w


_WORD = re.compile(r"[a-z0-9]+(?:['-][a-z0-9]+)*")


def _tokens(text: str) -> list[str]:
    return _WORD.findall(text.lower())


def _plurals(word: str) -> tuple[str, ...]:
    if word.endswith(("s", "x", "ch", "sh")):
        return (word + "es",)
    if word.endswith("y") and len(word) > 2 and word[-2] not in "aeiou":
        return (word[:-1] + "ies",)
    return (word + "s",)


@cache
def _phrases(vocabulary: Vocabulary) -> dict[tuple[str, ...], str]:
    """Token tuple -> category: names, synonyms, plurals, first writer wins."""
    table: dict[tuple[str, ...], str] = {}
    for cat in vocabulary.categories.values():
        for n in (cat.name, *cat.synonyms, cat.plural_name):
            *head, last = n.split(" ")
            for form in (n, *(" ".join([*head, p]) for p in _plurals(last))):
                table.setdefault(tuple(_tokens(form)), cat.name)
    # common misspellings and household words the real questions use for the same things
    for alias, name in (("dinning table", "dining table"), ("table", "dining table"), ("carpet", "rug"),
                        ("television", "tv"), ("lamp", "floor lamp")):
        if name in vocabulary.categories:
            table.setdefault(tuple(_tokens(alias)), name)
    return table


def mentioned_category(text: str, vocabulary: Vocabulary | None = None) -> str | None:
    """The first category the text names (longest phrase at each position), or None."""
    vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
    table = _phrases(vocab)
    longest = max(len(k) for k in table)
    toks = _tokens(text)
    for i in range(len(toks)):
        for n in range(min(longest, len(toks) - i), 0, -1):
            name = table.get(tuple(toks[i:i + n]))
            if name is not None:
                return name
    return None


def question_kind(stem: str) -> str:
    """A question's kind from its wording: existence, counting, state, color, material, location, relation
    or other (the generated questions say theirs in ``meta``; a real one only in its words)."""
    s = stem.lower()
    if s.startswith("how many") or " how many " in s:
        return "counting"
    if "colo" in s and s.lstrip().startswith(("what", "which")):
        return "color"
    if "made of" in s or "material" in s:
        return "material"
    if re.search(r"\bwhere\b|\bwhich room\b", s):
        return "location"
    if re.search(r"^(what|which) .*\b(on|next to|beside|near|under)\b", s) or \
            re.search(r"^(is|are) the .*\b(next to|beside|near|on top of|under)\b", s):
        return "relation"
    if re.search(r"\b(turned on|turned off|open|closed|on|off|running|emptied|clean)\?", s) or \
            re.search(r"^is the .* (on|off|open|closed)\b", s):
        return "state"
    if re.search(r"\bis there\b|\bare there\b|\bany\b|\bcan you see\b|\bdo you see\b", s):
        return "existence"
    return "other"
