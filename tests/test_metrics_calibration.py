"""Expected calibration error, Brier score, reliability bins and the direct answers' accuracy, on hand-made
answers whose figures are worked out by hand in each test; and the confidences read from a hand-made log."""

from __future__ import annotations

import math

import pytest

from coneqsa.errors import ValidationError
from coneqsa.metrics import question_results
from coneqsa.metrics_calibration import (
    N_BINS,
    AnswerConfidence,
    ScoredAnswer,
    answer_confidences,
    bin_index,
    brier_score,
    calibrated_ece_range,
    calibration,
    expected_calibration_error,
    reliability_bins,
    scored_answers,
)
from coneqsa.protocol import (
    Answered,
    DirectlyAnswered,
    Enqueued,
    QuestionArrived,
    ScenarioFinished,
    ScenarioStarted,
    Selected,
    StepTaken,
)

A = ScoredAnswer


def test_ece_and_brier_of_a_hand_made_set():
    # Top bin [0.9, 1]: 0.95 right, 0.95 wrong, 1.0 right -> n 3, mean conf 2.9/3, accuracy 2/3, gap 0.3.
    # Bin [0.1, 0.2): 0.15 three times, one right -> accuracy 1/3, gap 1/3 - 0.15.
    # ECE = 3/6 * 0.3 + 3/6 * (1/3 - 0.15); Brier = (0.05² + 0.95² + 0.15² + 0.15² + 0.85² + 0²) / 6.
    answers = [A(0.95, True), A(0.95, False), A(1.0, True), A(0.15, False), A(0.15, False), A(0.15, True)]
    assert expected_calibration_error(answers) == pytest.approx(0.5 * 0.3 + 0.5 * (1 / 3 - 0.15))
    assert brier_score(answers) == pytest.approx((0.0025 + 0.9025 + 0.0225 + 0.0225 + 0.7225) / 6)
    bins = reliability_bins(answers)
    assert len(bins) == N_BINS == 10
    assert [b.n for b in bins] == [0, 3, 0, 0, 0, 0, 0, 0, 0, 3]
    assert bins[9].confidence == pytest.approx(2.9 / 3) and bins[9].accuracy == pytest.approx(2 / 3)
    assert bins[1].confidence == pytest.approx(0.15) and bins[1].accuracy == pytest.approx(1 / 3)
    assert (bins[9].lo, bins[9].hi, bins[0].lo, bins[0].hi) == (0.9, 1.0, 0.0, 0.1)


def test_a_calibrated_set_has_no_error_and_an_overconfident_one_does():
    # Ten answers at 0.7, seven right: accuracy equals confidence in the one bin.
    calibrated = [A(0.7, i < 7) for i in range(10)]
    assert expected_calibration_error(calibrated) == pytest.approx(0.0, abs=1e-12)
    assert brier_score(calibrated) == pytest.approx((7 * 0.3**2 + 3 * 0.7**2) / 10)
    # The same confidence with three right: the gap is 0.4, and the Brier score grows.
    overconfident = [A(0.7, i < 3) for i in range(10)]
    assert expected_calibration_error(overconfident) == pytest.approx(0.4)
    assert brier_score(overconfident) > brier_score(calibrated)


def test_bin_edges_one_goes_in_the_top_bin_and_a_boundary_goes_up():
    assert bin_index(1.0) == 9 and bin_index(0.0) == 0
    assert bin_index(0.1) == 1 and bin_index(0.0999) == 0 and bin_index(0.9) == 9 and bin_index(0.8999) == 8
    assert [b.n for b in reliability_bins([A(1.0, True)])] == [0] * 9 + [1]
    # Always right at 1.0, always wrong at 0.0: perfect, both figures 0.
    perfect = [A(1.0, True), A(0.0, False)]
    assert expected_calibration_error(perfect) == 0.0 and brier_score(perfect) == 0.0


def test_no_answer_measures_nothing_and_empty_bins_have_no_means():
    c = calibration([])
    assert (c.n, c.ece, c.brier, c.accuracy, c.confidence) == (0, None, None, None, None)
    assert (c.direct_n, c.direct_accuracy, c.explored_n, c.explored_accuracy) == (0, None, 0, None)
    assert all(b.n == 0 and b.confidence is None and b.accuracy is None for b in c.bins)
    block = c.as_dict()
    assert block["ece"] is None and len(block["bins"]) == 10  # type: ignore[arg-type]


def test_direct_answers_are_measured_apart():
    # Direct: 0.9 right, 0.85 wrong, 0.95 right -> accuracy 2/3, mean confidence 0.9. Explored: 0.4 wrong.
    answers = [A(0.9, True, True), A(0.85, False, True), A(0.95, True, True), A(0.4, False, False)]
    c = calibration(answers)
    assert c.n == 4 and c.accuracy == pytest.approx(0.5)
    assert c.direct_n == 3 and c.direct_accuracy == pytest.approx(2 / 3)
    assert c.direct_confidence == pytest.approx(0.9)
    assert c.explored_n == 1 and c.explored_accuracy == 0.0 and c.explored_confidence == pytest.approx(0.4)
    # Bins: [0.4, 0.5) one wrong at 0.4 (gap 0.4); [0.8, 0.9) one wrong at 0.85 (gap 0.85); [0.9, 1] 0.9, 0.95
    # both right (gap 1 - 0.925). ECE = (0.4 + 0.85 + 2 * 0.075) / 4.
    assert c.ece == pytest.approx((0.4 + 0.85 + 2 * 0.075) / 4)


