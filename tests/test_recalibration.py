"""Recalibration: the fitted curves recover a known miscalibration, keep the order of confidences, are
validated when read, reach the reasoner's thresholds, and are used only where they were fitted."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from coneqsa.errors import ValidationError
from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.reasoning.recalibration import (
    KINDS,
    SLOPE_MIN,
    PlattMap,
    Recalibration,
    fit_platt,
    read_table_file,
    setting_key,
)
from coneqsa.reasoning.symbolic import SymbolicReasoner


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def _draw(slope: float, intercept: float, n: int, seed: int) -> tuple[list[float], list[bool]]:
    """Confidences and outcomes whose true chance is sigmoid(slope * logit(p) + intercept)."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.03, 0.97, n)
    truth = _sigmoid(slope * np.log(p / (1 - p)) + intercept)
    return p.tolist(), (rng.random(n) < truth).tolist()


@pytest.mark.parametrize(("slope", "intercept"), [(0.5, 0.3), (1.6, -0.4), (1.0, 0.0)])
def test_the_fit_recovers_a_known_curve(slope, intercept):
    p, y = _draw(slope, intercept, 6000, seed=int(10 * slope))
    curve = fit_platt(p, y)
    assert curve.n == 6000
    assert curve.slope == pytest.approx(slope, abs=0.12)
    assert curve.intercept == pytest.approx(intercept, abs=0.12)


def test_few_answers_move_the_curve_little_and_never_reverse_it():
    few = fit_platt([0.9, 0.8], [False, False])
    assert few.slope >= SLOPE_MIN and few(0.9) >= few(0.8)
    assert 0.1 < few(0.9) < 0.9  # two wrong answers lower the curve, not to nothing
    # The same two answers among many right ones at those confidences hardly move it.
    many = fit_platt([0.9, 0.8] * 50 + [0.9] * 45 * 2, [False, False] * 50 + [True] * 90)
    assert abs(many(0.9) - 0.9) < abs(few(0.9) - 0.9)


def test_a_curve_keeps_the_order_of_confidences_and_the_identity_changes_nothing():
    curve = PlattMap(0.4, 0.2)
    xs = [0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.999]
    ys = [curve(x) for x in xs]
    assert ys == sorted(ys) and all(0 < y < 1 for y in ys)
    assert PlattMap()(0.8731) == 0.8731
    assert Recalibration.identity()("counting", 0.42) == 0.42


def test_a_bad_table_names_the_kind_and_the_field():
    with pytest.raises(ValidationError) as err:
        Recalibration.from_table({"existance": {"slope": 1, "intercept": 0},
                                  "counting": {"slope": -1.0, "intercept": 0.0},
                                  "state": {"slope": 1.0, "intercept": math.inf}}, "file.json")
    text = str(err.value)
    assert "file.json: existance: unknown question kind" in text
    assert "counting.slope: must be a finite number > 0" in text
    assert "state.intercept: must be a finite number" in text
    with pytest.raises(ValidationError, match="settings: missing"):
        read_table_file(json.dumps({"maps": {}}), "x.json")


def test_the_shipped_curves_were_fitted_on_validation_and_are_valid():
    from importlib import resources

    text = (resources.files("coneqsa") / "data" / "recalibration.json").read_text()
    settings, _ = read_table_file(text, "shipped")
    assert json.loads(text)["fitted_on"]["split"] == "val"
    own = settings[setting_key("realistic", True)]
    assert set(own.maps) <= set(KINDS) and {"existence", "counting"} <= set(own.maps)
    assert all(m.slope > 0 and m.n > 0 for m in own.maps.values())
    # A setting nobody fitted keeps its posteriors.
    assert Recalibration.shipped("perfect", True).maps == {}
    assert Recalibration.shipped("none", True).maps == {}


def _existence(reasoner: SymbolicReasoner) -> tuple[str, float]:
    q = QuestionView(qid="q", text="Is there a stove in the kitchen?", choices=("Yes", "No", "-", "-"),
                     kind="existence", targets=("stove",), object="stove", room="kitchen", room_type="kitchen")
    a = reasoner.assess_one(q, EvidenceSnapshot(qid="q", memory_version=0))
    return a.letter, a.confidence


def test_existence_keeps_its_choice_and_takes_the_curve_of_its_kind():
    plain = _existence(SymbolicReasoner())
    assert plain[0] == "A"  # a kitchen has a stove
    doubting = Recalibration.from_table({"existence": {"slope": 1.0, "intercept": -6.0},
                                         "counting": {"slope": 1.0, "intercept": 6.0}}, "test")
    letter, conf = _existence(SymbolicReasoner(recalibration=doubting))
    assert letter == "A" and conf == pytest.approx(PlattMap(1.0, -6.0)(plain[1])) and conf < 0.05


