"""The reasoner port: what the modules ask of a model, batched, over evidence snapshots (docs/design.md §6).

A reasoner never sees live memory. Each call takes questions (``QuestionView``) and the evidence
snapshots Group Memory built for them, and is batched so that a real model costs one request per
decision: one ``assess`` call for every waiting question, one ``advise`` call for all frontiers of a
step. The symbolic reasoner implements it offline; an OpenAI-compatible backend implements the same.
The Parser's roles (structure, urgency, dependencies) have their own small protocols. A backend whose
roles share one model may also serve several roles in one request (``reasoning/openai/reasoner.py``:
``understand``, ``assess_with_recheck``); the modules use those only where a reasoner offers them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.reasoning.parsing import ParsedQuestion

__all__ = [
    "AssessRequest", "Assessment", "DependencyInferer", "ExplorationAdvice", "FrontierCandidate",
    "QuestionParser", "Reasoner",
]


@dataclass(frozen=True, slots=True)
class Assessment:
    """The reasoner's current best answer and its confidence (in [0, 1]) that the evidence supports it."""

    letter: str
    confidence: float
    reason: str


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

    def assess(self, requests: Sequence[AssessRequest]) -> list[Assessment]:
        """One assessment per request, in input order."""
        ...

    def advise(self, question: QuestionView, frontiers: Sequence[FrontierCandidate],
               evidence: EvidenceSnapshot) -> ExplorationAdvice:
        """How promising each frontier is for the question (one call per step)."""
        ...


class QuestionParser(Protocol):
    """Question text and choices to the structured reading (kind, targets, scope, urgency, ...)."""

    def parse(self, text: str, choices: Sequence[str] = ()) -> ParsedQuestion: ...


class DependencyInferer(Protocol):
    """The earlier questions (qids) a new question needs answered first."""

    def infer(self, new: tuple[str, ParsedQuestion],
              earlier: Sequence[tuple[str, ParsedQuestion]]) -> list[str]: ...
