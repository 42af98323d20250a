"""Acc, DAR, NS and the three NUWL readings, computed from episode logs alone (docs/design.md §8).

Per question ``i`` of a scenario with question set ``Q``:

- ``used_steps_i``: the ``step_taken`` events with ``qid == i``; ``ns_i = used_steps_i / max_steps_i``;
- ``direct_i``: answered with zero steps of its own (at arrival or later from the pool); ``dar``;
- ``direct_on_arrival_i``: answered directly without ever joining the pool (no ``enqueued`` or
  ``selected`` event for it): the Finishing Module settled it when it arrived, the paper's mechanism;
  ``dar_on_arrival``. ``dar - dar_on_arrival`` is the share settled from memory after waiting;
- ``t_req_i`` arrival, ``t_start_i`` first ``selected`` (or ``t_answer_i`` if never selected),
  ``t_answer_i`` the ``answered`` event;
- ``nuwl``: ``u_i * (sum of ns_j over j started before i started + ns_i)``;
- ``nuwl_printed``: the paper's equation as printed, ``j`` started before ``i`` was requested;
- ``nuwl_exact``: ``u_i *`` the steps that ended in ``(t_req_i, t_answer_i]``, each divided by the
  ``max_steps`` of the question it served. With a team (a ``team_started`` event), the robots' steps that
  end at the same moment count once: the latency is on the clock, and robots stepping together make
  one wait, not N (robots stepping out of phase would each count; the built-in runs keep them in phase).

A team's log may hold a step for a question that ends after the question was answered (the robot was on
its way when another robot's view settled it): it counts for that question's steps, and its robot must
have started it before the answer.

Benchmark numbers are means over all questions of all scenarios; the bootstrap resamples scenarios.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coneqsa.errors import MessageError, Problem, UnknownNameError, ValidationError
from coneqsa.protocol import (
    Answered,
    DirectlyAnswered,
    Enqueued,
    Event,
    Preempted,
    QuestionArrived,
    QuestionParsed,
    ScenarioFinished,
    ScenarioStarted,
    Selected,
    StepTaken,
    StopChecked,
    TeamStarted,
    read_log,
)

__all__ = [
    "METRICS",
    "ROW_FIELDS",
    "SUMMARY_METRICS",
    "QuestionResult",
    "ScenarioMetrics",
    "Summary",
    "bootstrap_ci",
    "paired_bootstrap_diff",
    "question_results",
    "results_from_log_file",
    "scenario_metrics",
    "split_scenarios",
    "summarize",
]

#: The metrics every table and chart shows, with intervals.
METRICS: tuple[str, ...] = ("acc", "dar", "ns", "nuwl", "nuwl_printed", "nuwl_exact")
#: Every metric of a ``Summary`` (and of ``summary.json``), in the order written.
SUMMARY_METRICS: tuple[str, ...] = ("acc", "dar", "dar_on_arrival", "ns", "nuwl", "nuwl_printed", "nuwl_exact")


@dataclass(frozen=True)
class QuestionResult:
    """One question's outcome; the ``*_term`` fields are its ``u_i * (...)`` share of each NUWL."""

    scenario: str
    qid: str
    category: str
    urgency: float
    answer: str | None
    truth: str
    correct: bool
    used_steps: int
    max_steps: int
    ns: float
    direct: bool
    direct_on_arrival: bool
    t_req: float
    t_start: float
    t_answer: float
    nuwl_term: float
    nuwl_printed_term: float
    nuwl_exact_term: float

    def as_row(self) -> dict[str, str | int | float | bool]:
        """Flat values for ``csv.DictWriter(fieldnames=ROW_FIELDS)``; no answer is written as ``""``."""
        row = {name: getattr(self, name) for name in ROW_FIELDS}  # flat values: no deep copy (asdict's) needed
        row["answer"] = "" if self.answer is None else self.answer
        return row

    @classmethod
    def from_row(cls, row: Mapping[str, str]) -> QuestionResult:
        """The result ``as_row`` wrote, read back from text (a ``questions.csv`` row): floats round-trip
        exactly. A missing or malformed value raises ``ValueError`` naming the field."""
        values: dict[str, object] = {}
        for name in ROW_FIELDS:
            text = row.get(name)
            if text is None:
                raise ValueError(f"field {name!r} is missing")
            try:
                values[name] = _FROM_TEXT[cls.__dataclass_fields__[name].type](text)
            except ValueError:
                raise ValueError(f"field {name!r}: {text!r} is not a {cls.__dataclass_fields__[name].type}") from None
        return cls(**values)  # type: ignore[arg-type]


