import pytest

from coneqsa.errors import DependencyCycleError, UnknownNameError, ValidationError
from coneqsa.modules.priority import PriorityWeights, priority
from coneqsa.modules.question_pool import PooledQuestion, QuestionPool
from coneqsa.modules.scheduling import FifoScheduler, PriorityScheduler

W = PriorityWeights(w_u=1.0, w_s=0.5, w_r=0.5, w_d=1.0)


def q(qid, u=0.15, scope="global", targets=(), t=0.0, kind="existence"):
    return PooledQuestion(qid=qid, text=qid, arrival_t=t, urgency=u, scope=scope, targets=frozenset(targets),
                          kind=kind)


def snapshot(pool):
    rows = [(x.qid, x.status, x.priority) for x in pool.ranked()]
    return rows, {x.qid: pool.prerequisites(x.qid) for x in pool.ranked()}


def test_pending_becomes_ready_when_prerequisite_answered():
    pool = QuestionPool(PriorityScheduler(W))
    pool.add(q("find", targets={"laptop"}, kind="location"))
    added = pool.add(q("state", targets={"laptop"}, kind="state", u=0.5), depends_on=["find"])
    assert added.status == "pending" and pool.status("state") == "pending"
    assert pool.top().qid == "find"  # pending is not selectable while w_d > 0
    pool.remove("find")
    assert pool.status("state") == "ready"
    assert pool.top().qid == "state"
    assert "find" not in pool and len(pool) == 1


def test_ready_only_when_all_prerequisites_resolved():
    pool = QuestionPool(PriorityScheduler(W))
    pool.add(q("a"))
    pool.add(q("b"))
    pool.add(q("c"), depends_on=["a", "b"])
    pool.remove("a")
    assert pool.status("c") == "pending"
    pool.remove("b")
    assert pool.status("c") == "ready"


def test_dependency_on_answered_question_is_satisfied_and_unknown_is_refused():
    pool = QuestionPool(PriorityScheduler(W))
    pool.add(q("a"))
    pool.remove("a")
    assert pool.add(q("b"), depends_on=["a"]).status == "ready"
    with pytest.raises(UnknownNameError, match="nope"):
        pool.add(q("c"), depends_on=["nope"])
    assert "c" not in pool


def test_cycle_is_refused_and_pool_unchanged():
    pool = QuestionPool(PriorityScheduler(W))
    pool.add(q("a", targets={"x"}))
    pool.add(q("b", targets={"x"}), depends_on=["a"])
    pool.add(q("c"), depends_on=["b"])
    before = snapshot(pool)
    with pytest.raises(DependencyCycleError) as err:
        pool.add_dependency("c", "a")
    assert "a -> b -> c -> a" in str(err.value)
    assert snapshot(pool) == before
    with pytest.raises(DependencyCycleError):
        pool.add_dependency("a", "a")
    with pytest.raises(DependencyCycleError):
        pool.add(q("d"), depends_on=["d"])
    assert "d" not in pool
    assert snapshot(pool) == before


def test_ranking_ties_are_deterministic():
    pool = QuestionPool(PriorityScheduler(W))
    for qid, t in [("z", 5.0), ("m", 0.0), ("b", 0.0), ("high", 9.0)]:
        pool.add(q(qid, t=t, u=0.9 if qid == "high" else 0.15))
    assert [x.qid for x in pool.ranked()] == ["high", "b", "m", "z"]
    assert list(pool.priorities()) == ["high", "b", "m", "z"]


def test_fifo_mode_orders_by_arrival_not_priority():
    pool = QuestionPool(FifoScheduler(W))
    pool.add(q("late_urgent", u=0.95, t=120.0))
    pool.add(q("early", u=0.1, t=0.0))
    pool.add(q("early_b", u=0.1, t=0.0))
    assert pool.top().qid == "early"
    assert [x.qid for x in pool.ranked()] == ["early", "early_b", "late_urgent"]
    assert pool.priorities()["late_urgent"] > pool.priorities()["early"]
    assert pool.should_preempt("early", margin=0.0) is None


