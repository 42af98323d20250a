"""Counting model calls per role, so the cost of a real model per step is known before one is plugged in.

A model-backed reasoner (one with a ``reuse_key``: the model it runs on) does not ask its model again
for an assessment its own module has already made: the same question with the same evidence snapshot
(hence the same memory version). ``AssessmentMemo`` keeps those for the newest memory version of each
question only, inside the module's own wrapper, so a service rebuilds it by replaying its inputs and the
embedded and Redis runtimes make the same calls. Between modules, an assessment travels in the message
(``AnswerRequested.letter``, ``Prechecked``), never through shared state: a carried assessment enters
the receiving module's memo (``carry``) only for the very snapshot it was made on. Symbolic reasoners
(no ``reuse_key``) always compute, so the embedded run and its counters are unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.reasoning.parsing import ParsedQuestion
from coneqsa.reasoning.port import (
    Assessment,
    AssessRequest,
    ExplorationAdvice,
    FrontierCandidate,
    QuestionParser,
    Reasoner,
    SeparateRoles,
    Understanding,
)

__all__ = ["AssessmentMemo", "CallCounter", "CountingParser", "CountingReasoner"]

_Entry = tuple[QuestionView, EvidenceSnapshot, Assessment]


@dataclass(slots=True)
class AssessmentMemo:
    """One module's assessments by question, kept for the question's newest memory version only."""

    entries: dict[str, tuple[int, list[_Entry]]] = field(default_factory=dict)

    def get(self, req: AssessRequest) -> Assessment | None:
        version, seen = self.entries.get(req.question.qid, (-1, []))
        if version != req.evidence.memory_version:
            return None
        return next((a for q, ev, a in seen if q == req.question and ev == req.evidence), None)

    def put(self, req: AssessRequest, a: Assessment) -> None:
        qid, v = req.question.qid, req.evidence.memory_version
        version, seen = self.entries.get(qid, (-1, []))
        if v > version:
            self.entries[qid] = (v, [(req.question, req.evidence, a)])
        elif v == version:
            seen.append((req.question, req.evidence, a))


@dataclass(slots=True)
class CallCounter:
    """Calls per role (``assess:<role>``, ``advise``, ``parse``) and the questions they carried; an
    assessment reused instead of a model call counts as ``reused:<role>``."""

    calls: dict[str, int] = field(default_factory=dict)

    def add(self, key: str, n: int = 1) -> None:
        self.calls[key] = self.calls.get(key, 0) + n

    def counts(self) -> dict[str, int]:
        return dict(sorted(self.calls.items()))

    def parser(self, parser: QuestionParser | Understanding, dependencies: object = None) -> CountingParser:
        """The Parser module's port, counted: ``parser`` itself when it reads a question and its
        dependencies in one request (a model's ``understand``), else ``parser`` then ``dependencies``."""
        one = parser if getattr(parser, "combined", None) is not None else SeparateRoles(parser, dependencies)  # type: ignore[arg-type]
        return CountingParser(one, self)


@dataclass(slots=True)
class CountingReasoner:
    """One module's reasoner, counted; a model-backed one remembers its own assessments (``memo``)."""

    inner: Reasoner
    counter: CallCounter
    role: str
    memo: AssessmentMemo = field(default_factory=AssessmentMemo)

    @property
    def reuse_tag(self) -> str:
        """The model this reasoner asks, as text ("" for a symbolic one): an assessment made by a reasoner of
        the same tag on the same evidence may stand for a new call (``AnswerRequested.assessed_by``)."""
        key = getattr(self.inner, "reuse_key", None)
        if key is None:
            return ""
        return "|".join(map(str, key)) if isinstance(key, tuple) else str(key)

    def reused(self, n: int = 1) -> None:
        """Counts assessments taken from a message instead of asked (see ``AnsweringModule``)."""
        self.counter.add(f"reused:{self.role}", n)

    @property
    def recheck_tag(self) -> str:
        """The tag of the model that can also assess the Finishing Module's waiting questions in this
        reasoner's stop check (``assess_with_recheck``); "" when it cannot."""
        return self.reuse_tag if getattr(self.inner, "recheck", None) is not None else ""

    def carry(self, req: AssessRequest, a: Assessment) -> None:
        """Takes an assessment made elsewhere of exactly ``req`` on this reasoner's model (a later
        ``assess`` of ``req`` reuses it and counts ``reused:<role>``)."""
        self.memo.put(req, a)

    def assess_with_recheck(self, own: AssessRequest,
                            waiting: Sequence[AssessRequest]) -> tuple[Assessment, list[Assessment] | None]:
        """``own`` assessed, with the waiting questions' finishing assessments in the same request when the
        model allows (``recheck_tag``); None for those otherwise."""
        cached = self.memo.get(own)
        if not self.recheck_tag or not waiting or cached is not None:
            return self.assess([own])[0], None
        self.counter.add(f"assess:{self.role}")
        self.counter.add(f"assessed:{self.role}")
        self.counter.add("assessed:recheck_in_stop", len(waiting))
        a, pre = self.inner.assess_with_recheck(own, waiting)  # type: ignore[attr-defined]
        self.memo.put(own, a)
        return a, pre

    def assess(self, requests: Sequence[AssessRequest]) -> list[Assessment]:
        if getattr(self.inner, "reuse_key", None) is None:
            self.counter.add(f"assess:{self.role}")
            self.counter.add(f"assessed:{self.role}", len(requests))
            return self.inner.assess(requests)
        memo = self.memo
        got = [memo.get(r) for r in requests]
        missing = [r for r, a in zip(requests, got, strict=True) if a is None]
        if len(missing) < len(requests):
            self.counter.add(f"reused:{self.role}", len(requests) - len(missing))
        if missing:
            self.counter.add(f"assess:{self.role}")
            self.counter.add(f"assessed:{self.role}", len(missing))
            fresh = iter(self.inner.assess(missing))
            for i, r in enumerate(requests):
                if got[i] is None:
                    got[i] = a = next(fresh)
                    memo.put(r, a)
        return [a for a in got if a is not None]

    def advise(self, question: QuestionView, frontiers: Sequence[FrontierCandidate],
               evidence: EvidenceSnapshot) -> ExplorationAdvice:
        self.counter.add("advise")
        self.counter.add("advised_frontiers", len(frontiers))
        return self.inner.advise(question, frontiers, evidence)


@dataclass(slots=True)
class CountingParser:
    """The Parser module's ``Understanding``, counting one ``parse`` call per question."""

    inner: Understanding
    counter: CallCounter

    def understand(self, qid: str, text: str, choices: Sequence[str],
                   earlier: Sequence[tuple[str, ParsedQuestion]]) -> tuple[ParsedQuestion, list[str]]:
        self.counter.add("parse")
        return self.inner.understand(qid, text, choices, earlier)