ROW_FIELDS: tuple[str, ...] = tuple(QuestionResult.__dataclass_fields__)


def _bool(text: str) -> bool:
    if text not in ("True", "False"):
        raise ValueError(text)
    return text == "True"


# How ``from_row`` reads each field type of ``QuestionResult`` (annotations are strings here).
_FROM_TEXT: dict[object, Callable[[str], object]] = {
    "str": str, "int": int, "float": float, "bool": _bool, "str | None": lambda t: t or None,
}

# The per-question value whose question-weighted mean is each metric.
_VALUE: dict[str, Callable[[QuestionResult], float]] = {
    "acc": lambda r: float(r.correct),
    "dar": lambda r: float(r.direct),
    "dar_on_arrival": lambda r: float(r.direct_on_arrival),
    "ns": lambda r: r.ns,
    "nuwl": lambda r: r.nuwl_term,
    "nuwl_printed": lambda r: r.nuwl_printed_term,
    "nuwl_exact": lambda r: r.nuwl_exact_term,
}


@dataclass(frozen=True)
class Summary:
    """Means over a set of questions (one scenario, or every question of a benchmark)."""

    acc: float
    dar: float
    dar_on_arrival: float
    ns: float
    nuwl: float
    nuwl_printed: float
    nuwl_exact: float
    n_questions: int

    def as_dict(self) -> dict[str, float | int]:
        return {name: getattr(self, name) for name in (*SUMMARY_METRICS, "n_questions")}


@dataclass(frozen=True)
class ScenarioMetrics:
    """The summary of one scenario's questions: the unit the bootstrap resamples."""

    scenario: str
    summary: Summary

    def as_dict(self) -> dict[str, str | float | int]:
        return {"scenario": self.scenario, **self.summary.as_dict()}


@dataclass
class _Track:
    """What the log says about one question so far (private, filled during one pass)."""

    arrived: QuestionArrived
    used_steps: int = 0
    first_selected: float | None = None
    enqueued: bool = False
    answered: Answered | None = None


@dataclass(frozen=True)
class _Scan:
    tracks: dict[str, _Track]
    steps: list[StepTaken]
    end_t: float
    team: bool = False


def question_results(
    events: Sequence[Event], *, allow_unanswered: bool = False, scenario: str | None = None
) -> list[QuestionResult]:
    """Per-question results of one scenario's events (in log order), in order of arrival.

    The log is checked first; every inconsistency found is listed in one ``MessageError`` naming the
    question. With ``allow_unanswered`` a question without an answer counts as wrong, not direct, with
    ``ns = used/max`` and ``t_answer`` the end of the log. ``scenario`` names a log with no header.
    """
    events = list(events)
    name = _scenario_name(events, scenario)
    scan = _scan(events, name, allow_unanswered)
    return _results(name, scan)


def split_scenarios(events: Iterable[Event]) -> list[list[Event]]:
    """Cut a multi-scenario log at each ``scenario_started``; the log must begin with one."""
    groups: list[list[Event]] = []
    for n, event in enumerate(events, start=1):
        if isinstance(event, ScenarioStarted):
            groups.append([])
        elif not groups:
            raise MessageError(
                "an episode log must begin with a scenario_started event",
                [Problem(f"event {n}", "event", f"{event.type!r} comes before any scenario_started")],
            )
        groups[-1].append(event)
    return groups


