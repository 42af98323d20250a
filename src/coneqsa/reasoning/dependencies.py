"""Offline dependency inference between questions (the paper: "locating an object before checking its state").

Question i depends on an earlier question j (edge j -> i) when j finds an object (a location or
existence question about it) and i asks about that same object once found: its state, its colour, or
what it relates to (as the subject or the reference object). Rooms must not contradict: when both
name a room, they name the same one. Only earlier-arrived questions are linked, so inference alone
never makes a cycle; the Question Pool still refuses cycles coming from other sources.
"""

from __future__ import annotations

from collections.abc import Sequence

from coneqsa.reasoning.parsing import ParsedQuestion

__all__ = ["FINDING_KINDS", "NEEDING_KINDS", "infer_dependencies"]

#: Kinds whose exploration finds an object.
FINDING_KINDS = frozenset(("location", "existence"))
#: Kinds that need the object found first.
NEEDING_KINDS = frozenset(("state", "color", "relation"))


def _needs(q: ParsedQuestion) -> set[str]:
    return {name for name in (q.object, q.landmark) if name is not None}


def infer_dependencies(
    new: tuple[str, ParsedQuestion], earlier: Sequence[tuple[str, ParsedQuestion]]
) -> list[str]:
    """The qids in ``earlier`` (questions that arrived before ``new``) that ``new`` depends on, in order.

    ``new`` and each item of ``earlier`` are ``(qid, parsed question)``; a qid equal to ``new``'s is skipped.
    """
    qid, q = new
    if q.kind not in NEEDING_KINDS:
        return []
    needed = _needs(q)
    out: list[str] = []
    for other_qid, other in earlier:
        if other_qid == qid or other_qid in out:
            continue
        if other.kind not in FINDING_KINDS or other.object not in needed:
            continue
        if q.room is not None and other.room is not None and q.room != other.room:
            continue
        out.append(other_qid)
    return out
