"""The Answering Module: the final letter from the question and the evidence Group Memory retrieves.

It asks Group Memory for the evidence and the reasoner for its assessment (one score per choice), and
its ``AnswerRule`` (the seam a method fills) picks the letter and the confidence reported with it. The
built-in rule, ``BestChoice``, takes the reasoner's best letter. Each question is answered once.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import ClassVar, Protocol

from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS
from coneqsa.errors import ImplementationError
from coneqsa.modules.base import Module, Outbox
from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.protocol.messages import (
    Answered,
    AnswerRequested,
    EvidenceProvided,
    QuestionParsed,
)
from coneqsa.reasoning.port import Assessment, AssessRequest, Reasoner

__all__ = ["AnswerCase", "AnswerRule", "AnsweringModule", "BestChoice", "carried_assessment", "snapshot_digest"]


@dataclass(frozen=True, slots=True)
class AnswerCase:
    """What an answer rule decides on: the question as parsed, the reasoner's assessment of the final
    evidence (``scores`` empty when it was carried from the module that stopped, on the same model), the
    steps spent on it and whether its budget ran out."""

    question: QuestionView
    assessment: Assessment
    used_steps: int
    budget_spent: bool


class AnswerRule(Protocol):
    """Picks the final answer (made once per episode; deterministic)."""

    def choose(self, case: AnswerCase) -> tuple[str, float]:
        """The letter ("A" to "D", one of the question's real choices) and the confidence to report."""
        ...


class BestChoice:
    """The built-in rule: the reasoner's best letter, with its confidence."""

    Params: ClassVar[type | None] = None

    def __init__(self, params: object = None) -> None:
        pass

    def choose(self, case: AnswerCase) -> tuple[str, float]:
        return case.assessment.letter, case.assessment.confidence


def snapshot_digest(snap: EvidenceSnapshot) -> str:
    """A digest of a snapshot's whole content: an assessment carried by message stands for a call only on
    a snapshot with the same digest."""
    return hashlib.sha256(snap.model_dump_json().encode()).hexdigest()[:32]


def carried_assessment(reasoner: Reasoner, a: Assessment, snap: EvidenceSnapshot) -> dict[str, object]:
    """The fields of an ``AnswerRequested`` that carry a model-backed sender's assessment of ``snap``
    (none for a symbolic reasoner, whose answer the Answering Module recomputes for free)."""
    tag = reasoner.reuse_tag
    return {"letter": a.letter, "memory_version": snap.memory_version, "assessed_by": tag} if tag else {}


def _checked(rule: AnswerRule, got: object, q: QuestionView) -> tuple[str, float]:
    """An answer rule's (letter, confidence), or an ``ImplementationError`` naming the rule: the letter of
    one of the question's real choices (never the padding) and a confidence in [0, 1]."""
    real = [LETTERS[i] for i, c in enumerate(q.choices) if c.strip() != DUMMY_CHOICE]
    if not (isinstance(got, tuple) and len(got) == 2):
        raise ImplementationError(f"{rule!r}: choose() must return (letter, confidence), got {got!r:.80}")
    letter, conf = got
    if letter not in real:
        raise ImplementationError(f"{rule!r}: chose {letter!r}, not the letter of a real choice ({', '.join(real)})")
    if isinstance(conf, bool) or not (isinstance(conf, int | float) and 0.0 <= conf <= 1.0):
        raise ImplementationError(f"{rule!r}: its confidence must be a number in [0, 1], got {conf!r}")
    return letter, float(conf)


class AnsweringModule(Module):
    """Answers each question once; a second request for the same question is ignored."""

    name = "answering"
    subscribes = (QuestionParsed, AnswerRequested, EvidenceProvided)

    def __init__(self, reasoner: Reasoner, rule: AnswerRule | None = None) -> None:
        super().__init__()
        self.reasoner = reasoner
        self.rule: AnswerRule = rule if rule is not None else BestChoice()
        self._questions: dict[str, QuestionParsed] = {}
        self._pending: dict[str, AnswerRequested] = {}
        self._answered: set[str] = set()

    def state(self) -> tuple:
        return (tuple(self._questions), tuple(self._pending), tuple(sorted(self._answered)))

    def on_question_parsed(self, msg: QuestionParsed) -> Outbox:
        self._questions[msg.qid] = msg
        return []

    def on_answer_requested(self, msg: AnswerRequested) -> Outbox:
        if msg.qid in self._answered:
            return []
        self._answered.add(msg.qid)
        purpose = f"answer:{msg.qid}"
        self._pending[purpose] = msg
        return [self.ask_evidence(msg.t, purpose, self._questions[msg.qid])]

    def on_evidence_provided(self, msg: EvidenceProvided) -> Outbox:
        req = self._pending.pop(msg.purpose, None)
        if req is None:
            return []
        snap = msg.snapshots[0]
        tag = self.reasoner.reuse_tag
        q = self.question_view(self._questions[req.qid])
        if tag and req.assessed_by == tag and req.memory_version == snap.memory_version and req.letter:
            # The sender assessed this very snapshot on the same model: its letter stands (no second call).
            self.reasoner.reused()
            a = Assessment(req.letter, req.confidence, "carried")
        else:
            a = self.reasoner.assess([AssessRequest(q, snap)])[0]
        letter, conf = _checked(self.rule, self.rule.choose(AnswerCase(q, a, req.used_steps, req.budget_spent)), q)
        return [Answered(t=msg.t, qid=req.qid, answer=letter, confidence=round(conf, 6),
                         direct=req.used_steps == 0, budget_spent=req.budget_spent)]
