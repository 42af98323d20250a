"""The cost term (ours, beyond the paper): expected exploration from the agent's own map, in the priority."""

from __future__ import annotations

import pytest

from coneqsa.errors import ValidationError
from coneqsa.modules.priority import DEFAULT_WEIGHTS, PAPER_WEIGHTS, PriorityWeights, expected_steps, priority
from coneqsa.modules.question_pool import PooledQuestion, QuestionPool, QuestionPoolModule
from coneqsa.modules.scheduling import PriorityScheduler
from coneqsa.protocol.evidence import FrontierView, MapSummary
from coneqsa.protocol.messages import (
    EpisodeStart,
    MapPublished,
    Observed,
    PoolUpdated,
    QuestionDeferred,
    QuestionParsed,
)


def _front(x: float, y: float, gain: float, room: str | None, blocked: bool = False) -> FrontierView:
    return FrontierView(centroid=(x, y), gain_m2=gain, cell=(0, 0), room=room, blocked=blocked)


# 10 steps revealed 80 m2: 8 m2 per step measured by the agent
MAP = MapSummary(step=10, explored_m2=80.0, rooms_seen=("kitchen", "hallway"),
                 frontiers=(_front(3.0, 0.0, 16.0, "kitchen"), _front(30.0, 0.0, 40.0, "hallway"),
                            _front(1.0, 0.0, 99.0, "kitchen", blocked=True)))


def test_expected_steps_reads_the_rooms_frontiers_walk_and_open_area() -> None:
    # seen room: walk 3 m (one step of 3 m) + 16 m2 at 8 m2 per step; the blocked frontier is ignored
    assert expected_steps("kitchen", (0.0, 0.0), MAP) == pytest.approx(1.0 + 2.0)
    # unseen room: walk to the nearest open frontier + half of all open area (56 m2)
    assert expected_steps("bedroom", (0.0, 0.0), MAP) == pytest.approx(1.0 + 0.5 * 56.0 / 8.0)
    # no room named (a global question): all the open area
    assert expected_steps(None, (0.0, 0.0), MAP) == pytest.approx(1.0 + 56.0 / 8.0)
    # a seen room with nothing open left costs nothing more: memory decides
    assert expected_steps("hallway", (0.0, 0.0), MapSummary(step=1, explored_m2=8.0, rooms_seen=("hallway",))) == 0.0
    # nearer means cheaper
    assert expected_steps("kitchen", (3.0, 0.0), MAP) < expected_steps("kitchen", (-30.0, 0.0), MAP)


def test_cost_lowers_the_priority_only_when_weighted() -> None:
    w = PriorityWeights(1.0, 0.0, 0.0, 1.0, 2.0)
    assert priority(0.5, "local", 0, "ready", w, cost=0.5) == pytest.approx(priority(0.5, "local", 0, "ready", w) - 1.0)
    unweighted = priority(0.5, "local", 0, "ready", PAPER_WEIGHTS)
    assert priority(0.5, "local", 0, "ready", PAPER_WEIGHTS, cost=9.0) == unweighted
    with pytest.raises(ValidationError, match="cost"):
        priority(0.5, "local", 0, "ready", w, cost=-1.0)
    assert w.without("cost").w_c == 0.0
    assert PAPER_WEIGHTS.w_c == 0.0 and DEFAULT_WEIGHTS.w_c >= 0.0


def test_pool_puts_the_cheaper_of_two_equal_questions_first() -> None:
    pool = QuestionPool(PriorityScheduler(PriorityWeights(1.0, 0.0, 0.0, 1.0, 1.0)))
    for qid, t in (("far", 0.0), ("near", 1.0)):
        pool.add(PooledQuestion(qid, qid, t, 0.5, "local", frozenset(), "existence"))
    assert pool.top().qid == "far"  # equal priorities: the earlier arrival
    pool.set_costs({"far": 0.8, "near": 0.1})
    pool.recompute()
    assert pool.top().qid == "near"
    with pytest.raises(ValidationError, match="cost"):
        pool.set_costs({"near": float("nan")})


def _parsed(qid: str, room: str | None) -> QuestionParsed:
    return QuestionParsed(id=f"p-{qid}", qid=qid, text=qid, urgency=0.5, scope="local", kind="existence",
                          room=room, room_type=room)


def _module(w_c: float) -> QuestionPoolModule:
    m = QuestionPoolModule(PriorityScheduler(PriorityWeights(1.0, 0.0, 0.0, 1.0, w_c)))
    m.handle(EpisodeStart(id="start", scenario="s", max_steps=20))
    m.handle(Observed.model_construct(id="obs-0", type="observed", t=0.0, step=0, pose=(0.0, 0.0, 0.0)))
    return m


def test_module_reranks_on_the_agents_map_when_the_cost_is_weighted() -> None:
    m = _module(1.0)
    for qid, room in (("global-q", None), ("kitchen-q", "kitchen")):
        m.handle(_parsed(qid, room))
        m.handle(QuestionDeferred(id=f"d-{qid}", t=0.0, qid=qid))
    assert m.pool.top().qid == "global-q"  # no map yet: no cost, the earlier arrival first
    out = m.handle(MapPublished(id="map-1", t=10.0, summary=MAP))
    assert len(out) == 1 and isinstance(out[0], PoolUpdated)
    assert [e.qid for e in out[0].entries] == ["kitchen-q", "global-q"]  # 3 steps vs 8 steps expected
    assert m.handle(MapPublished(id="map-2", t=20.0, summary=MAP)) == []  # same map: nothing to say


def test_module_ignores_the_map_without_a_cost_weight() -> None:
    m = _module(0.0)
    m.handle(_parsed("a", None))
    m.handle(QuestionDeferred(id="d-a", t=0.0, qid="a"))
    assert m.handle(MapPublished(id="map-1", t=10.0, summary=MAP)) == []
