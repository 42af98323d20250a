"""The typed messages the modules exchange (DESIGN section 5).

The embedded runtime routes them in-process in a fixed order; a distributed runtime carries the same
messages on Redis Streams. Messages hold only what the agent may know: text, choices, parsed fields,
poses and answers, never annotations.
"""

from __future__ import annotations

from dataclasses import dataclass

from coneqsa.reasoning.parsing import ParsedQuestion

__all__ = ["AnswerRequested", "Enqueue", "Message", "QuestionAnswered", "QuestionAsked", "QuestionParsed"]


@dataclass(frozen=True, slots=True)
class QuestionAsked:
    """Generator -> Parser: a question reached the agent at time ``t``."""

    t: float
    qid: str
    text: str
    choices: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class QuestionParsed:
    """Parser -> Finishing Module: the question with its metadata and inferred prerequisites."""

    t: float
    qid: str
    text: str
    choices: tuple[str, ...]
    parsed: ParsedQuestion
    depends_on: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Enqueue:
    """Finishing Module -> Question Pool: memory cannot answer yet; explore for it."""

    t: float
    question: QuestionParsed


@dataclass(frozen=True, slots=True)
class AnswerRequested:
    """Finishing or Stopping Module -> Answering Module."""

    t: float
    qid: str
    confidence: float
    direct: bool = False
    budget_spent: bool = False


@dataclass(frozen=True, slots=True)
class QuestionAnswered:
    """Answering Module -> everyone: the final answer; the pool resolves the question."""

    t: float
    qid: str
    letter: str
    confidence: float
    direct: bool
    budget_spent: bool


Message = QuestionAsked | QuestionParsed | Enqueue | AnswerRequested | QuestionAnswered