def results_from_log_file(path: str | Path, *, allow_unanswered: bool = False) -> list[QuestionResult]:
    """Per-question results of every scenario in a log file, scenario after scenario."""
    results: list[QuestionResult] = []
    for group in split_scenarios(read_log(path)):
        results.extend(question_results(group, allow_unanswered=allow_unanswered))
    return results


def summarize(results: Sequence[QuestionResult]) -> Summary:
    """Question-weighted means: each scenario counts with its number of questions."""
    if not results:
        raise ValidationError("nothing to summarize", [Problem("results", "(list)", "holds no question")])
    n = len(results)
    means = {m: math.fsum(_VALUE[m](r) for r in results) / n for m in SUMMARY_METRICS}
    return Summary(**means, n_questions=n)


def scenario_metrics(results: Sequence[QuestionResult]) -> list[ScenarioMetrics]:
    """One summary per scenario name, in order of first appearance."""
    return [ScenarioMetrics(name, summarize(group)) for name, group in _by_scenario(results).items()]


def bootstrap_ci(
    results: Sequence[QuestionResult],
    metric: str,
    *,
    n_resamples: int = 1000,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float]:
    """Percentile interval of ``metric`` over resamples of whole scenarios (with replacement).

    Each resample pools the questions of the drawn scenarios, as ``summarize`` does, so the interval
    is about the benchmark-level number. The same inputs and seed give the same interval.
    """
    if metric not in _VALUE:
        raise UnknownNameError("metric", metric, SUMMARY_METRICS)
    problems = []
    if n_resamples < 1:
        problems.append(Problem("bootstrap_ci", "n_resamples", f"must be at least 1, got {n_resamples}"))
    if not 0.0 < level < 1.0:
        problems.append(Problem("bootstrap_ci", "level", f"must lie strictly between 0 and 1, got {level}"))
    if not results:
        problems.append(Problem("bootstrap_ci", "results", "holds no question"))
    if problems:
        raise ValidationError("cannot bootstrap", problems)
    groups = list(_by_scenario(results).values())
    sums = np.array([math.fsum(_VALUE[metric](r) for r in g) for g in groups])
    counts = np.array([len(g) for g in groups], dtype=np.float64)
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(groups), size=(n_resamples, len(groups)))
    stats = sums[draws].sum(axis=1) / counts[draws].sum(axis=1)
    tail = (1.0 - level) / 2.0
    low, high = np.quantile(stats, [tail, 1.0 - tail])
    return float(low), float(high)


def paired_bootstrap_diff(
    results: Sequence[QuestionResult],
    baseline: Sequence[QuestionResult],
    metric: str,
    *,
    n_resamples: int = 1000,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float, float]:
    """``metric(results) - metric(baseline)`` and its percentile interval, resampling the SAME scenarios for
    both (paired: the scenario-to-scenario spread shared by two methods cancels, so the interval is about the
    difference alone). Both must cover the same scenarios; an interval that excludes 0 is a difference the
    benchmark resolves at ``level``."""
    if metric not in _VALUE:
        raise UnknownNameError("metric", metric, SUMMARY_METRICS)
    a, b = _by_scenario(results), _by_scenario(baseline)
    problems = []
    if n_resamples < 1:
        problems.append(Problem("paired_bootstrap_diff", "n_resamples", f"must be at least 1, got {n_resamples}"))
    if not 0.0 < level < 1.0:
        problems.append(Problem("paired_bootstrap_diff", "level", f"must lie strictly between 0 and 1, got {level}"))
    if not a or not b:
        problems.append(Problem("paired_bootstrap_diff", "results", "holds no question"))
    elif set(a) != set(b):
        odd = sorted(set(a) ^ set(b))
        problems.append(Problem("paired_bootstrap_diff", "baseline",
                                f"must cover the same scenarios; differ in {', '.join(odd[:5])}"))
    if problems:
        raise ValidationError("cannot compare", problems)
    keys = sorted(a)

    def totals(groups: dict[str, list[QuestionResult]]) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([math.fsum(_VALUE[metric](r) for r in groups[k]) for k in keys]),
                np.array([len(groups[k]) for k in keys], dtype=np.float64))

    (sa, ca), (sb, cb) = totals(a), totals(b)
    point = float(sa.sum() / ca.sum() - sb.sum() / cb.sum())
    draws = np.random.default_rng(seed).integers(0, len(keys), size=(n_resamples, len(keys)))
    stats = sa[draws].sum(axis=1) / ca[draws].sum(axis=1) - sb[draws].sum(axis=1) / cb[draws].sum(axis=1)
    tail = (1.0 - level) / 2.0
    low, high = np.quantile(stats, [tail, 1.0 - tail])
    return point, float(low), float(high)


