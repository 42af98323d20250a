"""The Question Pool: the active questions, their dependency DAG, status and priority (paper Fig. 3).

Edges of the DAG run ``j -> i`` when question i needs what question j finds. A question is *ready*
when it has no open prerequisite and *pending* otherwise; answering (``remove``) a question resolves
it, so its dependants become ready once all their prerequisites are resolved. Priorities are
recomputed for every question whenever one arrives, leaves or changes status.

Selection (``top``): in priority mode the highest priority first; in FIFO mode (``fifo=True``, the
sequential baselines and ``wo-priority``) the earliest arrival first. Ties break by arrival time, then
qid, so the order never depends on insertion order or hashing. Readiness gates selection whenever the
dependency weight is on (``w_d > 0``), in both modes: a pending question is never chosen while the
question that finds its object is open. With ``w_d = 0`` (the ``wo-dependency`` ablation) the
dependency check is off: statuses are still kept and reported, but any question may be chosen.
(With a hard gate and ``w_d > 0`` every candidate is ready, so ``w_d`` cannot reorder candidates;
what it switches is the gate.)

Pure: no clock, no I/O; the caller says when things happen. ``QuestionPoolModule`` is the module
around it: it takes deferred questions, resolves answered ones and publishes the ranking.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Set
from dataclasses import dataclass, replace
from typing import Literal, Protocol

import networkx as nx

from coneqsa.errors import DependencyCycleError, Problem, UnknownNameError, ValidationError
from coneqsa.modules.base import Module, Outbox
from coneqsa.modules.priority import DEFAULT_WEIGHTS, PriorityWeights, expected_steps, priority, reward_term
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
from coneqsa.types import Pose

__all__ = ["ParsedLike", "PoolConfig", "PoolScorer", "PooledQuestion", "QuestionPool", "QuestionPoolModule"]

Status = Literal["ready", "pending"]


class ParsedLike(Protocol):
    """What the pool needs from a parsed question (``coneqsa.reasoning.parsing.ParsedQuestion`` fits)."""

    @property
    def urgency(self) -> float: ...
    @property
    def scope(self) -> str: ...
    @property
    def targets(self) -> Set[str]: ...
    @property
    def kind(self) -> str: ...


@dataclass(frozen=True, slots=True)
class PooledQuestion:
    """One active question as the pool sees it.

    ``urgency`` is the Parser's estimate (never the annotation). ``status`` and ``priority`` are set by
    the pool, whatever the caller passes.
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

    @classmethod
    def from_parsed(cls, qid: str, text: str, arrival_t: float, parsed: ParsedLike) -> PooledQuestion:
        return cls(qid, text, float(arrival_t), float(parsed.urgency), parsed.scope,  # type: ignore[arg-type]
                   frozenset(parsed.targets), parsed.kind)


def _content(q: PooledQuestion) -> tuple:
    return (q.qid, q.text, q.arrival_t, q.urgency, q.scope, q.targets, q.kind)


def _invalid(where: str, field: str, reason: str) -> ValidationError:
    return ValidationError(f"invalid {field}", [Problem(where, field, reason)])


