"""The Finishing Module: answer from Group Memory when it already holds the evidence (zero steps)."""

from __future__ import annotations

from coneqsa.memory.group_memory import GroupMemory
from coneqsa.modules.messages import AnswerRequested, Enqueue, QuestionParsed
from coneqsa.reasoning.symbolic import Assessment, SymbolicReasoner

__all__ = ["FinishingModule"]


class FinishingModule:
    """Asks the reasoner whether memory answers ``q`` with confidence at least ``tau_direct``.

    With ``enabled=False`` (the sequential baselines) every question goes to the pool.
    """

    def __init__(self, reasoner: SymbolicReasoner, memory: GroupMemory, tau_direct: float, *,
                 enabled: bool = True) -> None:
        self.reasoner, self.memory, self.tau, self.enabled = reasoner, memory, tau_direct, enabled

    def check(self, q: QuestionParsed) -> Assessment | None:
        """The assessment when memory answers ``q`` now, else None."""
        if not self.enabled:
            return None
        a = self.reasoner.assess(q.parsed, q.choices, self.memory)
        return a if a.confidence >= self.tau else None

    def handle(self, q: QuestionParsed) -> AnswerRequested | Enqueue:
        a = self.check(q)
        if a is not None:
            return AnswerRequested(q.t, q.qid, a.confidence, direct=True)
        return Enqueue(q.t, q)
