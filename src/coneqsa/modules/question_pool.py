"""The Question Pool: the active questions, their dependency DAG, status and priority (paper Fig. 3).

Edges of the DAG run ``j -> i`` when question i needs what question j finds. A question is *ready*
when it has no open prerequisite and *pending* otherwise; answering (``remove``) a question resolves
it, so its dependants become ready once all their prerequisites are resolved. Priorities are
recomputed for every question whenever one arrives, leaves or changes status.

The scores come from the pool's ``Scheduler`` (``scheduling.py``: the paper's priority by default).
Selection (``top``): the highest score first, or, for a scheduler whose order is "arrival" (FIFO: the
sequential baselines and ``wo-priority``), the earliest arrival first. Ties break by arrival time, then
qid, so the order never depends on insertion order or hashing. Readiness gates selection whenever the
scheduler's ``gate`` is on (the priority score: ``w_d > 0``), in both orders: a pending question is
never chosen while the question that finds its object is open. With the gate off (the
``wo-dependency`` ablation) the dependency check is off: statuses are still kept and reported, but any
question may be chosen. (With a hard gate and ``w_d > 0`` every candidate is ready, so ``w_d`` cannot
reorder candidates; what it switches is the gate.)

Pure: no clock, no I/O; the caller says when things happen. ``QuestionPoolModule`` is the module
around it: it takes deferred questions, resolves answered ones and publishes the ranking.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import replace
from types import MappingProxyType
from typing import Literal

import networkx as nx

from coneqsa.errors import DependencyCycleError, ImplementationError, Problem, UnknownNameError, ValidationError
from coneqsa.modules.base import Module, Outbox
from coneqsa.modules.priority import expected_steps
from coneqsa.modules.scheduling import PooledQuestion, PoolView, PriorityScheduler, Scheduler
from coneqsa.protocol.evidence import MapSummary
from coneqsa.protocol.messages import (
    Answered,
    Enqueued,
    EpisodeStart,
    MapPublished,
    Observed,
    PoolEntry,
    PoolUpdated,
    QuestionDeferred,
    QuestionParsed,
)

__all__ = ["PooledQuestion", "QuestionPool", "QuestionPoolModule"]

Status = Literal["ready", "pending"]


def _content(q: PooledQuestion) -> tuple:
    return (q.qid, q.text, q.arrival_t, q.urgency, q.scope, q.targets, q.kind)


def _invalid(where: str, field: str, reason: str) -> ValidationError:
    return ValidationError(f"invalid {field}", [Problem(where, field, reason)])


class QuestionPool:
    """Active questions, their dependency DAG (networkx) and priorities; see the module docstring."""

    def __init__(self, scheduler: Scheduler | None = None) -> None:
        """``scheduler`` scores the questions (None: the paper's priority with the tuned weights)."""
        self._scheduler: Scheduler = scheduler if scheduler is not None else PriorityScheduler()
        self._fifo = self._scheduler.order == "arrival"
        self._questions: dict[str, PooledQuestion] = {}
        self._graph: nx.DiGraph = nx.DiGraph()
        # Each question's descendants in the graph, kept until the graph changes (every change below
        # sets it back to None).
        self._descendants: dict[str, frozenset[str]] | None = None
        self._resolved: set[str] = set()
        self._costs: dict[str, float] = {}
        self._position: tuple[float, float] | None = None
        self._summary = MapSummary()
        self._max_steps = 1

    # --- reading -----------------------------------------------------------------------------------

    @property
    def scheduler(self) -> Scheduler:
        return self._scheduler

    @property
    def fifo(self) -> bool:
        """Whether questions are ranked by arrival (the scheduler's order), not by score."""
        return self._fifo

    @property
    def gate(self) -> bool:
        """Whether a pending question is never selected (the scheduler's ``gate``)."""
        return self._scheduler.gate

    def __len__(self) -> int:
        return len(self._questions)

    def __contains__(self, qid: object) -> bool:
        return qid in self._questions

    def get(self, qid: str) -> PooledQuestion:
        return self._questions[self._known(qid)]

    def status(self, qid: str) -> Status:
        return self.get(qid).status

    def priorities(self) -> dict[str, float]:
        """Priority of every active question, in ``ranked`` order."""
        return {q.qid: q.priority for q in self.ranked()}

    def prerequisites(self, qid: str) -> tuple[str, ...]:
        """The open questions ``qid`` waits for (sorted)."""
        return tuple(sorted(self._graph.predecessors(self._known(qid))))

    def dependants(self, qid: str) -> tuple[str, ...]:
        """The open questions that wait for ``qid`` (sorted)."""
        return tuple(sorted(self._graph.successors(self._known(qid))))

    def is_resolved(self, qid: str) -> bool:
        """Whether ``qid`` was in the pool and has been answered."""
        return qid in self._resolved

    def ranked(self) -> list[PooledQuestion]:
        """Every active question, best first: priority (arrival in FIFO mode), then arrival, then qid."""
        if self._fifo:
            return sorted(self._questions.values(), key=lambda q: (q.arrival_t, q.qid))
        return sorted(self._questions.values(), key=lambda q: (-q.priority, q.arrival_t, q.qid))

    def top(self) -> PooledQuestion | None:
        """The question to explore for next (see the module docstring), or None when the pool is empty."""
        gate = self._scheduler.gate
        for q in self.ranked():
            if not gate or q.status == "ready":
                return q
        return None

    def should_preempt(self, current_qid: str, margin: float) -> str | None:
        """The question to switch to, or None to keep exploring for ``current_qid``.

        Switch only when the best selectable question beats the current one's priority by more than
        ``margin`` (>= 0), so that near ties do not make the Planner thrash. FIFO mode never preempts.
        """
        self._known(current_qid)
        if not (isinstance(margin, int | float) and math.isfinite(margin) and margin >= 0):
            raise _invalid("should_preempt", "margin", f"must be a finite number >= 0, got {margin!r}")
        if self._fifo:
            return None
        best = self.top()
        if best is None or best.qid == current_qid:
            return None
        if best.priority - self._questions[current_qid].priority > margin:
            return best.qid
        return None

    # --- changing ----------------------------------------------------------------------------------

    def add(self, q: PooledQuestion, depends_on: Iterable[str] = ()) -> PooledQuestion:
        """Add ``q`` waiting for ``depends_on``; returns it with its status and priority.

        A prerequisite already answered is satisfied at once; an unknown one, a qid already answered or
        active with other content, or a dependency on itself is refused and the pool is left unchanged.
        Adding an active question again with the same content and prerequisites changes nothing.
        """
        deps = sorted(set(depends_on))
        if q.qid in self._questions:
            held = self._questions[q.qid]
            if _content(held) == _content(q) and tuple(deps) == self.prerequisites(q.qid):
                return held  # a redelivered question: nothing changes
            raise _invalid("QuestionPool.add", "qid", f"{q.qid!r} is active with other content")
        if q.qid in self._resolved:
            raise _invalid("QuestionPool.add", "qid", f"{q.qid!r} is already answered")
        if q.qid in deps:
            raise DependencyCycleError(f"question {q.qid!r} cannot depend on itself")
        for dep in deps:
            if dep not in self._questions and dep not in self._resolved:
                raise UnknownNameError("prerequisite question", dep, set(self._questions) | self._resolved)
        self._questions[q.qid] = q
        self._graph.add_node(q.qid)
        self._graph.add_edges_from((dep, q.qid) for dep in deps if dep in self._questions)
        self._descendants = None
        self.recompute()
        return self._questions[q.qid]

    def add_dependency(self, prerequisite: str, dependant: str) -> None:
        """Record that ``dependant`` needs what ``prerequisite`` finds (edge prerequisite -> dependant).

        An answered prerequisite is satisfied at once (no edge). An edge that would close a cycle raises
        DependencyCycleError naming the cycle, and the pool is left unchanged.
        """
        self._known(dependant)
        if prerequisite in self._resolved:
            return
        self._known(prerequisite)
        if prerequisite == dependant or nx.has_path(self._graph, dependant, prerequisite):
            path = [dependant]
            if prerequisite != dependant:
                path = nx.shortest_path(self._graph, dependant, prerequisite)
            cycle = " -> ".join([*path, dependant])
            raise DependencyCycleError(
                f"dependency {prerequisite!r} -> {dependant!r} would close the cycle {cycle}; not added"
            )
        self._graph.add_edge(prerequisite, dependant)
        self._descendants = None
        self.recompute()

    def remove(self, qid: str) -> PooledQuestion:
        """Resolve ``qid`` (it was answered): drop it, release its dependants, recompute; returns it."""
        q = self._questions.pop(self._known(qid))
        self._graph.remove_node(qid)
        self._descendants = None
        self._resolved.add(qid)
        self.recompute()
        return q

    def set_costs(self, costs: dict[str, float]) -> None:
        """The expected cost (step budgets, >= 0) of active questions, used from the next ``recompute``;
        a question without one costs 0. Only read by a scheduler that ``uses_costs``."""
        for qid, c in costs.items():
            if not (isinstance(c, int | float) and math.isfinite(c) and c >= 0):
                raise _invalid("QuestionPool.set_costs", "cost", f"{qid!r}: must be a finite number >= 0, got {c!r}")
        self._costs = dict(costs)

    def set_context(self, *, position: tuple[float, float] | None = None, summary: MapSummary | None = None,
                    max_steps: int | None = None) -> None:
        """What the scheduler sees of the agent from the next ``recompute``: where it is, its latest map
        summary and the step budget."""
        if position is not None:
            self._position = position
        if summary is not None:
            self._summary = summary
        if max_steps is not None:
            self._max_steps = max_steps

    def view(self) -> PoolView:
        """The pool as its scheduler reads it (statuses fresh from the DAG; see ``PoolView``)."""
        if self._descendants is None:
            self._descendants = {qid: frozenset(nx.descendants(self._graph, qid)) for qid in self._graph}
        questions = tuple(replace(q, status="pending" if self._graph.in_degree(q.qid) > 0 else "ready")
                          for q in self._questions.values())
        return PoolView(questions=questions,
                        prerequisites=MappingProxyType({q.qid: tuple(sorted(self._graph.predecessors(q.qid)))
                                                        for q in questions}),
                        waiting_for=MappingProxyType(self._descendants), costs=MappingProxyType(self._costs),
                        position=self._position, summary=self._summary, max_steps=self._max_steps)

    def recompute(self) -> None:
        """Recompute every status (from the DAG) and every score (the scheduler's; a score may depend on
        the other questions). Scores outside the ``Scheduler`` Protocol (a question missing or unknown, a
        number that is not finite) are an ``ImplementationError`` naming the scheduler."""
        view = self.view()
        scores = self._scheduler.scores(view)
        if not isinstance(scores, Mapping) or set(scores) != {q.qid for q in view.questions}:
            got = sorted(scores) if isinstance(scores, Mapping) else type(scores).__name__
            raise ImplementationError(f"{self._scheduler!r}: scores() must give a score for each question of the "
                                      f"pool, {sorted(q.qid for q in view.questions)}, got {got}")
        for q in view.questions:
            p = scores[q.qid]
            if isinstance(p, bool) or not (isinstance(p, int | float) and math.isfinite(p)):
                raise ImplementationError(f"{self._scheduler!r}: the score of {q.qid!r} must be a finite number, "
                                          f"got {p!r}")
            self._questions[q.qid] = replace(q, priority=float(p))

    def _known(self, qid: str) -> str:
        if qid not in self._questions:
            known = set(self._questions)
            if qid in self._resolved:
                raise UnknownNameError("active question (it was answered)", qid, known)
            raise UnknownNameError("active question", qid, known)
        return qid


class QuestionPoolModule(Module):
    """The Question Pool as a module: deferred questions in, the ranking out after every change.

    Its scheduler (``scheduling.py``) scores the questions. For a scheduler that ``uses_costs`` it also
    hears the agent's pose and the Planner's map summary (agent knowledge, never the scene), estimates
    each question's cost and re-ranks after every step. With a team, a question's cost is that of the
    robot nearest to it (the Planner's allocation then weighs each robot's own).
    """

    name = "pool"
    subscribes = (EpisodeStart, QuestionParsed, QuestionDeferred, Answered, Observed, MapPublished)

    def __init__(self, scheduler: Scheduler | None = None) -> None:
        super().__init__()
        self.pool = QuestionPool(scheduler)
        self._questions: dict[str, QuestionParsed] = {}
        self._max_steps = 1
        self._xy: dict[int, tuple[float, float]] = {}  # each robot's latest position
        self._summary = MapSummary()

    def state(self) -> tuple:
        return (tuple(self._questions), tuple(sorted(self.pool.priorities().items())),
                tuple((q, self.pool.prerequisites(q)) for q in sorted(self.pool.priorities())),
                self._max_steps, tuple(sorted(self._xy.items())), self._summary)

    @property
    def _costed(self) -> bool:
        return self.pool.scheduler.uses_costs and not self.pool.fifo

    def on_episode_start(self, msg: EpisodeStart) -> Outbox:
        self._max_steps = msg.max_steps
        self.pool.set_context(max_steps=msg.max_steps)
        return []

    def on_map_published(self, msg: MapPublished) -> Outbox:
        if msg.summary == self._summary:
            return []
        self._summary = msg.summary
        self.pool.set_context(summary=msg.summary)
        if not self._costed or not len(self.pool):
            return []
        before = self.pool.priorities()
        self._refresh_costs()
        self.pool.recompute()
        return [self._ranking(msg.t)] if self.pool.priorities() != before else []

    def _refresh_costs(self, extra: str | None = None) -> None:
        """Each pooled question's (and ``extra``'s) expected exploration, in step budgets, from the latest
        map and pose; nothing before the first observation (every cost 0)."""
        if not self._costed or not self._xy:
            return
        costs = {}
        for qid in (*self.pool.priorities(), *((extra,) if extra else ())):
            q = self._questions[qid]
            steps = min(expected_steps(q.room_type or q.room, xy, self._summary) for xy in self._xy.values())
            costs[qid] = steps / self._max_steps
        self.pool.set_costs(costs)

    def on_question_parsed(self, msg: QuestionParsed) -> Outbox:
        self._questions[msg.qid] = msg
        return []

    def on_observed(self, msg: Observed) -> Outbox:
        xy = self._xy[msg.robot] = (float(msg.pose[0]), float(msg.pose[1]))
        if msg.robot == 0:
            self.pool.set_context(position=xy)
        return []

    def on_question_deferred(self, msg: QuestionDeferred) -> Outbox:
        if msg.qid in self.pool or self.pool.is_resolved(msg.qid):
            return []
        q = self._questions[msg.qid]
        pooled = PooledQuestion(q.qid, q.text, float(q.t), float(q.urgency), q.scope, frozenset(q.targets), q.kind)
        deps = tuple(d for d in q.depends_on if d in self.pool) if self.pool.gate else ()
        self._refresh_costs(extra=q.qid)
        added = self.pool.add(pooled, deps)
        return [Enqueued(t=msg.t, qid=q.qid, priority=round(added.priority, 6), status=added.status,
                         depends_on=self.pool.prerequisites(q.qid)), self._ranking(msg.t)]

    def on_answered(self, msg: Answered) -> Outbox:
        if msg.qid not in self.pool:
            return []
        self.pool.remove(msg.qid)
        return [self._ranking(msg.t)]

    def _ranking(self, t: float) -> PoolUpdated:
        entries = tuple(PoolEntry(qid=q.qid, priority=q.priority, status=q.status, arrival_t=q.arrival_t)
                        for q in self.pool.ranked())
        return PoolUpdated(t=t, entries=entries, gate=self.pool.gate, fifo=self.pool.fifo)