def test_fifo_respects_readiness_only_with_dependency_weight():
    gated = QuestionPool(FifoScheduler(W))
    free = QuestionPool(FifoScheduler(W.without("dependency")))
    for pool in (gated, free):
        pool.add(q("later", t=10.0))
        pool.add(q("first", t=0.0), depends_on=["later"])
    assert gated.top().qid == "later"
    assert free.top().qid == "first"


def test_should_preempt_uses_margin():
    pool = QuestionPool(PriorityScheduler(W))
    pool.add(q("cur", u=0.15))
    assert pool.should_preempt("cur", margin=0.1) is None  # it is the top itself
    pool.add(q("urgent", u=0.85, t=120.0))
    gap = pool.priorities()["urgent"] - pool.priorities()["cur"]
    assert gap > 0
    assert pool.should_preempt("cur", margin=gap - 1e-6) == "urgent"
    assert pool.should_preempt("cur", margin=gap + 1e-6) is None
    with pytest.raises(ValidationError, match="margin"):
        pool.should_preempt("cur", margin=-1.0)
    with pytest.raises(UnknownNameError):
        pool.should_preempt("ghost", margin=0.0)


def test_recompute_after_arrival_and_answer_changes_reward():
    pool = QuestionPool(PriorityScheduler(W))
    pool.add(q("a", targets={"kitchen", "stove"}))
    p_alone = pool.priorities()["a"]
    assert p_alone == pytest.approx(priority(0.15, "global", 0, "ready", W))
    pool.add(q("b", targets={"kitchen"}))
    pool.add(q("c", targets={"stove"}))
    pool.add(q("d", targets={"sofa"}))
    assert pool.priorities()["a"] == pytest.approx(priority(0.15, "global", 2, "ready", W))
    assert pool.priorities()["d"] == pytest.approx(p_alone)
    pool.remove("b")
    assert pool.priorities()["a"] == pytest.approx(priority(0.15, "global", 1, "ready", W))


def test_re_adding_a_held_question_is_a_no_op_and_other_content_is_refused():
    pool = QuestionPool(PriorityScheduler(W))
    pool.add(q("a"))
    pool.add(q("b"), depends_on=["a"])
    before = (pool.priorities(), pool.prerequisites("b"))
    assert pool.add(q("b"), depends_on=["a"]) == pool.get("b")
    assert (pool.priorities(), pool.prerequisites("b")) == before
    with pytest.raises(ValidationError, match="other content"):
        pool.add(q("b", u=0.9), depends_on=["a"])
    pool.remove("a")
    with pytest.raises(ValidationError, match="already answered"):
        pool.add(q("a"))


def test_validation():
    with pytest.raises(ValidationError, match="urgency"):
        q("bad", u=1.5)
    with pytest.raises(ValidationError, match="scope"):
        q("bad", scope="near")
    assert QuestionPool(PriorityScheduler(W)).top() is None


def test_prerequisite_inherits_the_priority_of_an_urgent_dependant():
    """Priority inheritance: finding the kettle is as urgent as "is the kettle on?", so a medium
    question arriving meanwhile does not jump ahead of the prerequisite (no priority inversion)."""
    W0 = PriorityWeights(w_u=1.0, w_s=0.0, w_r=0.0, w_d=1.0)
    pool = QuestionPool(PriorityScheduler(W0))
    pool.add(q("find", u=0.1, kind="existence"))
    pool.add(q("hazard", u=0.9, kind="state"), depends_on=["find"])
    pool.add(q("medium", u=0.5, kind="state"))
    hazard_if_ready = priority(0.9, "global", 0, "ready", W0)
    assert pool.get("find").priority == pytest.approx(hazard_if_ready)
    assert pool.get("medium").priority < pool.get("find").priority
    assert pool.top().qid == "find"
    # With the dependency check off there is no gate, hence nothing to inherit.
    off = QuestionPool(PriorityScheduler(PriorityWeights(w_u=1.0, w_s=0.0, w_r=0.0, w_d=0.0)))
    off.add(q("find", u=0.1))
    off.add(q("hazard", u=0.9), depends_on=["find"])
    assert off.get("find").priority == pytest.approx(priority(0.1, "global", 0, "ready", off.scheduler.weights))
    assert off.top().qid == "hazard"