def _by_scenario(results: Iterable[QuestionResult]) -> dict[str, list[QuestionResult]]:
    groups: dict[str, list[QuestionResult]] = {}
    for r in results:
        groups.setdefault(r.scenario, []).append(r)
    return groups


def _scenario_name(events: list[Event], given: str | None) -> str:
    headers = [e for e in events if isinstance(e, ScenarioStarted)]
    if len(headers) > 1:
        raise MessageError(
            "question_results takes one scenario; split the log with split_scenarios first",
            [Problem("events", "scenario_started", f"{len(headers)} found: {[h.scenario for h in headers]}")],
        )
    if given is not None:
        return given
    return headers[0].scenario if headers else ""


def _scan(events: list[Event], name: str, allow_unanswered: bool) -> _Scan:
    """One pass over the log: per-question tallies, the steps, and every inconsistency found."""
    tracks: dict[str, _Track] = {}
    steps: list[StepTaken] = []
    problems: list[Problem] = []
    header: ScenarioStarted | None = None
    team = False
    last_t, last_step = 0.0, 0

    for n, event in enumerate(events, start=1):
        where = f"scenario {name!r} event {n} ({event.type}, t={event.t:g})"

        def bad(field: str, reason: str, where: str = where) -> None:
            problems.append(Problem(where, field, reason))

        if event.t < last_t:
            bad("t", f"clock runs backwards: {event.t:g} after {last_t:g}")
        last_t = max(last_t, event.t)

        match event:
            case ScenarioStarted():
                header = event
            case TeamStarted():
                team = True
            case QuestionArrived(qid=qid):
                if qid in tracks:
                    bad("qid", f"question {qid!r} arrived twice")
                else:
                    tracks[qid] = _Track(event)
            case Answered(qid=qid):
                track = tracks.get(qid)
                if track is None:
                    bad("qid", f"question {qid!r} answered without having arrived")
                elif track.answered is not None:
                    bad("qid", f"question {qid!r} answered twice (first at t={track.answered.t:g})")
                else:
                    track.answered = event
            case StepTaken(qid=qid):
                if event.step <= last_step:
                    bad("step", f"step index {event.step} does not follow step {last_step}")
                last_step = max(last_step, event.step)
                track = tracks.get(qid)
                if track is None:
                    bad("qid", f"step for unknown question {qid!r} (it has not arrived)")
                elif track.answered is not None and not (team and _under_way(event, track.answered, header)):
                    bad("qid", f"step for question {qid!r} after it was answered")
                else:
                    track.used_steps += 1
                    steps.append(event)
            case Selected(qid=qid):
                track = tracks.get(qid)
                if track is None:
                    bad("qid", f"unknown question {qid!r} selected (it has not arrived)")
                elif track.answered is not None:
                    bad("qid", f"question {qid!r} selected after it was answered")
                elif track.first_selected is None:
                    track.first_selected = event.t
            case Preempted(qid=qid, by=by):
                for role, q in (("qid", qid), ("by", by)):
                    if q not in tracks:
                        bad(role, f"unknown question {q!r} (it has not arrived)")
            case Enqueued(qid=qid):
                track = tracks.get(qid)
                if track is None:
                    bad("qid", f"unknown question {qid!r} (it has not arrived)")
                else:
                    track.enqueued = True
            case QuestionParsed(qid=qid) | DirectlyAnswered(qid=qid) | StopChecked(qid=qid):
                if qid not in tracks:
                    bad("qid", f"unknown question {qid!r} (it has not arrived)")
            case ScenarioFinished():
                if header is not None and event.scenario != header.scenario:
                    bad("scenario", f"finishes {event.scenario!r} but {header.scenario!r} was started")

    end = f"scenario {name!r} (end of log)"
    if header is not None and header.n_questions != len(tracks):
        problems.append(
            Problem(end, "n_questions", f"header announces {header.n_questions}, {len(tracks)} arrived")
        )
    for qid, track in tracks.items():
        if track.used_steps > track.arrived.max_steps:
            problems.append(
                Problem(
                    end,
                    "max_steps",
                    f"question {qid!r} took {track.used_steps} steps, "
                    f"over its budget of {track.arrived.max_steps}",
                )
            )
        if track.answered is None and not allow_unanswered:
            problems.append(Problem(end, "answered", f"question {qid!r} has no answer (incomplete log)"))
    if problems:
        raise MessageError(f"episode log of scenario {name!r} is inconsistent", problems)
    return _Scan(tracks, steps, last_t, team)


