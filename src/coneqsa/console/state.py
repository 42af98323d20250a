"""What the console shows, folded from a live agent's events: one card per question, the robot, its path and
the frontier, the step counter and the clock.

``Board.apply`` takes one ``LiveEvent`` (from the events stream, or from the agent in this process) and
returns the part of the picture it changed, so a page that holds the picture before it is brought up to
date by the change alone. The status of a question is the one the events say: waiting (asked, parsed or
queued), selected (being explored for), preempted (set aside for a more urgent one), answered directly
(from memory, no step of its own), answered after exploring, or refused. The urgency shown is the Parser's
estimate and the priority the Question Pool's score: what the agent itself holds, never an annotation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

from coneqsa.bench.figures.style import QUESTION_COLORS
from coneqsa.dataset.schema import DUMMY_CHOICE
from coneqsa.protocol.messages import (
    Answered,
    DirectlyAnswered,
    Enqueued,
    Preempted,
    QuestionAsked,
    QuestionParsed,
    Selected,
    StepTaken,
)
from coneqsa.runtime.live_events import LiveEvent

__all__ = ["STATUSES", "Board", "Card", "Robot", "Status"]

Status = Literal["waiting", "selected", "preempted", "answered directly", "answered after exploring", "refused"]
STATUSES: tuple[Status, ...] = ("waiting", "selected", "preempted", "answered directly", "answered after exploring",
                                "refused")


@dataclass(frozen=True, slots=True)
class Card:
    """One question as the console shows it (a new card replaces the old one on every change)."""

    qid: str
    color: str = "#555555"  # its colour on the plan and in the list: by arrival, as in the episode figures
    text: str = ""
    choices: tuple[str, ...] = ()
    user: str | None = None
    asked_t: float | None = None
    status: Status = "waiting"
    urgency: float | None = None  # the Parser's estimate
    priority: float | None = None  # the Question Pool's score, last known
    waits_for: tuple[str, ...] = ()  # prerequisites it waits on (the dependency DAG)
    notes: tuple[str, ...] = ()
    steps: int = 0
    preempted_by: str | None = None
    answer: str | None = None  # the letter
    answer_text: str | None = None
    confidence: float | None = None
    budget_spent: bool = False
    evidence: tuple[str, ...] = ()
    answered_t: float | None = None
    refused: str | None = None
    recovered: bool = False

    def view(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, slots=True)
class Robot:
    """Where the robot is, where it heads and what frontier its map holds, after the last step."""

    x: float
    y: float
    yaw: float
    target: tuple[float, float] | None = None
    frontiers: tuple[tuple[float, float], ...] = ()


@dataclass
class Board:
    """The whole picture, changed event by event (``apply``); ``view()`` is all of it as plain data."""

    robot: Robot
    t: float = 0.0
    step: int = 0
    path: list[tuple[float, float, str | None]] = field(default_factory=list)  # x, y, the question stepped for
    cards: dict[str, Card] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.path:
            self.path.append((self.robot.x, self.robot.y, None))

    def view(self) -> dict[str, Any]:
        return {"t": self.t, "step": self.step, "robot": asdict(self.robot), "path": [list(p) for p in self.path],
                "questions": [c.view() for c in self.cards.values()]}

    def apply(self, ev: LiveEvent) -> dict[str, Any]:
        """Fold ``ev`` in; the change as plain data: ``t``, ``step``, the cards it changed (``questions``), and
        after a step the robot and the path's new point (``path_add``)."""
        change: dict[str, Any] = {}
        changed: list[Card] = []
        if ev.rejected is not None:
            old = self._card(ev.qid)
            changed.append(replace(old, status="refused", refused=ev.rejected))
        elif ev.msg is not None:
            self.t = max(self.t, ev.msg.t)
            changed = self._fold(ev)
            if isinstance(ev.msg, StepTaken):
                m = ev.msg
                self.step = m.step
                self.robot = Robot(m.pose[0], m.pose[1], m.pose[2], m.target, m.frontiers)
                self.path.append((m.pose[0], m.pose[1], m.qid))
                change["robot"] = asdict(self.robot)
                change["path_add"] = [m.pose[0], m.pose[1], m.qid]
        for card in changed:
            self.cards[card.qid] = card
        change.update(t=self.t, step=self.step, questions=[c.view() for c in changed])
        return change

    def _card(self, qid: str) -> Card:
        return self.cards.get(qid) or Card(qid, QUESTION_COLORS[len(self.cards) % len(QUESTION_COLORS)])

    def _fold(self, ev: LiveEvent) -> list[Card]:
        """The cards ``ev``'s message changes."""
        match ev.msg:
            case QuestionAsked() as m:
                real = tuple(c for c in m.choices if c != DUMMY_CHOICE)
                return [replace(self._card(m.qid), text=m.text, choices=real, user=m.user, asked_t=m.t,
                                recovered=ev.recovered)]
            case QuestionParsed() as m:
                return [replace(self._card(m.qid), urgency=m.urgency, notes=ev.notes)]
            case Enqueued() as m:
                return [replace(self._card(m.qid), priority=m.priority,
                                waits_for=m.depends_on if m.status == "pending" else ())]
            case Selected() as m:
                out = [replace(self._card(q), priority=p) for q, p in m.priorities.items()
                       if q != m.qid and q in self.cards and self.cards[q].priority != p]
                out.append(replace(self._card(m.qid), status="selected", preempted_by=None, waits_for=(),
                                   priority=m.priorities.get(m.qid, self._card(m.qid).priority)))
                return out
            case Preempted() as m:
                return [replace(self._card(m.qid), status="preempted", preempted_by=m.by)]
            case StepTaken() as m:
                return [replace(self._card(m.qid), steps=self._card(m.qid).steps + 1)]
            case DirectlyAnswered():
                return []  # its ``answered`` follows at once and says it all
            case Answered() as m:
                card = self._card(m.qid)
                i = "ABCD".index(m.answer)
                return [replace(card, status="answered directly" if m.direct else "answered after exploring",
                                answer=m.answer, answer_text=card.choices[i] if i < len(card.choices) else None,
                                confidence=m.confidence, budget_spent=m.budget_spent, evidence=ev.evidence,
                                steps=ev.steps if ev.steps is not None else card.steps, answered_t=m.t)]
        return []
