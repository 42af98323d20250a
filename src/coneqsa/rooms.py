"""Room labels: which room type a label names, and whether a label answers for the room a question asks.

Pure text rules shared by the reasoners and the Planner, so that "the kitchen" means the same to both.
"""

from __future__ import annotations

from coneqsa.catalog import ROOM_TYPES

__all__ = ["room_matches", "room_type_of"]

#: The room types, longest first, so that "dining room" is found before "room" would be.
_TYPES_LONGEST_FIRST = tuple(sorted(ROOM_TYPES, key=len, reverse=True))


def room_type_of(label: str) -> str | None:
    """The room type a room label names: "master bedroom" -> "bedroom", "kitchen" -> "kitchen"."""
    low = label.lower()
    for t in _TYPES_LONGEST_FIRST:
        if t in low:
            return t
    return None


def room_matches(label: str | None, wanted: str) -> bool:
    """Whether a room label (of a view or of the map) names the room a question asks about."""
    if not label:
        return False
    a, b = label.lower(), wanted.lower()
    if a in ROOM_TYPES and a != b and room_type_of(b) == a:
        return True  # a label that gives only the type ("bathroom") may be the named room asked about
    return a == b or (b in ROOM_TYPES and room_type_of(a) == b and not _is_other_named(a, b))


def _is_other_named(label: str, wanted_type: str) -> bool:
    """A named room ("guest bathroom") only answers for its bare type when the question says the type."""
    return label != wanted_type and label.endswith(wanted_type) and label.split()[0] in ("guest", "second")
