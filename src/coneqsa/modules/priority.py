"""The priority score of the Question Pool (paper Section IV-B, docs/design.md §5).

``P = w_u * Urgency + w_s * Scope + w_r * Reward + w_d * Dependency`` with

- ``Urgency = -ln(1 - u)``, u clipped below 1 so that u = 1 gives a finite (large) term;
- ``Scope = 1`` for a local question, 0 for a global one;
- ``Reward`` = how many OTHER unresolved questions have a target set overlapping this one's;
- ``Dependency = 1`` when the question is ready (all prerequisites answered), 0 when pending.

Beyond the paper, ``- w_c * Cost``: the exploration the question is expected to need, in step budgets,
estimated from the agent's own map (``expected_steps``); the authors' config has ``w_cost`` but their cost
is always 0. With ``w_c = 0`` the score is the paper's.

Pure functions of their arguments: no clock, no I/O, no state.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Set
from dataclasses import dataclass, fields, replace
from typing import Final, Literal

from coneqsa.errors import Problem, UnknownNameError, ValidationError
from coneqsa.protocol.evidence import FrontierView, MapSummary

__all__ = [
    "COST_TERM",
    "DEFAULT_EPS",
    "DEFAULT_WEIGHTS",
    "PAPER_WEIGHTS",
    "TERMS",
    "TUNED_COST_WEIGHT",
    "TUNED_WEIGHTS",
    "PriorityWeights",
    "dependency_term",
    "expected_steps",
    "priority",
    "reward_term",
    "scope_term",
    "urgency_term",
]

Scope = Literal["local", "global"]
Status = Literal["ready", "pending"]

#: Urgency is clipped to ``1 - DEFAULT_EPS`` so that u = 1 gives ``-ln(eps) = ln(1000) ~ 6.9``, finite:
#: an annotated or estimated urgency of exactly 1 must not make every other term irrelevant.
DEFAULT_EPS: Final[float] = 1e-3

#: (w_u, w_s, w_r, w_d): the output of ``coneqsa tune --split val --scenes 40 --workers 2`` (grid of
#: ``coneqsa.bench.tune.GRID``, objective NUWL + NS on the validation split; the paper: "selected once on
#: a validation split and shared across all experiments"), re-run when the world's noise came to be seeded
#: by the scene's content: 0.6917 at (1, 0, 0.6, 1) against 0.6929 at (0.5, 0, 0.3 or 0.6, 1) and 0.700 at
#: the earlier (0.5, 0, 0, 1), differences within noise. The scope term never lowered the objective, so
#: it stays off; w_d = 1 turns the readiness gate on. Re-run after any change to the world, exploration
#: or stopping.
TUNED_WEIGHTS: Final[tuple[float, float, float, float]] = (1.0, 0.0, 0.6, 1.0)

#: The four terms, in the order of the weights; ``PriorityWeights.without`` takes one of these names.
TERMS: Final[tuple[str, ...]] = ("urgency", "scope", "reward", "dependency")
#: The cost term (ours, not the paper's); ``PriorityWeights.without`` takes it too.
COST_TERM: Final[str] = "cost"

#: w_c: the output of ``coneqsa tune --cost --split val --scenes 40 --workers 2`` over
#: ``coneqsa.bench.tune.COST_GRID`` with the four weights above fixed (objective NUWL-exact + NS on the
#: validation split; the four were tuned with w_c = 0.25): 0.5572 at w_c = 2 against 0.5659 at 0 (NUWL-exact
#: 0.216 vs 0.217, NS 0.342 vs 0.349), 0.5589 at 1 and 0.5652 at 0.25. The gain is small: Table II's
#: ``wo-cost`` row says whether it is worth anything on the test split.
TUNED_COST_WEIGHT: Final[float] = 2.0


def _finite_nonnegative(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) and x >= 0


@dataclass(frozen=True, slots=True)
class PriorityWeights:
    """The weights of the priority score; finite and non-negative (the four paper terms are reasons to go
    first; ``w_c`` scales the expected cost, which is subtracted)."""

    w_u: float = TUNED_WEIGHTS[0]
    w_s: float = TUNED_WEIGHTS[1]
    w_r: float = TUNED_WEIGHTS[2]
    w_d: float = TUNED_WEIGHTS[3]
    w_c: float = TUNED_COST_WEIGHT

    def __post_init__(self) -> None:
        problems = [
            Problem("PriorityWeights", f.name, f"must be a finite number >= 0, got {getattr(self, f.name)!r}")
            for f in fields(self)
            if not _finite_nonnegative(getattr(self, f.name))
        ]
        if problems:
            raise ValidationError("invalid priority weights", problems)

    def without(self, term: str) -> PriorityWeights:
        """These weights with one term switched off (the paper's ``w/o Urgency`` etc. ablations)."""
        if term not in (*TERMS, COST_TERM):
            raise UnknownNameError("priority term", term, (*TERMS, COST_TERM))
        return replace(self, **{f"w_{term[0]}": 0.0})


#: The weights every method uses unless its configuration says otherwise.
DEFAULT_WEIGHTS: Final[PriorityWeights] = PriorityWeights()

#: (1, 1, 1, 3): the weights of the authors' configs (all eight of them; their ``w_cost = -1`` multiplies a
#: cost that is always 0), for the second Table II and ``coneqsa-reference``.
PAPER_WEIGHTS: Final[PriorityWeights] = PriorityWeights(1.0, 1.0, 1.0, 3.0, 0.0)


def _invalid(field: str, reason: str) -> ValidationError:
    return ValidationError(f"invalid {field}", [Problem("priority", field, reason)])


def urgency_term(u: float, eps: float = DEFAULT_EPS) -> float:
    """``-ln(1 - min(u, 1 - eps))``: convex in u, 0 at u = 0, ``-ln(eps)`` for every u >= 1 - eps."""
    if not (isinstance(u, int | float) and 0.0 <= u <= 1.0):
        raise _invalid("u", f"must be in [0, 1], got {u!r}")
    if not (isinstance(eps, int | float) and 0.0 < eps < 1.0):
        raise _invalid("eps", f"must be in (0, 1), got {eps!r}")
    return -math.log1p(-min(float(u), 1.0 - eps))


def scope_term(scope: str) -> int:
    """1 for a local question (answerable from nearby observations), 0 for a global one."""
    if scope == "local":
        return 1
    if scope == "global":
        return 0
    raise UnknownNameError("scope", scope, ("local", "global"))


def reward_term(targets_i: Set[str], others_targets: Iterable[Set[str]]) -> int:
    """How many of ``others_targets`` (the OTHER unresolved questions, not q_i) share a target with q_i.

    An empty target set overlaps nothing. Each other question counts once, however many targets it shares.
    """
    if not targets_i:
        return 0
    return sum(1 for other in others_targets if not targets_i.isdisjoint(other))


def dependency_term(status: str) -> int:
    """1 when every prerequisite is answered (ready), 0 while one is still open (pending)."""
    if status == "ready":
        return 1
    if status == "pending":
        return 0
    raise UnknownNameError("question status", status, ("ready", "pending"))


def priority(
    u: float,
    scope: str,
    reward: int,
    status: str,
    weights: PriorityWeights = DEFAULT_WEIGHTS,
    *,
    eps: float = DEFAULT_EPS,
    cost: float = 0.0,
) -> float:
    """The priority score P of one question from its inputs (see the module docstring); ``cost`` >= 0 in
    step budgets."""
    if isinstance(reward, bool) or not isinstance(reward, int) or reward < 0:
        raise _invalid("reward", f"must be an int >= 0, got {reward!r}")
    if not _finite_nonnegative(cost):
        raise _invalid("cost", f"must be a finite number >= 0, got {cost!r}")
    return (
        weights.w_u * urgency_term(u, eps)
        + weights.w_s * scope_term(scope)
        + weights.w_r * reward
        + weights.w_d * dependency_term(status)
        - weights.w_c * cost
    )


#: Area one step is assumed to reveal before the agent has measured its own rate (its first step).
DEFAULT_M2_PER_STEP: Final[float] = 8.0


def expected_steps(room: str | None, pose_xy: tuple[float, float], summary: MapSummary, *,
                   step_m: float = 3.0) -> float:
    """Exploration steps a question about ``room`` (None: no room named) is expected to need, from the
    agent's own map alone: the straight-line walk to the nearest open frontier of that room (any frontier
    while the room has not been seen), plus the unexplored area to search at the agent's measured rate
    (``explored_m2`` per step so far): the room's open area once seen (0 when nothing there is left open:
    memory decides), half of all open area while it is unseen, all of it for a question naming no room.

    A lower bound on the walk (no path planning: the pool has no occupancy grid), an expectation on the
    search; the same estimate for every question, so that it ranks them rather than predicts."""
    fronts = [f for f in summary.frontiers if not f.blocked]
    rate = summary.explored_m2 / summary.step if summary.step > 0 and summary.explored_m2 > 0 else DEFAULT_M2_PER_STEP
    total = sum(f.gain_m2 for f in fronts)

    def walk(candidates: list[FrontierView]) -> float:
        if not candidates:
            return 0.0
        return min(math.dist(pose_xy, f.centroid) for f in candidates) / step_m

    if room is not None and room in summary.rooms_seen:
        here = [f for f in fronts if f.room == room or room in f.probe_rooms]
        return walk(here) + sum(f.gain_m2 for f in here) / rate
    share = 0.5 if room is not None else 1.0
    return walk(fronts) + share * total / rate
