import itertools
import math

import pytest

from coneqsa.errors import UnknownNameError, ValidationError
from coneqsa.modules.priority import (
    DEFAULT_EPS,
    PriorityWeights,
    dependency_term,
    priority,
    reward_term,
    scope_term,
    urgency_term,
)


def test_urgency_term_hand_values():
    assert urgency_term(0.0) == 0.0
    assert urgency_term(0.5) == pytest.approx(math.log(2))
    assert urgency_term(0.9) == pytest.approx(math.log(10))


def test_urgency_term_is_finite_and_clipped_near_one():
    clipped = -math.log(DEFAULT_EPS)
    assert math.isfinite(urgency_term(1.0))
    assert urgency_term(1.0) == pytest.approx(clipped)
    assert urgency_term(0.999) == pytest.approx(clipped)
    assert urgency_term(1.0, eps=0.01) == pytest.approx(math.log(100))


def test_urgency_term_is_monotone():
    us = [i / 100 for i in range(101)]
    values = [urgency_term(u) for u in us]
    assert all(a < b for a, b in itertools.pairwise(values))  # 1.0 is clipped to 0.999, still above 0.99


@pytest.mark.parametrize("u", [-0.1, 1.1, float("nan")])
def test_urgency_term_rejects_out_of_range(u):
    with pytest.raises(ValidationError, match="u"):
        urgency_term(u)


def test_scope_and_dependency_terms():
    assert scope_term("local") == 1 and scope_term("global") == 0
    assert dependency_term("ready") == 1 and dependency_term("pending") == 0
    with pytest.raises(UnknownNameError, match="local"):
        scope_term("nearby")
    with pytest.raises(UnknownNameError, match="pending"):
        dependency_term("done")


def test_reward_counts_only_other_overlapping_questions():
    mine = frozenset({"stove", "kitchen"})
    others = [frozenset({"kitchen", "sink"}), frozenset({"sofa"}), frozenset({"stove", "kitchen"}),
              frozenset()]
    assert reward_term(mine, others) == 2  # one count per question, however many targets are shared
    assert reward_term(mine, []) == 0
    assert reward_term(frozenset(), others) == 0


def test_priority_matches_hand_sum():
    w = PriorityWeights(w_u=2.0, w_s=0.5, w_r=0.25, w_d=3.0)
    expected = 2.0 * math.log(10) + 0.5 * 1 + 0.25 * 3 + 3.0 * 0
    assert priority(0.9, "local", 3, "pending", w) == pytest.approx(expected)
    assert priority(0.0, "global", 0, "ready", w) == pytest.approx(3.0)


def test_weights_validated_and_ablation():
    with pytest.raises(ValidationError, match="w_r"):
        PriorityWeights(w_r=-1.0)
    w = PriorityWeights(1.0, 2.0, 3.0, 4.0)
    assert w.without("scope") == PriorityWeights(1.0, 0.0, 3.0, 4.0)
    assert w.without("dependency").w_d == 0.0
    with pytest.raises(UnknownNameError):
        w.without("latency")


def test_priority_rejects_bad_reward():
    with pytest.raises(ValidationError, match="reward"):
        priority(0.5, "local", -1, "ready")
