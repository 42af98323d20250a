"""What the agent did not understand of a question, in words for the person who asked it (``coneqsa ask``).

The decisions are the parsed question's own (``QuestionParsed``, whichever parser made it): whether it
names anything the agent can look for (``grounded``), its kind, its choices. The words are read again
with the offline Parser's vocabulary, to name what was lost: a subject the agent cannot recognise (the
Parser's ``unknown``: "keys"), a subject read by meaning as the nearest category it can recognise, and a
place phrase ("in the garage") naming no room type the agent knows, which leaves the question about the
whole house. Nothing here changes how a question is answered.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Final

from coneqsa.dataset.schema import DUMMY_CHOICE
from coneqsa.protocol.messages import QuestionParsed
from coneqsa.reasoning.parsing import Parser
from coneqsa.reasoning.vocabulary import Mention, phrase_table, question_tokens, scan, split_inline_choices

__all__ = ["Understanding", "unknown_places"]

_PLACE_PREPOSITIONS: Final = frozenset(("in", "inside", "into", "at"))
_DETERMINERS: Final = frozenset(("the", "my", "our", "your", "a", "an", "this", "that", "his", "her", "their"))
#: Words after "in the" / "at the" that are not a room: times, parts of a place, the house itself.
_NOT_ROOMS: Final = frozenset((
    "moment", "morning", "evening", "night", "afternoon", "day", "daytime", "time", "meantime", "past", "end",
    "middle", "corner", "top", "bottom", "back", "front", "side", "centre", "center", "way", "dark", "light",
    "house", "home", "apartment", "flat", "building", "same", "first", "last", "world", "hurry", "rush", "minute",
    "second", "while", "bit", "case", "general", "fact", "mood", "order",
))
#: Words that end a place phrase ("in the garage right now", "in the shed or ...").
_PHRASE_END: Final = frozenset((
    "or", "and", "right", "now", "still", "today", "currently", "is", "are", "was", "were", "on", "off", "open",
    "closed", "of", "with", "near", "next", "to", "by", "for", "please", "again", "too", "as", "well", "there",
    "in", "at", "inside", "into", "from", "under", "behind", "above", "beside", "below", "can", "could", "do",
))
_SENTENCE_END = re.compile(r"[.!?;:]+(?:\s+|$)")
#: A few words of English that almost every question holds; one without any does not read as English.
_ENGLISH: Final = frozenset((
    "is", "are", "was", "were", "the", "a", "an", "there", "what", "where", "which", "how", "do", "does", "did",
    "in", "on", "of", "any", "my", "i", "you", "we", "it", "have", "has", "can", "many", "color", "colour",
    "room", "house", "left", "turned", "who", "tell", "me",
))
_KINDS_WITH_ANSWERS: Final = {  # kind -> (how to name it, example choices)
    "location": ("a 'where' question", "kitchen,bedroom,bathroom"),
    "counting": ("a 'how many' question", "0,1,2,3"),
    "color": ("a colour question", "white,black,brown"),
}


class _NoUrgency:
    """The re-reading needs the Parser's grammar only; the urgency of the question is not asked here."""

    def estimate(self, text: str) -> float:
        return 0.0


def unknown_places(words: Sequence[str], mentions: Sequence[Mention]) -> list[str]:
    """The place phrases ("in the garage", "at the shed") whose words name no room or object the
    vocabulary knows, nor a time or a part of a place ("at the moment", "in the corner")."""
    out = []
    for i in range(len(words) - 2):
        if words[i] not in _PLACE_PREPOSITIONS or words[i + 1] not in _DETERMINERS:
            continue
        end = i + 2
        while end < len(words) and end - (i + 2) < 3 and words[end] not in _PHRASE_END:
            end += 1
        span = words[i + 2:end]
        if not span or set(span) & _NOT_ROOMS or any(m.start < end and m.end > i + 2 for m in mentions):
            continue
        if span[-1] in ("room", "rooms") and any(w.endswith(("'s", "'")) for w in span):
            continue  # "the kids' room": the Parser reads a possessive room as a bedroom
        out.append(" ".join(span))
    return out


class Understanding:
    """Builds the notes of a parsed question; holds the vocabulary, so build it once per agent."""

    def __init__(self) -> None:
        self._parser = Parser(_NoUrgency())
        self._table = phrase_table()

    def notes(self, parsed: QuestionParsed) -> tuple[str, ...]:
        """One plain sentence per thing the agent did not understand of ``parsed`` (none: it understood)."""
        body, _ = split_inline_choices(parsed.text)
        words = question_tokens(body)
        if not words:
            return ()
        again = self._parser.parse(parsed.text, parsed.choices)
        unknown = again.unknown
        out: list[str] = []
        if not parsed.grounded:
            if not set(words) & _ENGLISH:
                out.append("not understood: the question does not read as English, the only language the agent "
                           "reads; the answer is a guess")
            else:
                what = f"'{unknown}' is not something it can recognise" if unknown else "it names no object it knows"
                out.append(f"not understood: {what}; the answer is a guess")
        elif unknown and again.similarity is not None and again.object == parsed.object:
            out.append(f"'{unknown}' was read as {again.object}, the nearest thing the agent can recognise "
                       f"(similarity {again.similarity:.2f})")
        elif unknown:
            out.append(f"part of the question was dropped: '{unknown}' is not something the agent can recognise")
        if parsed.room is None:  # a room the agent knows narrows the question; else name what did not
            for place in self._unknown_places(body):
                out.append(f"part of the question was dropped: '{place}' is not a room the agent knows, so the "
                           "question was taken as about anywhere in the house")
        real = [c.strip().lower() for c in parsed.choices if c.strip() and c.strip() != DUMMY_CHOICE]
        if parsed.kind in _KINDS_WITH_ANSWERS and real and set(real) <= {"yes", "no"}:
            name, example = _KINDS_WITH_ANSWERS[parsed.kind]
            out.append(f"{name} with Yes/No choices: the answer can only be Yes or No; give the possible answers "
                       f"as choices (--choices {example})")
        return tuple(out)

    def _unknown_places(self, body: str) -> list[str]:
        """``unknown_places`` of each sentence of ``body`` ("I'm in a hurry." is a sentence of its own)."""
        out = []
        for sentence in _SENTENCE_END.split(body):
            words = question_tokens(sentence)
            out += [p for p in unknown_places(words, scan(words, self._table)) if p not in out]
        return out