def test_other_kinds_recalibrate_the_chosen_answer_and_the_ungrounded_cap_still_holds():
    q = QuestionView(qid="q", text="Is the stove on?", choices=("Yes", "No", "-", "-"), kind="state",
                     targets=("stove",), object="stove", attribute="on")
    ev = EvidenceSnapshot(qid="q", memory_version=0)
    plain = SymbolicReasoner().assess_one(q, ev)
    humble = Recalibration.from_table({"state": {"slope": 1.0, "intercept": -1.0}}, "test")
    a = SymbolicReasoner(recalibration=humble).assess_one(q, ev)
    assert a.letter == plain.letter and a.confidence < plain.confidence
    ungrounded = QuestionView(qid="q", text="Is the flux capacitor on?", choices=("Yes", "No", "-", "-"),
                              kind="state", targets=("flux capacitor",), object=None)
    bold = Recalibration.from_table({"state": {"slope": 1.0, "intercept": 4.0}}, "test")
    assert SymbolicReasoner(recalibration=bold).assess_one(ungrounded, ev).confidence <= 0.5


def test_methods_use_the_curves_of_their_own_setting():
    from coneqsa.methods import method
    from coneqsa.runtime.assembly import recalibration_for

    def curves(name: str, **agent) -> Recalibration:
        settings = method(name).agent.model_copy(update=agent)
        return recalibration_for(settings, "realistic")

    assert curves("coneqsa").maps == Recalibration.shipped("realistic", True).maps != {}
    assert curves("coneqsa", recalibration=False).maps == {}
    assert curves("coneqsa-world-priors").maps == Recalibration.shipped("realistic", "world").maps != {}
    assert curves("blind").maps == {}  # perception "none": nothing fitted


_OWN = """name = "own-curves"
[agent.recalibration]
counting = {slope = 0.4, intercept = 0.1, n = 50}
"""


def test_a_method_file_can_carry_its_own_curves_and_they_are_part_of_the_method():
    from coneqsa.bench.outdir import method_digest
    from coneqsa.methods import MethodSpec, method, resolve
    from coneqsa.runtime.assembly import recalibration_for

    own = MethodSpec.from_toml(_OWN, "own-curves.toml")
    curves = recalibration_for(own.agent, "realistic")
    assert dict(curves.maps) == {"counting": PlattMap(0.4, 0.1, 50)}
    assert curves("location", 0.9) == 0.9  # a kind it does not list keeps its posterior
    assert MethodSpec.from_toml(own.to_toml(), "again.toml") == own
    plain = method("coneqsa").renamed("own-curves")
    assert not resolve(own).same_agent(resolve(plain))
    assert method_digest(resolve(own)) != method_digest(resolve(plain))


@pytest.mark.parametrize(("body", "says"), [
    ("counting = {slope = 0, intercept = 0.1}", "agent.recalibration: counting.slope: must be a finite number > 0"),
    ("colour = {slope = 1.0, intercept = 0.0}", "agent.recalibration: colour: unknown question kind"),
    ("counting = {slope = true, intercept = 0.0}", "agent.recalibration: counting.slope: must be a finite number"),
    ("counting = {slope = 1.0}", "agent.recalibration: counting.intercept: must be a finite number"),
    ("counting = 3", "agent.recalibration: counting: must be a table with slope and intercept"),
])
def test_a_bad_curve_in_a_method_file_is_one_line_naming_the_file_and_the_field(body, says):
    from coneqsa.methods import MethodError, MethodSpec

    with pytest.raises(MethodError) as err:
        MethodSpec.from_toml(f'name = "x"\n[agent.recalibration]\n{body}\n', "x.toml")
    assert str(err.value).count("\n") == 0 and str(err.value).startswith("error: x.toml: ")
    assert says in str(err.value)


@pytest.mark.slow
def test_a_method_carrying_the_shipped_curves_answers_exactly_as_coneqsa():
    """The table reaches the reasoner: written out inline, the shipped curves give coneqsa's episode."""
    from coneqsa.bench.runner import run_episodes
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.methods import MethodSpec, method

    shipped = {k: {"slope": c.slope, "intercept": c.intercept, "n": c.n}
               for k, c in Recalibration.shipped("realistic", True).maps.items()}
    base = method("coneqsa")

    def variant(name: str, curves: bool | dict) -> MethodSpec:
        return base.renamed(name).model_copy(update={"agent": base.agent.model_copy(update={"recalibration": curves})})

    run = run_episodes(generate_dataset("test", 1, 0), [base, variant("inline", shipped), variant("off", False)])

    def answers(name: str) -> list[tuple]:
        return [(e.qid, e.answer, e.confidence, e.t) for ep in run.by_method(name) for e in ep.events
                if e.type == "answered"]

    assert answers("coneqsa") == answers("inline") != []
    assert answers("off") != answers("coneqsa")  # the curves change confidences, so the test can tell
