"""The Stopping Module: every ``every`` steps, stop when the evidence is confident or the budget is spent.

A question the Parser could not ground (it names nothing the agent can look for) is stopped after
``ungrounded_steps`` steps rather than spending its whole budget; each stop logs its reason.
"""

from __future__ import annotations

from dataclasses import dataclass

from coneqsa.modules.answering import carried_assessment
from coneqsa.modules.base import Module, Outbox
from coneqsa.protocol.messages import (
    AnswerRequested,
    EvidenceProvided,
    QuestionParsed,
    StopChecked,
    StopRequested,
)
from coneqsa.reasoning.port import AssessRequest, Reasoner

__all__ = ["StoppingConfig", "StoppingModule"]


@dataclass(frozen=True, slots=True)
class StoppingConfig:
    """Stop exploring at or above ``tau_stop``; checked every ``every`` steps (and always at the budget);
    an ungrounded question stops after ``ungrounded_steps``."""

    tau_stop: float = 0.8
    every: int = 1
    ungrounded_steps: int = 1


class StoppingModule(Module):
    name = "stopping"
    subscribes = (QuestionParsed, StopRequested, EvidenceProvided)

    def __init__(self, reasoner: Reasoner, config: StoppingConfig = StoppingConfig()) -> None:
        super().__init__()
        self.reasoner, self.config = reasoner, config
        self._questions: dict[str, QuestionParsed] = {}
        self._pending: dict[str, StopRequested] = {}

    def state(self) -> tuple:
        return (tuple(self._questions), tuple(self._pending))

    def on_question_parsed(self, msg: QuestionParsed) -> Outbox:
        self._questions[msg.qid] = msg
        return []

    def on_stop_requested(self, msg: StopRequested) -> Outbox:
        due = (msg.exhausted or msg.used_steps >= msg.max_steps or msg.used_steps % max(1, self.config.every) == 0
               or self._ungrounded(msg))
        if not due:
            return []
        purpose = f"stop:{msg.qid}:{msg.used_steps}"
        self._pending[purpose] = msg
        return [self.ask_evidence(msg.t, purpose, self._questions[msg.qid])]

    def on_evidence_provided(self, msg: EvidenceProvided) -> Outbox:
        req = self._pending.pop(msg.purpose, None)
        if req is None:
            return []
        q = self.question_view(self._questions[req.qid])
        snap = msg.snapshots[0]
        a = self.reasoner.assess([AssessRequest(q, snap)])[0]
        conf = a.confidence
        spent = req.used_steps >= req.max_steps and not req.exhausted
        reason = _reason(req, conf, self.config.tau_stop, spent, self._ungrounded(req))
        stop = bool(reason)
        out: Outbox = [StopChecked(t=msg.t, qid=req.qid, confidence=round(conf, 6), stop=stop, reason=reason)]
        if stop:
            out.append(AnswerRequested(t=msg.t, qid=req.qid, confidence=conf, used_steps=req.used_steps,
                                       budget_spent=spent, **carried_assessment(self.reasoner, a, snap)))
        return out

    def _ungrounded(self, req: StopRequested) -> bool:
        q = self._questions.get(req.qid)
        return q is not None and not q.grounded and req.used_steps >= self.config.ungrounded_steps


def _reason(req: StopRequested, conf: float, tau: float, spent: bool, ungrounded: bool) -> str:
    """Why exploring stops now ("" when it goes on), first cause first."""
    if conf >= tau:
        return f"confident ({conf:.2f} >= {tau:g})"
    if req.exhausted:
        return f"nothing left to explore: {req.reason}" if req.reason else "nothing left to explore"
    if ungrounded:
        return "ungrounded: the question names nothing the agent can look for"
    if spent:
        return f"step budget spent ({req.max_steps})"
    return ""
