"""The Stopping Module: after a step, whether to stop exploring for the question and answer it now.

Its ``StopRule`` (the seam a method fills) says when a check is due and, given the reasoner's
assessment of the evidence (a score for every choice), why to stop ("" to go on). The module asks for
the evidence, logs every check with its reason, and stops a question whose budget is spent or whose
exploration is exhausted whatever the rule says. The built-in rule, ``ConfidenceStop``: every ``every``
steps, stop at ``tau_stop`` confidence; a question the Parser could not ground (it names nothing the
agent can look for) stops after ``ungrounded_steps`` steps rather than spending its whole budget.

When its reasoner's model also serves the Finishing Module (the port's ``recheck_tag``), a stop check
asks in the same request about the questions waiting in the pool, at the same memory version, and sends
those assessments to the Finishing Module (``Prechecked``) for the re-check that follows the step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

from coneqsa.errors import ImplementationError
from coneqsa.modules.answering import carried_assessment, snapshot_digest
from coneqsa.modules.base import Module, Outbox
from coneqsa.modules.finishing import TracksWaiting, Waiting
from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.protocol.messages import (
    Answered,
    AnswerRequested,
    EvidenceProvided,
    PoolUpdated,
    Prechecked,
    PrecheckItem,
    Preempted,
    QuestionParsed,
    Released,
    Selected,
    StopChecked,
    StopRequested,
)
from coneqsa.reasoning.port import Assessment, AssessRequest, Reasoner

__all__ = ["ConfidenceStop", "Progress", "StopCase", "StopRule", "StoppingConfig", "StoppingModule"]


@dataclass(frozen=True, slots=True)
class Progress:
    """Where exploring for a question stands after a step: steps spent of its budget, whether the Planner
    found nothing left to explore (and why), and whether the Parser grounded the question."""

    qid: str
    used_steps: int
    max_steps: int
    exhausted: bool = False
    exhausted_reason: str = ""
    grounded: bool = True

    @property
    def budget_spent(self) -> bool:
        return self.used_steps >= self.max_steps and not self.exhausted


@dataclass(frozen=True, slots=True)
class StopCase:
    """What a stop rule decides on: the progress, the question as parsed, the reasoner's assessment of
    the evidence (``assessment.scores``: one per choice) and the evidence snapshot itself."""

    progress: Progress
    question: QuestionView
    assessment: Assessment
    evidence: EvidenceSnapshot


class StopRule(Protocol):
    """When to check and when to stop (made once per episode; deterministic)."""

    def due(self, progress: Progress) -> bool:
        """Whether to check now (a check costs an evidence request and a reasoner call); a check is
        always made when the budget is spent or nothing is left to explore."""
        ...

    def decide(self, case: StopCase) -> str:
        """Why to stop exploring now, in a few words for the log; "" to go on. When the budget is spent or
        nothing is left to explore the question stops anyway, with the module's reason."""
        ...


@dataclass(frozen=True, slots=True)
class StoppingConfig:
    """Stop exploring at or above ``tau_stop``; checked every ``every`` steps (and always at the budget);
    an ungrounded question stops after ``ungrounded_steps``."""

    tau_stop: float = 0.8
    every: int = 1
    ungrounded_steps: int = 1


class ConfidenceStop:
    """The built-in rule: confident enough, nothing left to explore, ungrounded, or budget spent."""

    Params: ClassVar[type] = StoppingConfig

    def __init__(self, params: StoppingConfig = StoppingConfig()) -> None:
        self.config = params

    def due(self, progress: Progress) -> bool:
        return progress.used_steps % max(1, self.config.every) == 0 or self._ungrounded(progress)

    def decide(self, case: StopCase) -> str:
        return _reason(case.progress, case.assessment.confidence, self.config.tau_stop, case.progress.budget_spent,
                       self._ungrounded(case.progress))

    def _ungrounded(self, progress: Progress) -> bool:
        return not progress.grounded and progress.used_steps >= self.config.ungrounded_steps