@pytest.mark.parametrize("bad", [-0.01, 1.01, math.nan, math.inf])
def test_a_confidence_outside_zero_one_is_refused_naming_the_answer(bad):
    with pytest.raises(ValidationError, match=r"answer 1.*confidence.*\[0, 1\]"):
        calibration([A(0.5, True), A(bad, True)])


def _log() -> list:
    """q1 settled from memory at arrival (0.9, right); q2 explored one step and answered (0.6, wrong); q3 answered
    with no step of its own but not from memory (the Stopping Module found nothing left to explore; 0.2, right)."""
    def arrive(q: str) -> QuestionArrived:
        return QuestionArrived(t=0, qid=q, text=f"{q}?", choices=("a", "b", "c", "d"), answer="A", urgency=0.5,
                               category="existence", max_steps=10)

    return [
        ScenarioStarted(t=0, scenario="s", method="m", max_steps=10, step_seconds=10, n_questions=3),
        arrive("q1"), arrive("q2"), arrive("q3"),
        DirectlyAnswered(t=0, qid="q1", confidence=0.9),
        Answered(t=0, qid="q1", answer="A", confidence=0.9, direct=True),
        Enqueued(t=0, qid="q2", priority=1.0, status="ready"),
        Enqueued(t=0, qid="q3", priority=0.5, status="ready"),
        Selected(t=0, qid="q2"),
        StepTaken(t=10, qid="q2", step=1, pose=(0.0, 0.0, 0.0)),
        Answered(t=10, qid="q2", answer="B", confidence=0.6),
        Selected(t=10, qid="q3"),
        Answered(t=10, qid="q3", answer="A", confidence=0.2, direct=True),
        ScenarioFinished(t=10, scenario="s", steps=1),
    ]


def test_confidences_and_sources_come_from_the_log():
    events = _log()
    conf = answer_confidences(events)
    assert conf == {"q1": AnswerConfidence(0.9, True), "q2": AnswerConfidence(0.6, False),
                    "q3": AnswerConfidence(0.2, False)}
    results = question_results(events)
    assert [r.direct for r in results] == [True, False, True]  # DAR counts q3 too
    scored = scored_answers(results, {("s", q): c for q, c in conf.items()})
    assert scored == [A(0.9, True, True), A(0.6, False, False), A(0.2, True, False)]
    c = calibration(scored)
    assert (c.direct_n, c.direct_accuracy, c.explored_n, c.explored_accuracy) == (1, 1.0, 2, 0.5)


def test_an_answer_without_a_confidence_is_named_and_an_unanswered_question_left_out():
    results = question_results(_log()[:-2], allow_unanswered=True)  # q3 never answered
    scored = scored_answers(results, {("s", "q1"): AnswerConfidence(0.9, True), ("s", "q2"): AnswerConfidence(0.6)})
    assert len(scored) == 2
    with pytest.raises(ValidationError, match=r"scenario 's' question 'q2'.*confidence"):
        scored_answers(results, {("s", "q1"): AnswerConfidence(0.9, True)})


def test_a_calibrated_method_measures_inside_the_calibrated_band_and_an_overconfident_one_above_it():
    """The band is what sampling alone gives a calibrated method: answers drawn right with probability
    their confidence land inside it; answers right half the time at confidence 0.9 land far above it."""
    import random

    rng = random.Random(7)
    confs = [rng.uniform(0.25, 1.0) for _ in range(200)]
    median, lo, hi = calibrated_ece_range(confs, draws=500, seed=1)
    assert 0.0 < lo <= median <= hi < 0.2
    honest = [ScoredAnswer(c, rng.random() < c) for c in confs]
    assert lo <= expected_calibration_error(honest) <= hi
    overconfident = [ScoredAnswer(0.9, i % 2 == 0) for i in range(200)]
    assert expected_calibration_error(overconfident) > calibrated_ece_range([0.9] * 200, draws=500)[2]


def test_calibrated_band_shrinks_with_more_answers_and_is_none_without_any():
    """More answers, less sampling error: the band of 2,000 answers lies below that of 100."""
    few = calibrated_ece_range([0.7] * 100, draws=300)
    many = calibrated_ece_range([0.7] * 2000, draws=300)
    assert many[2] < few[0]
    assert calibrated_ece_range([]) is None
    assert calibrated_ece_range([1.0] * 50, draws=20) == (0.0, 0.0, 0.0)
    with pytest.raises(ValidationError, match="confidence"):
        calibrated_ece_range([1.5])
