"""The Finishing Module: answer from Group Memory when it already holds the evidence (zero steps).

It checks a question when it arrives, when the Planner selects it, and, on its own, every waiting
question whenever memory changes (one batched reasoner call). Its ``SettleRule`` (the seam a method
fills) says whether an assessment settles a question; the built-in ``ThresholdSettle`` answers at
``tau_direct`` confidence or above. Without a rule (``NoFinishing``: the sequential baselines) every
question goes to the pool and nothing is re-checked. When the Stopping Module's
model already assessed the waiting questions for it in the same step (``Prechecked``), the re-check of
those very snapshots takes those assessments instead of asking again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Protocol

from coneqsa.errors import ImplementationError
from coneqsa.modules.answering import carried_assessment, snapshot_digest
from coneqsa.modules.base import Module, Outbox
from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.protocol.messages import (
    Answered,
    AnswerRequested,
    DirectlyAnswered,
    EvidenceProvided,
    EvidenceRequested,
    MemoryChanged,
    NotSettled,
    PoolUpdated,
    Prechecked,
    PrecheckItem,
    Preempted,
    QuestionDeferred,
    QuestionParsed,
    Released,
    Selected,
    SettleRequested,
    StepTaken,
)
from coneqsa.reasoning.port import Assessment, AssessRequest, Reasoner

__all__ = ["FinishingConfig", "FinishingModule", "NoFinishing", "SettleRule", "ThresholdSettle", "TracksWaiting",
           "Waiting"]


@dataclass(slots=True)
class Waiting:
    """The questions waiting in the pool other than those being explored, folded from the Question Pool's
    and the Planner's messages (the Finishing and the Stopping Modules keep one each). ``held``: the
    question each robot explores for (one entry for a single agent: robot 0)."""

    pool: tuple[str, ...] = ()
    held: dict[int, str] = field(default_factory=dict)

    def questions(self) -> tuple[str, ...]:
        busy = set(self.held.values())
        return tuple(q for q in self.pool if q not in busy)

    def holders(self, qid: str) -> tuple[int, ...]:
        return tuple(r for r, q in self.held.items() if q == qid)

    def answered(self, qid: str) -> None:
        for r in self.holders(qid):
            del self.held[r]


class TracksWaiting:
    """The handlers that fold a module's ``Waiting`` from the Question Pool's and the Planner's messages
    (mixed into the Finishing and the Stopping Modules, which subscribe to those kinds)."""

    _wait: Waiting

    def on_pool_updated(self, msg: PoolUpdated) -> Outbox:
        self._wait.pool = tuple(e.qid for e in msg.entries)
        return []

    def on_selected(self, msg: Selected) -> Outbox:
        self._wait.held[msg.robot] = msg.qid
        return []

    def on_preempted(self, msg: Preempted) -> Outbox:
        self._wait.held.pop(msg.robot, None)
        return []

    def on_released(self, msg: Released) -> Outbox:
        if self._wait.held.get(msg.robot) == msg.qid:
            del self._wait.held[msg.robot]
        return []

    def on_answered(self, msg: Answered) -> Outbox:
        self._wait.answered(msg.qid)
        return []


class SettleRule(Protocol):
    """Whether memory already answers a question (made once per episode; deterministic)."""

    def settles(self, question: QuestionView, assessment: Assessment, used_steps: int) -> bool:
        """True to answer now from the evidence assessed (``used_steps`` 0: a direct answer, no step)."""
        ...


@dataclass(frozen=True, slots=True)
class FinishingConfig:
    """``tau_direct``: memory answers a question at or above this confidence."""

    tau_direct: float = 0.8


class ThresholdSettle:
    """The built-in rule: settled at ``tau_direct`` confidence or above."""

    Params: ClassVar[type] = FinishingConfig

    def __init__(self, params: FinishingConfig = FinishingConfig()) -> None:
        self.tau_direct = params.tau_direct

    def settles(self, question: QuestionView, assessment: Assessment, used_steps: int) -> bool:
        return assessment.confidence >= self.tau_direct


class NoFinishing:
    """No Finishing Module (the sequential baselines, ``finishing.use = "off"``): every question is explored
    for, never re-checked; the module never asks it anything."""

    Params: ClassVar[type | None] = None

    def __init__(self, params: object = None) -> None:
        pass

    def settles(self, question: QuestionView, assessment: Assessment, used_steps: int) -> bool:
        return False


class FinishingModule(TracksWaiting, Module):
    name = "finishing"
    subscribes = (QuestionParsed, SettleRequested, MemoryChanged, PoolUpdated, Selected, Preempted, Released,
                  Answered, StepTaken, EvidenceProvided, Prechecked)

    def __init__(self, reasoner: Reasoner, rule: SettleRule | None = None, *, enabled: bool = True,
                 team: bool = False) -> None:
        """``rule``: None for ``ThresholdSettle`` with its default; ``enabled`` False switches the module off
        (the method's ``finishing`` is ``off``: every question is explored for, none re-checked). ``team``:
        several robots share the memory, so the re-check after a step also covers the questions of the
        robots standing at that moment (another robot's view may settle them at once)."""
        super().__init__()
        self.reasoner = reasoner
        self.rule: SettleRule = rule if rule is not None else ThresholdSettle()
        self.enabled = enabled
        self.team = team
        self._questions: dict[str, QuestionParsed] = {}
        self._wait = Waiting()
        self._used: dict[str, int] = {}
        self._carried: dict[str, PrecheckItem] = {}
        self._stepped: dict[int, float] = {}  # each robot's latest step end (a team's)

    def state(self) -> tuple:
        return (tuple(self._questions), self._wait.pool, tuple(sorted(self._wait.held.items())),
                tuple(sorted(self._used.items())), tuple(self._carried.values()), tuple(sorted(self._stepped.items())))

    # ----------------------------------------------------------------------------- what it tracks
    def on_prechecked(self, msg: Prechecked) -> Outbox:
        tag = self.reasoner.reuse_tag
        if tag and msg.assessed_by == tag:  # only the newest step's, and only from this module's model
            self._carried = {i.qid: i for i in msg.items}
        return []

    def on_step_taken(self, msg: StepTaken) -> Outbox:
        self._used[msg.qid] = self._used.get(msg.qid, 0) + 1
        self._stepped[msg.robot] = msg.t
        return []

    # ------------------------------------------------------------------------------------ checks
    def on_question_parsed(self, msg: QuestionParsed) -> Outbox:
        self._questions[msg.qid] = msg
        if not self.enabled:
            return [QuestionDeferred(t=msg.t, qid=msg.qid)]
        return [self._request(msg.t, f"arrival:{msg.qid}", (msg.qid,))]

    def on_settle_requested(self, msg: SettleRequested) -> Outbox:
        if not self.enabled:
            return [NotSettled(t=msg.t, qid=msg.qid)]
        return [self._request(msg.t, f"settle:{msg.qid}", (msg.qid,))]

    def on_memory_changed(self, msg: MemoryChanged) -> Outbox:
        waiting = self._wait.questions()
        if self.team:
            waiting += self._standing(msg.t)
        if not self.enabled or not waiting:
            return []
        return [self._request(msg.t, f"recheck:{msg.version}", waiting)]

    def _standing(self, t: float) -> tuple[str, ...]:
        """The questions being explored whose every robot ended a step at ``t`` (they stand until the
        Planner's choice of the moment): a team's, in pool order."""
        held = set(self._wait.held.values())
        return tuple(q for q in self._wait.pool if q in held
                     and all(self._stepped.get(r) == t for r in self._wait.holders(q)))

    def on_evidence_provided(self, msg: EvidenceProvided) -> Outbox:
        why, _, _ = msg.purpose.partition(":")
        found = self._answerable(msg.snapshots)
        out: Outbox = []
        for snap in msg.snapshots:
            qid = snap.qid
            a = found.get(qid)
            if a is None:
                if why == "arrival":
                    out.append(QuestionDeferred(t=msg.t, qid=qid))
                elif why == "settle":
                    out.append(NotSettled(t=msg.t, qid=qid))
                continue
            used = self._used.get(qid, 0)
            if used == 0:
                out.append(DirectlyAnswered(t=msg.t, qid=qid, confidence=a.confidence))
            out.append(AnswerRequested(t=msg.t, qid=qid, confidence=a.confidence, used_steps=used,
                                       **carried_assessment(self.reasoner, a, snap)))
        return out

    def _request(self, t: float, purpose: str, qids: tuple[str, ...]) -> EvidenceRequested:
        return self.ask_evidence(t, purpose, *(self._questions[q] for q in qids))

    def _answerable(self, snapshots: tuple[EvidenceSnapshot, ...]) -> dict[str, Assessment]:
        """The questions memory answers at ``tau_direct`` or above, with their assessment (one batched call)."""
        reqs = [AssessRequest(self.question_view(self._questions[s.qid]), s) for s in snapshots]
        if self._carried:  # the Stopping Module's model assessed some of these very snapshots for us
            for r in reqs:
                c = self._carried.get(r.question.qid)
                if c is not None and c.snapshot == snapshot_digest(r.evidence):
                    self.reasoner.carry(r, Assessment(c.letter, c.confidence, c.reason))
        return {r.question.qid: a for r, a in zip(reqs, self.reasoner.assess(reqs), strict=True)
                if self._settles(r, a)}

    def _settles(self, r: AssessRequest, a: Assessment) -> bool:
        got = self.rule.settles(r.question, a, self._used.get(r.question.qid, 0))
        if not isinstance(got, bool):
            raise ImplementationError(f"{self.rule!r}: settles() must return a bool, got {got!r:.80}")
        return got
