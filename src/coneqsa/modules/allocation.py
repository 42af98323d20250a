"""Allocation: which robot of a team explores for which question (the seam a method's ``[allocation]`` fills).

The Planner asks its ``Allocation`` whenever robots stand between steps (after an arrival, an answer, a
preemption or a step): it shows the standing robots with their own map-based cost of every open
question (``AllocationView.steps``: expected exploration steps, ``modules/priority.py:expected_steps``
from each robot's own position) and the Question Pool's ranking, and gets back which robot leads which
question, with a reason for each (the Planner logs them in ``allocated``). Robots left without a question
help with the open ones (the Planner's rule, whatever the policy). A single agent never asks: it serves
the pool's first selectable question (the paper's rule).

Built in: ``AssignmentAllocation`` (``assignment``), the linear assignment of robots to questions that
maximises the urgency-weighted rate of answers (priority weight per expected step, Smith's rule for
weighted latency, solved by ``scipy.optimize.linear_sum_assignment``); ``NearestAllocation``
(``nearest``), each next question of the pool to the nearest free robot (shared memory without
allocation); ``IndependentAllocation`` (``independent``), robots that share nothing, questions dealt
round-robin (the runtime runs each robot as an episode of its own). The ``oracle`` bound's allocation lives
in ``runtime/oracle_allocation.py``: it reads ground truth. Everything here reads the agent's knowledge only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Protocol

import numpy as np
from scipy.optimize import linear_sum_assignment

from coneqsa.errors import ImplementationError

__all__ = ["Allocation", "AllocationView", "AssignmentAllocation", "Candidate", "Decision", "IndependentAllocation",
           "NearestAllocation", "RobotView", "check_decision", "round_robin", "smith_value"]


@dataclass(frozen=True, slots=True)
class RobotView:
    """A standing robot: its index, where it is, and the question it explores for now (None: none, or it
    only helps with another robot's)."""

    robot: int
    position: tuple[float, float]
    current: str | None = None


@dataclass(frozen=True, slots=True)
class Candidate:
    """An open question a standing robot may take: selectable (ready, when readiness gates), not being
    explored by a robot that is moving. ``priority`` is the pool's score (its rank when ``fifo``)."""

    qid: str
    priority: float
    arrival_t: float
    room: str | None = None


@dataclass(frozen=True, slots=True)
class AllocationView:
    """What an allocation may read: the standing robots, the candidate questions in the pool's order,
    each robot's expected exploration steps for each question (from its own position and the Planner's
    map), and the Planner's settings: whether the pool ranks by arrival (``fifo``), whether a robot may
    leave its question for another (``preempt``) and by how much priority (``margin``)."""

    robots: tuple[RobotView, ...]
    questions: tuple[Candidate, ...]
    steps: Mapping[tuple[int, str], float] = field(default_factory=dict)
    fifo: bool = False
    preempt: bool = True
    margin: float = 0.25
    max_steps: int = 1

    def cost(self, robot: int, qid: str) -> float:
        return float(self.steps.get((robot, qid), 0.0))


@dataclass(frozen=True, slots=True)
class Decision:
    """Which question each robot leads (a robot left out leads none) and why, in a few words each."""

    assignments: Mapping[int, str]
    reasons: Mapping[int, str] = field(default_factory=dict)


class Allocation(Protocol):
    """Assigns the standing robots of a team to questions (made once per episode; deterministic: the
    same view gives the same decision)."""

    def allocate(self, view: AllocationView) -> Decision:
        """At most one question per robot, among ``view``'s, and one robot per question it gives anew
        (robots that explore for the same question may keep it); a robot left out stops its ``current``."""
        ...


def check_decision(policy: object, view: AllocationView, got: object) -> Decision:
    """``got`` if it keeps the ``Allocation`` contract, else an ``ImplementationError`` naming ``policy``."""
    if not isinstance(got, Decision):
        raise ImplementationError(f"{policy!r}: allocate() must return a Decision, got {type(got).__name__}")
    robots = {r.robot for r in view.robots}
    qids = {q.qid for q in view.questions}
    bad_robots = sorted(set(got.assignments) - robots)
    bad_qids = sorted(set(got.assignments.values()) - qids)
    if bad_robots or bad_qids:
        raise ImplementationError(f"{policy!r}: allocate() assigned robots {bad_robots} or questions {bad_qids} "
                                  "that the view does not hold")
    current = {r.robot: r.current for r in view.robots}
    new = [q for r, q in got.assignments.items() if current.get(r) != q]
    kept = {q for r, q in got.assignments.items() if current.get(r) == q}
    if len(set(new)) != len(new) or kept & set(new):
        raise ImplementationError(f"{policy!r}: allocate() gave one question to several robots: "
                                  f"{dict(got.assignments)}")
    return got


def smith_value(weight: float, steps: float) -> float:
    """The rate at which serving a question removes urgency-weighted latency: its weight per step it is
    expected to take (Smith's rule: serving in decreasing order of it minimises weighted latency)."""
    return weight / (1.0 + max(0.0, steps))


def _weights(view: AllocationView) -> dict[str, float]:
    """A positive weight per question that keeps the pool's order: ``exp(priority - best)`` (the priority is
    a log-weight: its urgency term is ``-ln(1 - u)``), or by rank when the pool ranks by arrival."""
    if view.fifo:
        return {q.qid: math.exp(-i) for i, q in enumerate(view.questions)}
    top = max((q.priority for q in view.questions), default=0.0)
    return {q.qid: math.exp(q.priority - top) for q in view.questions}


@dataclass(frozen=True, slots=True)
class AssignmentParams:
    """``keep_bonus``: how much more a robot's own question is worth to it than the margin says (0: a switch
    must gain exactly the Planner's ``preempt_margin`` of priority)."""

    keep_bonus: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.keep_bonus) and self.keep_bonus >= 0):
            raise ValueError(f"keep_bonus must be a finite number >= 0, got {self.keep_bonus!r}")


