"""Calibration of the answers' confidences: expected calibration error, Brier score, reliability bins (design §8).

Every answered question contributes one ``ScoredAnswer``: the confidence its ``answered`` event carries (the
Answering Module's confidence in the chosen letter), whether that letter is the truth, and whether it was a
direct answer from memory: the Finishing Module settled it (a ``directly_answered`` event, given at
``tau_direct`` or above) and it took no step of its own. That is DAR's set (``QuestionResult.direct``) less the
zero-step answers the Stopping Module gave because nothing was left to explore; those, and every answer given
after exploring, are the ``explored`` side.

- **Bins**: 10 equal-width bins over [0, 1]; bin ``k`` holds ``k/10 <= c < (k+1)/10``, the last one also
  ``c = 1.0`` (``[0.9, 1.0]``). An empty bin has no mean confidence and no accuracy (None).
- **ECE**: ``sum_k (n_k / N) * |accuracy_k - mean confidence_k|`` over the non-empty bins (weighted by count).
- **Brier**: ``(1/N) * sum_i (c_i - correct_i)^2``, binary, on the chosen answer only.

With no answer at all every figure is None (nothing was measured), never 0.

- **ECE of a calibrated method** (``calibrated_ece_range``): the ECE is biased upward on few answers (each bin's
  accuracy is a sample), so a figure is read against what a perfectly calibrated method with the same
  confidences would measure: each answer right with probability its confidence, redrawn many times.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from coneqsa.errors import Problem, ValidationError
from coneqsa.metrics import QuestionResult
from coneqsa.protocol import Answered, DirectlyAnswered, Event

__all__ = [
    "N_BINS",
    "AnswerConfidence",
    "Calibration",
    "ReliabilityBin",
    "ScoredAnswer",
    "answer_confidences",
    "bin_index",
    "brier_score",
    "calibrated_ece_draws",
    "calibrated_ece_range",
    "calibration",
    "expected_calibration_error",
    "reliability_bins",
    "scored_answers",
]

#: Equal-width bins over [0, 1] of the reliability diagram and the ECE.
N_BINS: int = 10


@dataclass(frozen=True, slots=True)
class ScoredAnswer:
    """One answer: its confidence in [0, 1], whether it is right, whether memory gave it with no step."""

    confidence: float
    correct: bool
    direct: bool = False


@dataclass(frozen=True, slots=True)
class AnswerConfidence:
    """What a log says of one answer beyond its letter: its confidence, and whether the Finishing Module
    settled it from memory (a ``directly_answered`` event for the question)."""

    confidence: float
    from_memory: bool = False


@dataclass(frozen=True, slots=True)
class ReliabilityBin:
    """One bin ``[lo, hi)`` (the last ``[lo, 1]``) of the reliability diagram; empty: ``n == 0``, None means."""

    lo: float
    hi: float
    n: int
    confidence: float | None
    accuracy: float | None

    def as_dict(self) -> dict[str, float | int | None]:
        return {"lo": self.lo, "hi": self.hi, "n": self.n, "confidence": self.confidence, "accuracy": self.accuracy}


@dataclass(frozen=True, slots=True)
class Calibration:
    """The calibration of a set of answers, split by where the answer came from (memory directly or after
    exploring). Means and errors are None where no answer was counted."""

    n: int
    ece: float | None
    brier: float | None
    accuracy: float | None
    confidence: float | None
    bins: tuple[ReliabilityBin, ...]
    direct_n: int
    direct_accuracy: float | None
    direct_confidence: float | None
    explored_n: int
    explored_accuracy: float | None
    explored_confidence: float | None

    def as_dict(self) -> dict[str, object]:
        """The ``calibration`` block of ``summary.json`` (bins as a list of objects, lowest first)."""
        return {"n": self.n, "ece": self.ece, "brier": self.brier, "accuracy": self.accuracy,
                "confidence": self.confidence, "direct_n": self.direct_n, "direct_accuracy": self.direct_accuracy,
                "direct_confidence": self.direct_confidence, "explored_n": self.explored_n,
                "explored_accuracy": self.explored_accuracy, "explored_confidence": self.explored_confidence,
                "bins": [b.as_dict() for b in self.bins]}


def bin_index(confidence: float, n_bins: int = N_BINS) -> int:
    """The bin of ``confidence``: ``floor(c * n_bins)``, with 1.0 in the top bin."""
    return min(math.floor(confidence * n_bins), n_bins - 1)


def reliability_bins(answers: Sequence[ScoredAnswer], n_bins: int = N_BINS) -> tuple[ReliabilityBin, ...]:
    """Count, mean confidence and accuracy of each of ``n_bins`` equal-width bins over [0, 1] (all of them,
    empty ones too, lowest first)."""
    _check(answers, n_bins)
    members: list[list[ScoredAnswer]] = [[] for _ in range(n_bins)]
    for a in answers:
        members[bin_index(a.confidence, n_bins)].append(a)
    return tuple(ReliabilityBin(k / n_bins, (k + 1) / n_bins, len(m), _mean(a.confidence for a in m),
                                _mean(float(a.correct) for a in m)) for k, m in enumerate(members))


def expected_calibration_error(answers: Sequence[ScoredAnswer], n_bins: int = N_BINS) -> float | None:
    """``sum_k (n_k / N) |accuracy_k - confidence_k|`` over ``n_bins`` equal-width bins; None with no answer."""
    bins = reliability_bins(answers, n_bins)
    if not answers:
        return None
    return math.fsum(b.n / len(answers) * abs(b.accuracy - b.confidence)  # type: ignore[operator]
                     for b in bins if b.n)


def brier_score(answers: Sequence[ScoredAnswer]) -> float | None:
    """Mean squared gap between the chosen answer's confidence and its correctness (0 or 1); None with none."""
    _check(answers, N_BINS)
    return _mean((a.confidence - float(a.correct)) ** 2 for a in answers)


