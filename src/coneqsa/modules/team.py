"""A team's rules in the Planner: what the allocation is shown, which question a robot without one helps
with, which frontiers are left to a robot when others explore for the same question, and whether a
target is another robot's already.

Pure functions of the Planner's state (the agent's knowledge: its map summary, the robots' own poses,
the pool's ranking and the parsed questions); the Planner owns the state and turns the results into
messages.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Protocol

from coneqsa.modules.allocation import AllocationView, Candidate, RobotView
from coneqsa.modules.exploration import ExplorationTarget
from coneqsa.modules.priority import expected_steps
from coneqsa.protocol.evidence import FrontierView, MapSummary
from coneqsa.protocol.messages import PoolEntry, QuestionParsed
from coneqsa.types import Pose

__all__ = ["CLAIM_RADIUS_M", "allocation_view", "claimed", "help_choice", "unclaimed"]

#: A frontier within this distance of where another robot walks for the same question is that robot's.
CLAIM_RADIUS_M = 1.0


class _Standing(Protocol):
    index: int
    pose: Pose | None
    current: str | None


def allocation_view(standing: Sequence[_Standing], entries: Iterable[PoolEntry],
                    questions: Mapping[str, QuestionParsed], summary: MapSummary, max_steps: int, *, fifo: bool,
                    preempt: bool, margin: float) -> AllocationView:
    """The standing robots, the candidate questions in pool order and each robot's expected steps for
    each (``expected_steps`` from its own position on the shared map)."""
    robots = tuple(RobotView(r.index, (r.pose.x, r.pose.y) if r.pose is not None else (0.0, 0.0), r.current)
                   for r in standing)
    cands = []
    for e in entries:
        q = questions.get(e.qid)
        cands.append(Candidate(e.qid, e.priority, e.arrival_t, None if q is None else (q.room_type or q.room)))
    steps = {(r.robot, c.qid): expected_steps(c.room, r.position, summary) for r in robots for c in cands}
    return AllocationView(robots, tuple(cands), steps, fifo=fifo, preempt=preempt, margin=margin,
                          max_steps=max_steps)


def help_choice(robot: int, entries: Sequence[PoolEntry], exploring: Mapping[int, str],
                released: Iterable[tuple[int, str, float]], t: float) -> str | None:
    """The question a robot without one helps with: among those being explored (``exploring``: robot ->
    question), the one with the fewest robots, then the pool's first; never one it left at ``t``."""
    left = {q for r, q, at in released if r == robot and at == t}
    rank = {e.qid: i for i, e in enumerate(entries)}
    count: dict[str, int] = {}
    for r, q in exploring.items():
        if r != robot:
            count[q] = count.get(q, 0) + 1
    options = [q for q in count if q not in left and q in rank]
    if not options:
        return None
    return min(options, key=lambda q: (count[q], rank[q]))


def unclaimed(frontiers: tuple[FrontierView, ...], claims: Iterable[ExplorationTarget]) -> tuple[FrontierView, ...]:
    """The frontiers no other robot walks to (farther than ``CLAIM_RADIUS_M`` from each of ``claims``, the
    targets of the other robots exploring for the same question)."""
    spots = [(c.pose.x, c.pose.y) for c in claims]
    return tuple(f for f in frontiers
                 if all(math.hypot(f.centroid[0] - x, f.centroid[1] - y) > CLAIM_RADIUS_M for x, y in spots))


def claimed(target: ExplorationTarget, claims: Iterable[ExplorationTarget]) -> bool:
    """Whether ``target`` lies within ``CLAIM_RADIUS_M`` of one of ``claims`` (another robot's target for the
    same question: the object it walks up to, the room it walks into)."""
    x, y = target.pose.x, target.pose.y
    return any(math.hypot(c.pose.x - x, c.pose.y - y) <= CLAIM_RADIUS_M for c in claims)
