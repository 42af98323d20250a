"""The Stopping Module: every ``every`` steps, stop when the evidence is confident or the budget is spent.

A question the Parser could not ground (it names nothing the agent can look for) is stopped after
``ungrounded_steps`` steps rather than spending its whole budget; each stop logs its reason. When its
model also serves the Finishing Module (``recheck_tag``), a stop check asks in the same request about
the questions waiting in the pool, at the same memory version, and sends those assessments to the
Finishing Module (``Prechecked``) for the re-check that follows the step: one request instead of two.
"""

from __future__ import annotations

from dataclasses import dataclass

from coneqsa.modules.answering import carried_assessment, snapshot_digest
from coneqsa.modules.base import Module, Outbox
from coneqsa.modules.finishing import TracksWaiting, Waiting
from coneqsa.protocol.messages import (
    Answered,
    AnswerRequested,
    EvidenceProvided,
    PoolUpdated,
    Prechecked,
    PrecheckItem,
    Preempted,
    QuestionParsed,
    Selected,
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


class StoppingModule(TracksWaiting, Module):
    name = "stopping"
    subscribes = (QuestionParsed, StopRequested, EvidenceProvided, PoolUpdated, Selected, Preempted, Answered)

    def __init__(self, reasoner: Reasoner, config: StoppingConfig = StoppingConfig(), *,
                 recheck_waiting: bool = False) -> None:
        """``recheck_waiting``: the Finishing Module re-checks the waiting questions after each step (it is
        enabled), so a stop check on its model may carry that re-check."""
        super().__init__()
        self.reasoner, self.config = reasoner, config
        self.recheck_waiting = recheck_waiting
        self._questions: dict[str, QuestionParsed] = {}
        self._pending: dict[str, StopRequested] = {}
        self._wait = Waiting()  # read only when the model also serves the Finishing Module

    def state(self) -> tuple:
        return (tuple(self._questions), tuple(self._pending), self._wait.pool, self._wait.current)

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
        waiting = ()
        if self.recheck_waiting and getattr(self.reasoner, "recheck_tag", ""):
            waiting = tuple(self._questions[q] for q in self._wait.questions() if q != msg.qid and q in self._questions)
        return [self.ask_evidence(msg.t, purpose, self._questions[msg.qid], *waiting)]

    def on_evidence_provided(self, msg: EvidenceProvided) -> Outbox:
        req = self._pending.pop(msg.purpose, None)
        if req is None:
            return []
        q = self.question_view(self._questions[req.qid])
        snap, *others = msg.snapshots
        carried: Outbox = []
        if others:
            waiting = [AssessRequest(self.question_view(self._questions[s.qid]), s) for s in others]
            a, pre = self.reasoner.assess_with_recheck(AssessRequest(q, snap), waiting)  # type: ignore[attr-defined]
            if pre is not None:
                carried = [Prechecked(t=msg.t, assessed_by=self.reasoner.recheck_tag, items=tuple(  # type: ignore[attr-defined]
                    PrecheckItem(qid=r.question.qid, snapshot=snapshot_digest(r.evidence), letter=p.letter,
                                 confidence=p.confidence, reason=p.reason) for r, p in zip(waiting, pre, strict=True)))]
        else:
            a = self.reasoner.assess([AssessRequest(q, snap)])[0]
        conf = a.confidence
        spent = req.used_steps >= req.max_steps and not req.exhausted
        reason = _reason(req, conf, self.config.tau_stop, spent, self._ungrounded(req))
        stop = bool(reason)
        out: Outbox = [StopChecked(t=msg.t, qid=req.qid, confidence=round(conf, 6), stop=stop, reason=reason)]
        if stop:
            out.append(AnswerRequested(t=msg.t, qid=req.qid, confidence=conf, used_steps=req.used_steps,
                                       budget_spent=spent, **carried_assessment(self.reasoner, a, snap)))
        return out + carried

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