def _under_way(step: StepTaken, answered: Answered, header: ScenarioStarted | None) -> bool:
    """Whether a team's robot started ``step`` by the moment its question was answered (it ends a step later)."""
    seconds = header.step_seconds if header is not None else 0.0
    return step.t - seconds <= answered.t


def _step_costs(scan: _Scan) -> list[tuple[float, float]]:
    """(end time, cost) of each step, the cost its question's ``1 / max_steps``; a team's steps ending at the
    same moment are one (the largest cost among them)."""
    costs = [(s.t, 1.0 / scan.tracks[s.qid].arrived.max_steps) for s in scan.steps]
    if not scan.team:
        return costs
    moments: dict[float, float] = {}
    for t, c in costs:
        moments[t] = max(c, moments.get(t, 0.0))
    return list(moments.items())


def _results(name: str, scan: _Scan) -> list[QuestionResult]:
    tracks = scan.tracks
    ns = {q: t.used_steps / t.arrived.max_steps for q, t in tracks.items()}
    t_answer = {q: t.answered.t if t.answered else scan.end_t for q, t in tracks.items()}
    t_start = {
        q: t.first_selected if t.first_selected is not None else t_answer[q] for q, t in tracks.items()
    }
    step_cost = _step_costs(scan)

    out: list[QuestionResult] = []
    for qid, track in tracks.items():
        arrived = track.arrived
        u, t_req = arrived.urgency, arrived.t
        others = [j for j in tracks if j != qid]
        before_start = math.fsum(ns[j] for j in others if t_start[j] < t_start[qid])
        before_req = math.fsum(ns[j] for j in others if t_start[j] < t_req)
        waited = math.fsum(cost for t, cost in step_cost if t_req < t <= t_answer[qid])
        answer = track.answered.answer if track.answered else None
        direct = answer is not None and track.used_steps == 0
        out.append(
            QuestionResult(
                scenario=name,
                qid=qid,
                category=arrived.category,
                urgency=u,
                answer=answer,
                truth=arrived.answer,
                correct=answer == arrived.answer,
                used_steps=track.used_steps,
                max_steps=arrived.max_steps,
                ns=ns[qid],
                direct=direct,
                direct_on_arrival=direct and not track.enqueued and track.first_selected is None,
                t_req=t_req,
                t_start=t_start[qid],
                t_answer=t_answer[qid],
                nuwl_term=u * (before_start + ns[qid]),
                nuwl_printed_term=u * (before_req + ns[qid]),
                nuwl_exact_term=u * waited,
            )
        )
    return out