def calibration(answers: Sequence[ScoredAnswer], n_bins: int = N_BINS) -> Calibration:
    """ECE, Brier score and the reliability bins of ``answers``, with the accuracy and mean confidence of the
    direct answers (settled from memory, no step of their own) and of the others."""
    answers = list(answers)
    direct = [a for a in answers if a.direct]
    explored = [a for a in answers if not a.direct]
    return Calibration(
        n=len(answers), ece=expected_calibration_error(answers, n_bins), brier=brier_score(answers),
        accuracy=_mean(float(a.correct) for a in answers), confidence=_mean(a.confidence for a in answers),
        bins=reliability_bins(answers, n_bins),
        direct_n=len(direct), direct_accuracy=_mean(float(a.correct) for a in direct),
        direct_confidence=_mean(a.confidence for a in direct),
        explored_n=len(explored), explored_accuracy=_mean(float(a.correct) for a in explored),
        explored_confidence=_mean(a.confidence for a in explored),
    )


def calibrated_ece_draws(confidences: Sequence[float], draws: int = 2000, seed: int = 0,
                         n_bins: int = N_BINS) -> list[float]:
    """The ECEs, sorted, that a perfectly calibrated method with these ``confidences`` measures over ``draws``
    seeded redraws (each answer right with probability its confidence); empty with no answer."""
    if not confidences:
        return []
    _check([ScoredAnswer(c, True) for c in confidences], n_bins)
    rng = random.Random(seed)
    return sorted(expected_calibration_error([ScoredAnswer(c, rng.random() < c) for c in confidences], n_bins)
                  or 0.0 for _ in range(draws))


def calibrated_ece_range(confidences: Sequence[float], draws: int = 2000, seed: int = 0,
                         n_bins: int = N_BINS) -> tuple[float, float, float] | None:
    """Median and central 95 % range of ``calibrated_ece_draws``; None with no answer. An observed ECE inside
    the range is what calibration alone leaves at this sample size."""
    eces = calibrated_ece_draws(confidences, draws, seed, n_bins)
    if not eces:
        return None
    return eces[len(eces) // 2], eces[int(0.025 * (draws - 1))], eces[int(0.975 * (draws - 1))]


def answer_confidences(events: Iterable[Event]) -> dict[str, AnswerConfidence]:
    """Each answered question's confidence and whether memory settled it, by question id, from one
    scenario's ``answered`` and ``directly_answered`` events."""
    events = list(events)
    settled = {e.qid for e in events if isinstance(e, DirectlyAnswered)}
    return {e.qid: AnswerConfidence(e.confidence, e.qid in settled) for e in events if isinstance(e, Answered)}


def scored_answers(results: Iterable[QuestionResult],
                   confidences: Mapping[tuple[str, str], AnswerConfidence]) -> list[ScoredAnswer]:
    """The answered ``results`` (a question without an answer is left out) with their confidence, looked up
    by (scenario, question id); direct: settled from memory with no step of its own. An answered question
    without a confidence is a ``ValidationError`` naming it."""
    out, missing = [], []
    for r in results:
        if r.answer is None:
            continue
        c = confidences.get((r.scenario, r.qid))
        if c is None:
            missing.append(Problem(f"scenario {r.scenario!r} question {r.qid!r}", "confidence",
                                   "answered, but no answered event gives its confidence"))
            continue
        out.append(ScoredAnswer(c.confidence, r.correct, c.from_memory and r.direct))
    if missing:
        raise ValidationError("cannot score the answers' confidences", missing)
    return out


def _check(answers: Sequence[ScoredAnswer], n_bins: int) -> None:
    problems = [Problem(f"answer {i}", "confidence", f"must lie in [0, 1], got {a.confidence!r}")
                for i, a in enumerate(answers) if not 0.0 <= a.confidence <= 1.0]
    if n_bins < 1:
        problems.append(Problem("calibration", "n_bins", f"must be at least 1, got {n_bins}"))
    if problems:
        raise ValidationError("cannot measure calibration", problems)


def _mean(values: Iterable[float]) -> float | None:
    vals = list(values)
    return math.fsum(vals) / len(vals) if vals else None
