"""Stop when the best answer leads the runner-up by a margin.

The Stopping Module gives a stop rule the reasoner's assessment of the evidence: a support score for
every choice (``Assessment.scores``), not only the best letter, so a rule can look at how clearly the
evidence separates the choices.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from coneqsa.methods import Progress, StopCase


@dataclass(frozen=True)
class MarginParams:
    """``margin``: the lead the best choice needs over the runner-up; ``every``: check every that many
    steps; ``ungrounded_steps``: a question that names nothing perceivable stops after these steps."""

    margin: float = 0.5
    every: int = 1
    ungrounded_steps: int = 1

    def __post_init__(self) -> None:
        if not 0.0 < self.margin <= 1.0:
            raise ValueError(f"margin must be in (0, 1], got {self.margin!r}")
        if self.every < 1 or self.ungrounded_steps < 0:
            raise ValueError("every must be >= 1 and ungrounded_steps >= 0")


class MarginStop:
    """Stop at a lead of ``margin``; without scores (a carried assessment) the confidence is the lead."""

    Params: ClassVar[type] = MarginParams

    def __init__(self, params: MarginParams) -> None:
        self.params = params

    def due(self, progress: Progress) -> bool:
        return progress.used_steps % self.params.every == 0 or not progress.grounded

    def decide(self, case: StopCase) -> str:
        a, p = case.assessment, self.params
        lead = a.margin()
        lead = a.confidence if lead is None else lead
        if lead >= p.margin:
            return f"margin ({lead:.2f} >= {p.margin:g})"
        if not case.progress.grounded and case.progress.used_steps >= p.ungrounded_steps:
            return "ungrounded: the question names nothing the agent can look for"
        return ""  # the module stops anyway when the budget is spent or nothing is left to explore