class QuestionPool:
    """Active questions, their dependency DAG (networkx) and priorities; see the module docstring."""

    def __init__(self, weights: PriorityWeights = DEFAULT_WEIGHTS, *, fifo: bool = False,
                 score: Callable[[PooledQuestion, Status], float] | None = None) -> None:
        """``score`` replaces the four-term priority (the ``oracle`` bound's own rule); None keeps it."""
        self._weights = weights
        self._fifo = fifo
        self._score = score
        self._questions: dict[str, PooledQuestion] = {}
        self._graph: nx.DiGraph = nx.DiGraph()
        # Each question's descendants in the graph, kept until the graph changes (every change below
        # sets it back to None).
        self._descendants: dict[str, set[str]] | None = None
        self._resolved: set[str] = set()
        self._costs: dict[str, float] = {}

    # --- reading -----------------------------------------------------------------------------------

    @property
    def weights(self) -> PriorityWeights:
        return self._weights

    @property
    def fifo(self) -> bool:
        return self._fifo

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
        gate = self._weights.w_d > 0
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
        a question without one costs 0. Only matters with ``w_c > 0``."""
        for qid, c in costs.items():
            if not (isinstance(c, int | float) and math.isfinite(c) and c >= 0):
                raise _invalid("QuestionPool.set_costs", "cost", f"{qid!r}: must be a finite number >= 0, got {c!r}")
        self._costs = dict(costs)

    def recompute(self) -> None:
        """Recompute every status (from the DAG) and every priority (reward depends on the others)."""
        current = list(self._questions.values())
        for q in current:
            status: Status = "pending" if self._graph.in_degree(q.qid) > 0 else "ready"
            if self._score is not None:
                p = self._score(q, status)
            else:
                reward = reward_term(q.targets, (o.targets for o in current if o.qid != q.qid))
                p = priority(q.urgency, q.scope, reward, status, self._weights, cost=self._costs.get(q.qid, 0.0))
            self._questions[q.qid] = replace(q, status=status, priority=p)
        if self._weights.w_d > 0 and self._score is None:
            self._inherit()

    def _inherit(self) -> None:
        """Priority inheritance: a prerequisite is at least as urgent as any question waiting for it.

        With the readiness gate on, an urgent question that waits for a less urgent one would
        otherwise be stuck behind anything that outranks its prerequisite (a priority inversion);
        exploring for the prerequisite is exploring for the urgent question too.
        """
        base = {qid: q.priority for qid, q in self._questions.items()}
        if_ready = {qid: q.priority + (self._weights.w_d if q.status == "pending" else 0.0)
                    for qid, q in self._questions.items()}
        if self._descendants is None:
            self._descendants = {qid: nx.descendants(self._graph, qid) for qid in self._graph}
        for qid, q in self._questions.items():
            waiting = [if_ready[d] for d in self._descendants[qid]]
            if waiting and max(waiting) > base[qid]:
                self._questions[qid] = replace(q, priority=max(waiting))

    def _known(self, qid: str) -> str:
        if qid not in self._questions:
            known = set(self._questions)
            if qid in self._resolved:
                raise UnknownNameError("active question (it was answered)", qid, known)
            raise UnknownNameError("active question", qid, known)
        return qid


class PoolScorer(Protocol):
    """A scoring rule that replaces the priority score (the ``oracle`` bound's); told where the agent is."""

    def observe(self, pose: Pose) -> None: ...
    def score(self, q: PooledQuestion, status: Status) -> float: ...


@dataclass(frozen=True, slots=True)
class PoolConfig:
    """How the pool orders questions: the priority weights, or arrival order (``fifo``)."""

    weights: PriorityWeights = DEFAULT_WEIGHTS
    fifo: bool = False


class QuestionPoolModule(Module):
    """The Question Pool as a module: deferred questions in, the ranking out after every change.

    ``scorer`` and ``urgency`` are for the ``oracle`` bound only: its own rule and the annotated urgency.
    With a cost weight (``w_c > 0``) it also hears the agent's pose and the Planner's map summary (agent
    knowledge, never the scene) and re-ranks after every step.
    """

    name = "pool"
    subscribes = (EpisodeStart, QuestionParsed, QuestionDeferred, Answered, Observed, MapPublished)

    def __init__(self, config: PoolConfig = PoolConfig(), *, scorer: PoolScorer | None = None,
                 urgency: dict[str, float] | None = None) -> None:
        super().__init__()
        self.config, self._scorer, self._urgency = config, scorer, urgency or {}
        self.pool = QuestionPool(config.weights, fifo=config.fifo, score=None if scorer is None else scorer.score)
        self._questions: dict[str, QuestionParsed] = {}
        self._max_steps = 1
        self._xy: tuple[float, float] | None = None
        self._summary = MapSummary()

    def state(self) -> tuple:
        return (tuple(self._questions), tuple(sorted(self.pool.priorities().items())),
                tuple((q, self.pool.prerequisites(q)) for q in sorted(self.pool.priorities())),
                self._max_steps, self._xy, self._summary)

    @property
    def _costed(self) -> bool:
        return self.config.weights.w_c > 0 and self._scorer is None and not self.config.fifo

    def on_episode_start(self, msg: EpisodeStart) -> Outbox:
        self._max_steps = msg.max_steps
        return []

    def on_map_published(self, msg: MapPublished) -> Outbox:
        if not self._costed or msg.summary == self._summary:
            return []
        self._summary = msg.summary
        if not len(self.pool):
            return []
        before = self.pool.priorities()
        self._refresh_costs()
        self.pool.recompute()
        return [self._ranking(msg.t)] if self.pool.priorities() != before else []

    def _refresh_costs(self, extra: str | None = None) -> None:
        """Each pooled question's (and ``extra``'s) expected exploration, in step budgets, from the latest
        map and pose; nothing before the first observation (every cost 0)."""
        if not self._costed or self._xy is None:
            return
        costs = {}
        for qid in (*self.pool.priorities(), *((extra,) if extra else ())):
            q = self._questions[qid]
            steps = expected_steps(q.room_type or q.room, self._xy, self._summary)
            costs[qid] = steps / self._max_steps
        self.pool.set_costs(costs)

    def on_question_parsed(self, msg: QuestionParsed) -> Outbox:
        self._questions[msg.qid] = msg
        return []

    def on_observed(self, msg: Observed) -> Outbox:
        self._xy = (float(msg.pose[0]), float(msg.pose[1]))
        if self._scorer is not None:
            self._scorer.observe(Pose(*msg.pose))
        return []

    def on_question_deferred(self, msg: QuestionDeferred) -> Outbox:
        if msg.qid in self.pool or self.pool.is_resolved(msg.qid):
            return []
        q = self._questions[msg.qid]
        urgency = self._urgency.get(q.qid, q.urgency)
        pooled = PooledQuestion(q.qid, q.text, float(q.t), float(urgency), q.scope, frozenset(q.targets), q.kind)
        deps = tuple(d for d in q.depends_on if d in self.pool) if self.config.weights.w_d > 0 else ()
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
        return PoolUpdated(t=t, entries=entries, gate=self.config.weights.w_d > 0, fifo=self.config.fifo)
