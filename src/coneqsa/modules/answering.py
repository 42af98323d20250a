"""The Answering Module: the final letter from the question and the evidence in Group Memory."""

from __future__ import annotations

from coneqsa.memory.group_memory import GroupMemory
from coneqsa.modules.messages import AnswerRequested, QuestionAnswered, QuestionParsed
from coneqsa.reasoning.symbolic import SymbolicReasoner

__all__ = ["AnsweringModule"]


class AnsweringModule:
    """Answers each question once; a second request for the same question is refused (returns None)."""

    def __init__(self, reasoner: SymbolicReasoner, memory: GroupMemory) -> None:
        self.reasoner, self.memory = reasoner, memory
        self._answered: set[str] = set()

    def reset(self) -> None:
        self._answered.clear()

    def handle(self, req: AnswerRequested, q: QuestionParsed) -> QuestionAnswered | None:
        if req.qid in self._answered:
            return None
        self._answered.add(req.qid)
        a = self.reasoner.assess(q.parsed, q.choices, self.memory)
        return QuestionAnswered(req.t, req.qid, a.letter, a.confidence, req.direct, req.budget_spent)
