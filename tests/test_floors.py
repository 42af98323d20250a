"""The floor methods: without perception the agent answers at chance (blind) or near it (prior-only).

This is the proof that no ground truth reaches the agent other than through its annotator, and that the
world does not reward guessing from commonsense: the house generator draws its own priors per house.

Why the sample suffices. A blind answer depends on the question's text and choices only. Letting each
question appear with its choices rotated to all four positions (the answer moving with them) removes
the variance of where the generator happened to put the answer: a picker that goes by position alone
then scores exactly 1 / (real options) on every question, so any gap left is the agent reading
something that tracks the truth (content of the choices, or a leak). What is left is content: how many
yes/no questions are "no", which the generator balances per category, and the counts offered. So 40
houses (200 questions, 4 x 20-70 per category) suffice: a leak of the answer on even a fifth of one
category's questions would add (1 - chance) / 5 >= 0.1, twice the 0.05 allowed. prior-only is checked
overall, unrotated: 200 questions, binomial sd <= 0.035 round its mean, so 0.10 is nearly three sd.
"""

from __future__ import annotations

from collections import defaultdict

import pytest

from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS, Scenario
from coneqsa.methods import FLOORS, method, resolve
from coneqsa.metrics import question_results
from coneqsa.runtime.embedded import Toolkit, run_scenario

pytestmark = pytest.mark.slow  # a bench of the floors on the test split

N_SCENES = 40


def _rotated(sc: Scenario, r: int) -> Scenario:
    """The scenario with every question's choices rotated ``r`` places (the answer moves with them)."""
    qs = []
    for q in sc.questions:
        choices = tuple(q.choices[(i - r) % 4] for i in range(4))
        qs.append(q.model_copy(update={"choices": choices, "answer": LETTERS[(LETTERS.index(q.answer) + r) % 4]}))
    return sc.model_copy(update={"questions": tuple(qs)})


@pytest.fixture(scope="module")
def floors() -> dict[str, object]:
    ds = generate_dataset(split="val", n_scenes=N_SCENES, seed=11)
    kit = Toolkit()
    chance = {}
    for sc in ds.scenarios:
        for q in sc.questions:
            chance[(sc.id, q.id)] = 1.0 / sum(c != DUMMY_CHOICE for c in q.choices)
    blind = [r for sc in ds.scenarios for k in range(4)
             for r in question_results(list(run_scenario(_rotated(sc, k), method("blind"), toolkit=kit).events))]
    prior = [r for sc in ds.scenarios
             for r in question_results(list(run_scenario(sc, method("prior-only"), toolkit=kit).events))]
    return {"chance": chance, "blind": blind, "prior": prior}


def _by_category(results, chance) -> dict[str, tuple[float, float, int]]:
    acc, ch = defaultdict(list), defaultdict(list)
    for r in results:
        acc[r.category].append(float(r.correct))
        ch[r.category].append(chance[(r.scenario, r.qid)])
    return {c: (sum(acc[c]) / len(acc[c]), sum(ch[c]) / len(ch[c]), len(acc[c])) for c in acc}


def test_floor_methods_exist_and_see_nothing():
    assert FLOORS == ("blind", "prior-only")
    for name in FLOORS:
        m = resolve(name)
        assert m.agent.perception == "none" and not m.bound
    assert not method("blind").agent.commonsense and method("prior-only").agent.commonsense


def test_blind_scores_chance_in_every_category(floors):
    cats = _by_category(floors["blind"], floors["chance"])
    assert set(cats) == {"existence", "counting", "state", "location", "relation"}
    for cat, (acc, chance, n) in cats.items():
        assert n >= 4 * 15, cat
        assert abs(acc - chance) <= 0.05, (cat, acc, chance, n)


def test_prior_only_is_near_chance_overall(floors):
    res = floors["prior"]
    acc = sum(r.correct for r in res) / len(res)
    chance = sum(floors["chance"][(r.scenario, r.qid)] for r in res) / len(res)
    assert len(res) == 5 * N_SCENES
    assert abs(acc - chance) <= 0.10, (acc, chance)