class StoppingModule(TracksWaiting, Module):
    name = "stopping"
    subscribes = (QuestionParsed, StopRequested, EvidenceProvided, PoolUpdated, Selected, Preempted, Released,
                  Answered)

    def __init__(self, reasoner: Reasoner, rule: StopRule | None = None, *, recheck_waiting: bool = False) -> None:
        """``rule``: None for ``ConfidenceStop`` with its defaults. ``recheck_waiting``: the Finishing Module
        re-checks the waiting questions after each step (it is enabled), so a stop check on its model may
        carry that re-check."""
        super().__init__()
        self.reasoner = reasoner
        self.rule: StopRule = rule if rule is not None else ConfidenceStop()
        self.recheck_waiting = recheck_waiting
        self._questions: dict[str, QuestionParsed] = {}
        self._pending: dict[str, StopRequested] = {}
        self._wait = Waiting()  # read only when the model also serves the Finishing Module

    def state(self) -> tuple:
        return (tuple(self._questions), tuple(self._pending), self._wait.pool, tuple(sorted(self._wait.held.items())))

    def on_question_parsed(self, msg: QuestionParsed) -> Outbox:
        self._questions[msg.qid] = msg
        return []

    def _progress(self, msg: StopRequested) -> Progress:
        q = self._questions.get(msg.qid)
        return Progress(msg.qid, msg.used_steps, msg.max_steps, msg.exhausted, msg.reason,
                        q is None or q.grounded)

    def _due(self, msg: StopRequested) -> bool:
        due = self.rule.due(self._progress(msg))
        if not isinstance(due, bool):
            raise ImplementationError(f"{self.rule!r}: due() must return a bool, got {due!r:.80}")
        return due

    def on_stop_requested(self, msg: StopRequested) -> Outbox:
        if not (msg.exhausted or msg.used_steps >= msg.max_steps or self._due(msg)):
            return []
        purpose = f"stop:{msg.qid}:{msg.used_steps}"
        self._pending[purpose] = msg
        waiting = ()
        if self.recheck_waiting and self.reasoner.recheck_tag:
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
            a, pre = self.reasoner.assess_with_recheck(AssessRequest(q, snap), waiting)
            if pre is not None:
                carried = [Prechecked(t=msg.t, assessed_by=self.reasoner.recheck_tag, items=tuple(
                    PrecheckItem(qid=r.question.qid, snapshot=snapshot_digest(r.evidence), letter=p.letter,
                                 confidence=p.confidence, reason=p.reason) for r, p in zip(waiting, pre, strict=True)))]
        else:
            a = self.reasoner.assess([AssessRequest(q, snap)])[0]
        conf = a.confidence
        progress = self._progress(req)
        reason = self.rule.decide(StopCase(progress, q, a, snap))
        if not isinstance(reason, str):
            raise ImplementationError(f"{self.rule!r}: decide() must return a str ('' to go on), got {reason!r:.80}")
        reason = reason or _forced(progress)
        stop = bool(reason)
        out: Outbox = [StopChecked(t=msg.t, qid=req.qid, confidence=round(conf, 6), stop=stop, reason=reason)]
        if stop:
            out.append(AnswerRequested(t=msg.t, qid=req.qid, confidence=conf, used_steps=req.used_steps,
                                       budget_spent=progress.budget_spent,
                                       **carried_assessment(self.reasoner, a, snap)))
        return out + carried


def _forced(p: Progress) -> str:
    """Why a question stops whatever its rule says: nothing left to explore, or its budget spent."""
    if p.exhausted:
        return f"nothing left to explore: {p.exhausted_reason}" if p.exhausted_reason else "nothing left to explore"
    if p.budget_spent:
        return f"step budget spent ({p.max_steps})"
    return ""


def _reason(p: Progress, conf: float, tau: float, spent: bool, ungrounded: bool) -> str:
    """Why exploring stops now ("" when it goes on), first cause first."""
    if conf >= tau:
        return f"confident ({conf:.2f} >= {tau:g})"
    if p.exhausted:
        return _forced(p)
    if ungrounded:
        return "ungrounded: the question names nothing the agent can look for"
    if spent:
        return f"step budget spent ({p.max_steps})"
    return ""
