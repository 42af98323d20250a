"""The Generator: instantiates a scenario and emits its questions at their arrival times.

It is the one module that holds the annotations (true answer, urgency): it writes them into the
``question_arrived`` log event for the evaluator, and passes the agent only the text and choices.
"""

from __future__ import annotations

from coneqsa.dataset.schema import Question, Scenario
from coneqsa.events import QuestionArrived
from coneqsa.modules.messages import QuestionAsked

__all__ = ["Generator"]


class Generator:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        order = sorted(range(len(scenario.questions)), key=lambda i: (scenario.questions[i].arrival_s, i))
        self._queue: list[Question] = [scenario.questions[i] for i in order]
        self._next = 0

    @property
    def exhausted(self) -> bool:
        return self._next >= len(self._queue)

    def next_arrival(self) -> float | None:
        return None if self.exhausted else self._queue[self._next].arrival_s

    def due(self, until_t: float) -> list[tuple[QuestionArrived, QuestionAsked]]:
        """Every question arriving at or before ``until_t`` not yet emitted, in arrival order."""
        out = []
        while not self.exhausted and self._queue[self._next].arrival_s <= until_t + 1e-9:
            q = self._queue[self._next]
            self._next += 1
            log = QuestionArrived(
                t=q.arrival_s, qid=q.id, text=q.text, choices=q.choices, answer=q.answer,
                urgency=q.urgency, category=q.category, max_steps=self.scenario.max_steps,
            )
            out.append((log, QuestionAsked(q.arrival_s, q.id, q.text, q.choices)))
        return out

    def annotated_urgency(self, qid: str) -> float:
        """For the ``oracle`` method only: the annotation, which no other method may read."""
        for q in self._queue:
            if q.id == qid:
                return q.urgency
        raise KeyError(qid)
