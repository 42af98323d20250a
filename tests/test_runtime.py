"""The embedded runtime end to end: preemption, direct answers, one answer per question, free space, scale."""

from __future__ import annotations

import itertools
import math

import pytest

from coneqsa.bench.runner import run_episodes
from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.io import resolve_scene
from coneqsa.dataset.schema import DUMMY_CHOICE, Dataset, InitPose, Question, Scenario
from coneqsa.methods import method
from coneqsa.metrics import question_results, summarize
from coneqsa.modules.answering import AnsweringModule
from coneqsa.perception.simulated import NullAnnotator, annotator_factory
from coneqsa.protocol import (
    Answered,
    AnswerRequested,
    DirectlyAnswered,
    EvidenceProvided,
    EvidenceRequested,
    Preempted,
    QuestionAsked,
    Selected,
    StepTaken,
)
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.scenegen import generate_scene


@pytest.fixture(scope="module")
def kit() -> Toolkit:
    return Toolkit()


@pytest.fixture(scope="module")
def test_split():
    return generate_dataset("test", 40, 0)


def _hallway_pose(spec) -> InitPose:
    """A free cell near the middle of the hallway, found on the true navigation grid (test set-up only)."""
    grid = NavGrid.from_scene(spec)
    hall = next(r for r in spec.rooms if r.type == "hallway")
    x0, y0, x1, y1 = hall.rect
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    fx, fy = grid.nearest_free(cx, cy)
    return InitPose(x=fx, y=fy, yaw=0.0)


def _yes_no(qid: str, text: str, yes: bool, urgency: float, arrival: float, category: str) -> Question:
    return Question(id=qid, text=text, choices=("Yes", "No", DUMMY_CHOICE, DUMMY_CHOICE),
                    answer="A" if yes else "B", urgency=urgency, arrival_s=arrival, category=category)


def _scenario(questions: list[Question], seed: int = 3) -> Scenario:
    spec = generate_scene(seed)
    grid = NavGrid.from_scene(spec)
    return Scenario(id=f"hand-{seed}", scene=spec, max_steps=int(3 * math.sqrt(grid.navigable_area_m2)),
                    init_pose=_hallway_pose(spec), questions=tuple(questions))


def _stove_state(seed: int) -> bool:
    spec = generate_scene(seed)
    stove = next(o for o in spec.objects if o.category == "stove")
    return stove.state == "on"


def test_urgent_follow_up_preempts_a_long_global_question(kit):
    """A house-wide count keeps the agent busy; "Is the stove on?" arriving at 30 s takes over at once."""
    chairs = Question(id="q1", text="How many chairs are there in the house?",
                      choices=("2", "4", "6", "8"), answer="C", urgency=0.1, arrival_s=0.0, category="counting")
    stove = _yes_no("q2", "Is the stove on?", _stove_state(3), 0.9, 30.0, "state")
    r = run_scenario(_scenario([chairs, stove]), method("coneqsa"), toolkit=kit)
    preempted = [e for e in r.events if isinstance(e, Preempted)]
    assert preempted and preempted[0].qid == "q1" and preempted[0].by == "q2" and preempted[0].t == 30.0
    selected = [e.qid for e in r.events if isinstance(e, Selected)]
    assert selected[:3] == ["q1", "q2", "q1"]  # q1 resumes after q2 is answered
    # FIFO baselines never preempt: the stove waits for the count.
    fifo = run_scenario(_scenario([chairs, stove]), method("memory-eqa"), toolkit=kit)
    assert not any(isinstance(e, Preempted) for e in fifo.events)


def test_question_whose_evidence_is_in_memory_is_answered_with_zero_steps(kit):
    """After exploring for the stove's state, "Is there a stove in the kitchen?" needs no step."""
    # Perfect perception: this tests the Finishing Module, not whether a noise stream shows the stove.
    first = _yes_no("q1", "Is the stove on?", _stove_state(3), 0.9, 0.0, "state")
    later = _yes_no("q2", "Is there a stove in the kitchen?", True, 0.2, 120.0, "existence")
    r = run_scenario(_scenario([first, later], 3), method("coneqsa"), toolkit=kit,
                     annotator_factory=annotator_factory("perfect"))
    res = {x.qid: x for x in question_results(list(r.events))}
    assert res["q1"].used_steps > 0
    assert res["q2"].used_steps == 0 and res["q2"].direct and res["q2"].correct
    assert any(isinstance(e, DirectlyAnswered) and e.qid == "q2" for e in r.events)
    # Without the Finishing Module (memory-eqa) the same follow-up costs at least one step.
    r2 = run_scenario(_scenario([first, later], 3), method("memory-eqa"), toolkit=kit,
                      annotator_factory=annotator_factory("perfect"))
    assert {x.qid: x for x in question_results(list(r2.events))}["q2"].used_steps >= 1


