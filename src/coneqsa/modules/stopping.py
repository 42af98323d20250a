"""The Stopping Module: every ``every`` steps, stop when the evidence is confident or the budget is spent."""

from __future__ import annotations

from dataclasses import dataclass

from coneqsa.memory.group_memory import GroupMemory
from coneqsa.modules.messages import QuestionParsed
from coneqsa.reasoning.symbolic import SymbolicReasoner

__all__ = ["StopDecision", "StoppingModule"]


@dataclass(frozen=True, slots=True)
class StopDecision:
    checked: bool
    stop: bool
    confidence: float
    budget_spent: bool = False


class StoppingModule:
    def __init__(self, reasoner: SymbolicReasoner, memory: GroupMemory, tau_stop: float, every: int = 1) -> None:
        self.reasoner, self.memory, self.tau, self.every = reasoner, memory, tau_stop, max(1, every)

    def check(self, q: QuestionParsed, used_steps: int, max_steps: int) -> StopDecision:
        """Decide after a step: stop when confident (checked every ``every`` steps) or out of budget."""
        if used_steps >= max_steps:
            conf = self.reasoner.assess(q.parsed, q.choices, self.memory).confidence
            return StopDecision(True, True, conf, budget_spent=True)
        if used_steps % self.every != 0:
            return StopDecision(False, False, 0.0)
        conf = self.reasoner.assess(q.parsed, q.choices, self.memory).confidence
        return StopDecision(True, conf >= self.tau, conf)
