"""The words of the household vocabulary, and nothing else of it: the agent's side reads the world's
categories through here.

A user's words must map to something the perception can label, so the category names, their synonyms
and plurals are shared by the world and the agent: they are the language. What the vocabulary says of a
category beyond its words (sizes, placements, room priors, detector confusions, colours and states
drawn) is a fact of the generated world, which the agent must learn elsewhere
(``reasoning/commonsense.py``, ``reasoning/object_beliefs.py``); this module does not expose it, and
``tests/test_layering.py`` checks that no agent-side module reads the catalog's tables any other way.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from coneqsa.catalog import CATEGORIES

__all__ = ["Entry", "lexicon"]


@dataclass(frozen=True, slots=True)
class Entry:
    """A category's words: its ``name``, its ``synonyms`` and its ``plural``."""

    name: str
    synonyms: tuple[str, ...]
    plural: str


@functools.cache
def lexicon() -> Mapping[str, Entry]:
    """Category name -> its words, for the built-in vocabulary, in the catalog's order."""
    return MappingProxyType({name: Entry(cat.name, tuple(cat.synonyms), cat.plural_name)
                             for name, cat in CATEGORIES.items()})