class AssignmentAllocation:
    """The linear assignment over standing robots and open questions that maximises the summed
    ``weight / (1 + expected steps)`` (``smith_value``), ``weight = exp(priority - best)``.

    A robot's own question counts ``exp(margin)`` times more to it, so it leaves it only for a question
    worth the Planner's preemption margin more; without preemption it keeps it. When the pool ranks by
    arrival, the earliest questions are taken first and robots are matched to them by least total steps."""

    Params: ClassVar[type] = AssignmentParams

    def __init__(self, params: AssignmentParams = AssignmentParams()) -> None:
        self.params = params

    def allocate(self, view: AllocationView) -> Decision:
        fixed, free, open_ = _keep_without_preemption(view)
        if not free or not open_:
            return Decision(fixed, {r: f"keeps {q}" for r, q in fixed.items()})
        weights = _weights(view)
        if view.fifo:
            open_ = open_[:len(free)]  # first come, first served: which questions; who takes them: least steps
        value = np.empty((len(free), len(open_)))
        stay = math.exp(view.margin + self.params.keep_bonus)
        for i, r in enumerate(free):
            for j, q in enumerate(open_):
                steps = view.cost(r.robot, q.qid)
                value[i, j] = -steps if view.fifo else smith_value(weights[q.qid], steps)
                if r.current == q.qid and not view.fifo:
                    value[i, j] *= stay
        rows, cols = linear_sum_assignment(value, maximize=True)
        out, why = dict(fixed), {r: f"keeps {q}" for r, q in fixed.items()}
        for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
            r, q = free[i], open_[j]
            out[r.robot] = q.qid
            why[r.robot] = _reason(view, r, q, weights[q.qid], free)
        return Decision(out, why)


def _keep_without_preemption(view: AllocationView) -> tuple[dict[int, str], list[RobotView], list[Candidate]]:
    """Robots that keep their question because they may not leave it (no preemption, or FIFO), the robots
    left to assign and the questions left open."""
    if view.preempt and not view.fifo:
        return {}, list(view.robots), list(view.questions)
    fixed = {r.robot: r.current for r in view.robots if r.current is not None}
    held = set(fixed.values())
    return (fixed, [r for r in view.robots if r.current is None],  # type: ignore[return-value]
            [q for q in view.questions if q.qid not in held])


def _reason(view: AllocationView, r: RobotView, q: Candidate, weight: float, free: Sequence[RobotView]) -> str:
    steps = view.cost(r.robot, q.qid)
    others = ", ".join(f"robot {o.robot} {view.cost(o.robot, q.qid):.1f}" for o in free if o.robot != r.robot)
    head = ("arrival order" if view.fifo else f"priority {q.priority:.2f}, value {smith_value(weight, steps):.3f}")
    kept = "keeps " if r.current == q.qid else ""
    return f"{kept}{q.qid}: {head}, {steps:.1f} expected steps" + (f" (others: {others})" if others else "")


class NearestAllocation:
    """Shared memory without allocation: each robot keeps its question (leaving it, as a single agent
    does, only for one that beats it by the preemption margin), and each next question of the pool goes
    to the free robot that expects the fewest steps for it."""

    Params: ClassVar[type | None] = None

    def __init__(self, params: object = None) -> None:
        pass

    def allocate(self, view: AllocationView) -> Decision:
        out = {r.robot: r.current for r in view.robots if r.current is not None}
        why = {r: f"keeps {q}" for r, q in out.items()}
        prio = {q.qid: q.priority for q in view.questions}
        held = set(out.values())
        open_ = [q for q in view.questions if q.qid not in held]
        free = [r for r in view.robots if r.current is None]
        if view.preempt and not view.fifo:
            for r in view.robots:  # the single agent's rule, robot by robot
                cur = out.get(r.robot)
                if cur is None or not open_ or cur not in prio or free:
                    continue
                best = open_[0]
                if best.priority - prio[cur] > view.margin:
                    out[r.robot], why[r.robot] = best.qid, f"{best.qid} beats {cur} by more than {view.margin:g}"
                    open_ = [q for q in open_ if q.qid != best.qid]
        for q in open_:
            if not free:
                break
            r = min(free, key=lambda f: (view.cost(f.robot, q.qid), f.robot))
            free.remove(r)
            out[r.robot] = q.qid
            why[r.robot] = f"{q.qid}: next in the pool, nearest free robot ({view.cost(r.robot, q.qid):.1f} steps)"
        return Decision(out, why)


class IndependentAllocation:
    """Robots that share nothing: each has its own memory, map, pool and modules, and the questions are
    dealt round-robin in order of arrival (``round_robin``). The runtime runs each robot as an episode of
    its own and merges their logs on the clock, so ``allocate`` is never asked."""

    Params: ClassVar[type | None] = None
    separate: ClassVar[bool] = True

    def __init__(self, params: object = None) -> None:
        pass

    def allocate(self, view: AllocationView) -> Decision:
        raise ImplementationError("independent robots are separate episodes: no allocation is asked")


def round_robin(arrivals: Sequence[float], robots: int) -> list[list[int]]:
    """The question indices of each robot: in order of arrival (ties by index), the k-th to robot k mod N."""
    order = sorted(range(len(arrivals)), key=lambda i: (arrivals[i], i))
    dealt: list[list[int]] = [[] for _ in range(robots)]
    for k, i in enumerate(order):
        dealt[k % robots].append(i)
    return [sorted(d) for d in dealt]
