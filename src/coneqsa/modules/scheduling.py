"""The Question Pool's scheduler: the seam that decides which question the agent explores for next.

The pool (``question_pool.py``) keeps the questions, their dependency DAG and their statuses; a
``Scheduler`` scores them from a ``PoolView``, the pool's state as the agent knows it (the Parser's
readings, never the annotation; the costs the pool estimates from the agent's own map). The pool then
ranks by score (or by arrival, ``order = "arrival"``) and the Planner explores the first selectable
question. A scheduler is one plain object per episode; its scores must be a pure function of the view,
so that a service rebuilt from its log scores as the one that died.

Built in: ``PriorityScheduler``, the paper's score (Section IV-B) with our cost term, and
``FifoScheduler``, arrival order (it still reports the priority score, which the log records). The
``oracle`` bound's scheduler lives in ``runtime/oracle.py``: it reads ground truth.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar, Literal, Protocol

from coneqsa.errors import Problem, ValidationError
from coneqsa.modules.priority import DEFAULT_WEIGHTS, PriorityWeights, priority, reward_term
from coneqsa.protocol.evidence import MapSummary

__all__ = ["FifoScheduler", "FifoWeights", "PoolView", "PooledQuestion", "PriorityScheduler", "Scheduler"]

Status = Literal["ready", "pending"]


@dataclass(frozen=True, slots=True)
class PooledQuestion:
    """One active question as the pool and its scheduler see it.

    ``urgency`` is the Parser's estimate (never the annotation). ``status`` ("pending" while a
    prerequisite is open) and ``priority`` (the score it was last given) are set by the pool, whatever
    the caller passes.
    """

    qid: str
    text: str
    arrival_t: float
    urgency: float
    scope: Literal["local", "global"]
    targets: frozenset[str]
    kind: str
    status: Status = "ready"
    priority: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        if not self.qid:
            problems.append(Problem("PooledQuestion", "qid", "must not be empty"))
        if not (isinstance(self.urgency, int | float) and 0.0 <= self.urgency <= 1.0):
            problems.append(Problem(self.qid, "urgency", f"must be in [0, 1], got {self.urgency!r}"))
        if self.scope not in ("local", "global"):
            problems.append(Problem(self.qid, "scope", f"must be 'local' or 'global', got {self.scope!r}"))
        if not (isinstance(self.arrival_t, int | float) and math.isfinite(self.arrival_t)):
            problems.append(Problem(self.qid, "arrival_t", f"must be finite, got {self.arrival_t!r}"))
        if problems:
            raise ValidationError("invalid pooled question", problems)


@dataclass(frozen=True, slots=True)
class PoolView:
    """What a scheduler may read: the active questions (in insertion order), each one's open
    prerequisites and every question that waits for it (directly or not), the expected exploration of
    each question in step budgets (``costs``: only for a scheduler with ``uses_costs``, and only once the
    agent has observed), the agent's position and the Planner's latest map summary."""

    questions: tuple[PooledQuestion, ...]
    prerequisites: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    waiting_for: Mapping[str, frozenset[str]] = field(default_factory=dict)
    costs: Mapping[str, float] = field(default_factory=dict)
    position: tuple[float, float] | None = None
    summary: MapSummary = field(default_factory=MapSummary)
    max_steps: int = 1


class Scheduler(Protocol):
    """Scores the pool's questions; the highest score is explored first (ties: arrival, then qid).

    ``gate``: a pending question is never selected while a prerequisite is open (and dependencies are
    recorded at all only with the gate on). ``uses_costs``: the pool estimates each question's cost and
    re-scores after every step. ``order``: "score", or "arrival" for first come, first served (the
    scores are still reported, and the Planner never preempts)."""

    gate: bool
    uses_costs: bool
    order: Literal["score", "arrival"]

    def scores(self, view: PoolView) -> Mapping[str, float]:
        """A score for every question of ``view`` (a finite number; higher goes first)."""
        ...


class PriorityScheduler:
    """``P = w_u * Urgency + w_s * Scope + w_r * Reward + w_d * Dependency - w_c * Cost``
    (``modules/priority.py``). With ``w_d > 0`` readiness gates selection and a prerequisite inherits the
    priority of the most urgent question waiting for it (no priority inversion)."""

    Params: ClassVar[type] = PriorityWeights
    order: Literal["score", "arrival"] = "score"

    def __init__(self, params: PriorityWeights = DEFAULT_WEIGHTS) -> None:
        self.weights = params
        self.gate = params.w_d > 0
        self.uses_costs = params.w_c > 0

    def scores(self, view: PoolView) -> dict[str, float]:
        w, qs = self.weights, view.questions
        out = {q.qid: priority(q.urgency, q.scope, reward_term(q.targets, (o.targets for o in qs if o.qid != q.qid)),
                               q.status, w, cost=view.costs.get(q.qid, 0.0)) for q in qs}
        if not self.gate:
            return out
        # Inheritance: a prerequisite is at least as urgent as anything waiting for it, scored as if ready.
        if_ready = {q.qid: out[q.qid] + (w.w_d if q.status == "pending" else 0.0) for q in qs}
        for q in qs:
            waiting = [if_ready[d] for d in view.waiting_for.get(q.qid, ())]
            if waiting and max(waiting) > out[q.qid]:
                out[q.qid] = max(waiting)
        return out


@dataclass(frozen=True, slots=True)
class FifoWeights:
    """The weights of the priority score a FIFO pool reports (it has no cost term); ``w_d > 0`` gates."""

    w_u: float = DEFAULT_WEIGHTS.w_u
    w_s: float = DEFAULT_WEIGHTS.w_s
    w_r: float = DEFAULT_WEIGHTS.w_r
    w_d: float = DEFAULT_WEIGHTS.w_d

    def __post_init__(self) -> None:
        PriorityWeights(self.w_u, self.w_s, self.w_r, self.w_d, 0.0)  # the same checks


class FifoScheduler(PriorityScheduler):
    """First come, first served (the sequential baselines, ``wo-priority``): ranked by arrival; the
    priority score is still computed and reported (the log records it), and ``w_d > 0`` still gates on
    readiness. It never estimates costs."""

    Params: ClassVar[type] = FifoWeights
    order: Literal["score", "arrival"] = "arrival"

    def __init__(self, params: FifoWeights | PriorityWeights = FifoWeights()) -> None:
        super().__init__(PriorityWeights(params.w_u, params.w_s, params.w_r, params.w_d, 0.0))