@pytest.mark.slow
def test_answering_module_never_answers_a_question_twice(kit, test_split):
    sc = test_split.scenarios[0]
    r = run_scenario(sc, method("coneqsa"), toolkit=kit)
    answered = [e.qid for e in r.events if isinstance(e, Answered)]
    assert sorted(answered) == sorted(q.id for q in sc.questions)
    # A second request for an answered question is refused at the module, even with a new id.
    from coneqsa.modules.parser import ParserModule
    from coneqsa.protocol import EvidenceSnapshot
    from coneqsa.reasoning.port import SeparateRoles
    from coneqsa.reasoning.symbolic import SymbolicReasoner

    (parsed,) = ParserModule(SeparateRoles(kit.parser)).handle(
        QuestionAsked(qid="x", text="Is the stove on?", choices=("Yes", "No", "C", "D")))
    module = AnsweringModule(SymbolicReasoner())
    module.handle(parsed)
    (req,) = module.handle(AnswerRequested(id="e#1", qid="x", confidence=0.5, used_steps=0))
    assert isinstance(req, EvidenceRequested)
    (ans,) = module.handle(EvidenceProvided(id="e#2", to="answering", purpose=req.purpose,
                                            snapshots=(EvidenceSnapshot(qid="x", memory_version=0),)))
    assert isinstance(ans, Answered) and ans.qid == "x" and ans.direct
    assert module.handle(AnswerRequested(id="e#3", t=10.0, qid="x", confidence=0.9, used_steps=2)) == []


@pytest.mark.parametrize("name", ["coneqsa", "explore-eqa", "oracle"])
def test_exploration_never_leaves_free_space(kit, test_split, name):
    for sc in test_split.scenarios[:6]:
        grid = NavGrid.from_scene(resolve_scene(sc))
        r = run_scenario(sc, method(name), toolkit=kit)
        steps = [e for e in r.events if isinstance(e, StepTaken)]
        poses = kit.env.path_history  # exact poses; the log rounds them to millimetres
        assert steps and len(poses) == len(steps) + 1
        for p in poses:
            assert grid.is_free(p.x, p.y), (sc.id, p)
        for a, b in itertools.pairwise(poses):
            assert math.hypot(b.x - a.x, b.y - a.y) <= method(name).agent.max_step_m + 1e-6


@pytest.mark.slow
def test_a_hundred_scenarios_of_other_seeds_run_to_completion():
    """Every question of 100 generated scenarios (seeds 1-3, not the benchmark's) gets exactly one answer.
    (Whole blocks of 40 where it can: a block's houses are built whole whatever is asked of it.)"""
    scenarios = []
    for seed, n in ((1, 40), (2, 40), (3, 20)):
        scenarios.extend(generate_dataset("test", n, seed).scenarios)
    ds = Dataset(name="stress", split="test", scenarios=tuple(scenarios))
    run = run_episodes(ds, ["coneqsa"], workers=2)
    assert len(run.episodes) == 100
    for ep in run.episodes:
        results = question_results(list(ep.events))  # raises on a missing or double answer
        assert len(results) == 5 and all(r.answer is not None for r in results)


@pytest.mark.slow
def test_blind_agent_answers_near_chance(kit, test_split):
    """With an annotator that reports nothing, accuracy drops: answers come from perception, not truth.
    (The seeing agent uses the clean profile, whose signal is strong enough for a 0.20 gap; the floors
    on the realistic world are tested in test_floors.py.)"""
    seeing, blind = [], []
    clean = annotator_factory("clean")
    for sc in test_split.scenarios:
        r = run_scenario(sc, method("coneqsa"), toolkit=kit, annotator_factory=clean)
        seeing += question_results(list(r.events))
        r = run_scenario(sc, method("coneqsa"), toolkit=kit, annotator_factory=lambda _s, _seed: NullAnnotator())
        blind += question_results(list(r.events))
    acc_seeing, acc_blind = summarize(seeing).acc, summarize(blind).acc
    assert acc_blind <= 0.45
    assert acc_seeing - acc_blind >= 0.20


@pytest.mark.slow
def test_episode_is_deterministic_and_same_across_worker_counts(test_split):
    ds = Dataset(name="small", split="test", scenarios=test_split.scenarios[:3])
    one = run_episodes(ds, ["coneqsa", "explore-eqa"], workers=1)
    two = run_episodes(ds, ["coneqsa", "explore-eqa"], workers=2)
    assert [e.events for e in one.episodes] == [e.events for e in two.episodes]


def test_waiting_question_is_answered_when_another_question_finds_its_evidence(kit):
    """Serving "Is the stove on?" in the kitchen shows the refrigerator: the waiting question is settled
    at once, with no step of its own and without ever being selected."""
    # House 3 (of the household vocabulary's world): its kitchen is where the stove search leads past the
    # refrigerator. Perfect perception, so that the test is of the Finishing Module and not of whether a
    # noise stream shows the refrigerator.
    stove = _yes_no("q1", "Is the stove on?", _stove_state(3), 0.9, 0.0, "state")
    fridge = _yes_no("q2", "Is there a refrigerator in the kitchen?", True, 0.1, 0.0, "existence")
    # The commonsense alone gives a refrigerator in a kitchen a high prior, a calibrated "yes" on arrival at the
    # default tau_direct (0.8): a stricter threshold keeps the question waiting for evidence.
    strict = method("coneqsa").renamed("strict").with_component("finishing", tau_direct=0.95)
    r = run_scenario(_scenario([stove, fridge], 3), strict, toolkit=kit,
                     annotator_factory=annotator_factory("perfect"))
    res = {x.qid: x for x in question_results(list(r.events))}
    assert res["q2"].used_steps == 0 and res["q2"].correct
    answered_at = next(e.t for e in r.events if isinstance(e, Answered) and e.qid == "q2")
    assert answered_at > 0.0  # not known at arrival: it took the exploration for q1
    assert not any(isinstance(e, Selected) and e.qid == "q2" for e in r.events)
