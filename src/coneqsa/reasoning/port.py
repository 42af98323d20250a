"""The reasoner port: what the modules ask of a model, batched, over evidence snapshots (docs/design.md §6).

A reasoner never sees live memory. Each call takes questions (``QuestionView``) and the evidence
snapshots Group Memory built for them, and is batched so that a real model costs one request per
decision: one ``assess`` call for every waiting question, one ``advise`` call for all frontiers of a
step. The symbolic reasoner implements it offline; an OpenAI-compatible backend implements the same.
The Parser's roles (structure, urgency, dependencies) have their own small protocols.

Saving model calls is part of the port, so that modules never ask what backend they hold: a reasoner
says which model it runs on (``reuse_tag``, "" when an assessment costs nothing to recompute) and
whether a stop check may carry the Finishing Module's re-check in the same request (``recheck_tag``,
``assess_with_recheck``); ``carry`` takes an assessment made elsewhere on the same model, ``reused``
counts one taken from a message. ``FreeCalls`` gives the answers of a reasoner whose calls cost
nothing (the symbolic one): no tags, nothing carried. A Parser whose roles share one model reads a
question and its dependencies in one request (``Understanding.understand``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.reasoning.parsing import ParsedQuestion

__all__ = [
    "AssessRequest", "Assessment", "DependencyInferer", "ExplorationAdvice", "FreeCalls", "FrontierCandidate",
    "QuestionParser", "Reasoner", "SeparateRoles", "Understanding",
]


@dataclass(frozen=True, slots=True)
class Assessment:
    """The reasoner's current best answer and its confidence (in [0, 1]) that the evidence supports it.

    ``scores``: the support the evidence gives each choice, in choice order, each in [0, 1], the best
    letter's equal to ``confidence`` and the padding choices' 0 (so that margin or entropy rules can be
    written); empty when the reasoner gives only its best letter (a model, or an assessment carried in
    a message)."""

    letter: str
    confidence: float
    reason: str
    scores: tuple[float, ...] = ()

    def margin(self) -> float | None:
        """The best score's lead over the runner-up, or None without scores."""
        if len(self.scores) < 2:
            return None
        top, second = sorted(self.scores, reverse=True)[:2]
        return top - second


@dataclass(frozen=True, slots=True)
class AssessRequest:
    question: QuestionView
    evidence: EvidenceSnapshot


@dataclass(frozen=True, slots=True)
class FrontierCandidate:
    """A frontier the Planner could go to: where, the room label around it, and how much it opens (0-1)."""

    centroid: tuple[float, float]
    room: str | None
    opening: float


@dataclass(frozen=True, slots=True)
class ExplorationAdvice:
    """Relevance in [0, 1] of each candidate frontier to the question, in input order, and whether the
    question's room should be walked into before memory can rule on it (small objects are seen only
    from nearby)."""

    relevance: tuple[float, ...]
    visit_room: bool = False


class Reasoner(Protocol):
    """The model roles of the Finishing, Stopping and Answering Modules and of the Planner."""

    @property
    def reuse_tag(self) -> str:
        """The model this reasoner asks ("" when its calls cost nothing): an assessment made by a reasoner
        of the same tag on the same evidence may stand for a new call."""
        ...

    @property
    def recheck_tag(self) -> str:
        """The tag of a model that can also assess the Finishing Module's waiting questions in a stop
        check's request (``assess_with_recheck``); "" when it cannot."""
        ...

    def assess(self, requests: Sequence[AssessRequest]) -> list[Assessment]:
        """One assessment per request, in input order."""
        ...

    def assess_with_recheck(self, own: AssessRequest,
                            waiting: Sequence[AssessRequest]) -> tuple[Assessment, list[Assessment] | None]:
        """``own`` assessed, with the waiting questions' assessments in the same request when the model
        allows (``recheck_tag``); None for those otherwise."""
        ...

    def carry(self, request: AssessRequest, assessment: Assessment) -> None:
        """Takes an assessment made elsewhere of exactly ``request`` on this reasoner's model."""
        ...

    def reused(self, n: int = 1) -> None:
        """Counts assessments taken from a message instead of asked."""
        ...

    def advise(self, question: QuestionView, frontiers: Sequence[FrontierCandidate],
               evidence: EvidenceSnapshot) -> ExplorationAdvice:
        """How promising each frontier is for the question (one call per step)."""
        ...


class FreeCalls:
    """The call-saving part of the port for a reasoner whose calls cost nothing: no tag, nothing bundled,
    carried or counted (mixed into the symbolic reasoner; a subclass defines ``assess`` and ``advise``)."""

    reuse_tag = ""
    recheck_tag = ""

    def assess(self, requests: Sequence[AssessRequest]) -> list[Assessment]:  # pragma: no cover - abstract
        raise NotImplementedError

    def assess_with_recheck(self, own: AssessRequest,
                            waiting: Sequence[AssessRequest]) -> tuple[Assessment, list[Assessment] | None]:
        return self.assess([own])[0], None

    def carry(self, request: AssessRequest, assessment: Assessment) -> None:
        return None

    def reused(self, n: int = 1) -> None:
        return None


class QuestionParser(Protocol):
    """Question text and choices to the structured reading (kind, targets, scope, urgency, ...)."""

    def parse(self, text: str, choices: Sequence[str] = ()) -> ParsedQuestion: ...


class DependencyInferer(Protocol):
    """The earlier questions (qids) a new question needs answered first."""

    def infer(self, new: tuple[str, ParsedQuestion],
              earlier: Sequence[tuple[str, ParsedQuestion]]) -> list[str]: ...


class Understanding(Protocol):
    """The Parser module's port: a new question's reading and the earlier questions it depends on, in
    one call (one request when a model serves both roles)."""

    def understand(self, qid: str, text: str, choices: Sequence[str],
                   earlier: Sequence[tuple[str, ParsedQuestion]]) -> tuple[ParsedQuestion, list[str]]: ...


@dataclass(frozen=True, slots=True)
class SeparateRoles:
    """``Understanding`` from a parser and a dependency rule asked one after the other (``dependencies``
    None: no dependencies)."""

    parser: QuestionParser
    dependencies: DependencyInferer | None = None

    def understand(self, qid: str, text: str, choices: Sequence[str],
                   earlier: Sequence[tuple[str, ParsedQuestion]]) -> tuple[ParsedQuestion, list[str]]:
        p = self.parser.parse(text, choices)
        deps = self.dependencies.infer((qid, p), earlier) if self.dependencies is not None else []
        return p, deps
