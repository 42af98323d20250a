"""An episode log digested per question: arrival, waits, exploration runs, preemptions and answer.

Everything here comes from the log alone (no scene, no re-simulation, no drawing), so the figures
and the HTML report read the same story. ``urgency`` and ``truth`` are the log's annotations: this is
evaluation, never agent input. Imports only the bottom layers and the metrics beside it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from coneqsa.errors import MessageError, Problem
from coneqsa.metrics import Summary, question_results, split_scenarios, summarize
from coneqsa.protocol import (
    Answered,
    Enqueued,
    Event,
    Preempted,
    QuestionArrived,
    QuestionParsed,
    ScenarioStarted,
    Selected,
    StepTaken,
    TeamStarted,
    read_log,
)

__all__ = [
    "EpisodeLog",
    "QuestionTimeline",
    "Wait",
    "pool_at",
    "read_episode",
]


# ------------------------------------------------------------------------------------------ data
@dataclass(frozen=True, slots=True)
class Wait:
    """A stretch in which a question was in the pool but not explored for; ``served`` got the steps."""

    t0: float
    t1: float
    served: tuple[str, ...]
    after_preemption_by: str | None = None


@dataclass(frozen=True, slots=True)
class QuestionTimeline:
    """One question's life in the episode, as the log tells it (``urgency`` and ``truth`` are annotations)."""

    qid: str
    label: str
    text: str
    category: str
    urgency: float
    truth: str
    t_arrived: float
    t_first_selected: float | None
    runs: tuple[tuple[float, float], ...]
    preemptions: tuple[tuple[float, str], ...]
    waits: tuple[Wait, ...]
    depends_on: tuple[str, ...]
    pending: bool
    answer: str | None
    t_answer: float | None
    direct: bool
    budget_spent: bool
    steps: int
    #: A team's runs robot by robot: (robot, start, end); empty for a single agent (``runs`` says it all).
    robot_runs: tuple[tuple[int, float, float], ...] = ()

    @property
    def robots(self) -> tuple[int, ...]:
        """The robots that explored for this question (a team's), in order."""
        return tuple(sorted({r for r, _, _ in self.robot_runs}))

    @property
    def correct(self) -> bool:
        return self.answer is not None and self.answer == self.truth


@dataclass(frozen=True, slots=True)
class EpisodeLog:
    """One scenario's log, digested per question; ``summary`` holds its Acc, NS and NUWL.

    ``scheduling`` is the method's rule ("priority" or "fifo") when the reader was told it, else None.
    ``team``: a team's start poses, robot by robot (empty for a single agent).
    """

    path: Path
    scenario: str
    method: str
    step_seconds: float
    end_t: float
    events: tuple[Event, ...]
    steps: tuple[StepTaken, ...]
    questions: tuple[QuestionTimeline, ...]
    summary: Summary
    complete: bool
    scheduling: str | None = None
    team: tuple[tuple[float, float, float], ...] = ()

    @property
    def robots(self) -> int:
        return max(1, len(self.team))

    def label(self, qid: str) -> str:
        return _short_label(qid, self.scenario)

    def position(self, qid: str) -> int:
        """Rank of ``qid`` in order of arrival (0 first); ``len(questions)`` for a qid not in the log."""
        order = [q.qid for q in self.questions]
        return order.index(qid) if qid in order else len(order)


# ------------------------------------------------------------------------------------------ reading
def read_episode(path: str | Path, *, scheduling: Mapping[str, str] | None = None) -> EpisodeLog:
    """Digest one episode log; a missing or malformed file raises a one-line ``MessageError`` naming it.

    ``scheduling`` maps method names to their rule ("priority" or "fifo"), e.g. the method table's;
    the log's method is looked up in it for ``EpisodeLog.scheduling``.
    """
    path = Path(path)
    if not path.is_file():
        raise MessageError(f"{path}: episode log not found")
    try:
        events = read_log(path)
        groups = split_scenarios(events)
    except MessageError as exc:
        raise _one_line(exc) from None
    if len(groups) != 1:
        raise MessageError(f"{path}: an episode log holds one scenario; this one holds {len(groups)}")
    group = groups[0]
    try:
        results = question_results(group, allow_unanswered=True)
    except MessageError as exc:
        raise _one_line(exc, prefix=f"{path}: ") from None
    if not results:
        raise MessageError(f"{path}: the episode has no question to show")
    header = next(e for e in group if isinstance(e, ScenarioStarted))
    steps = tuple(e for e in group if isinstance(e, StepTaken))
    end_t = max(e.t for e in group)
    team = next((e.robots for e in group if isinstance(e, TeamStarted)), ())
    questions = tuple(_timeline(group, q, header.scenario, steps, header.step_seconds, bool(team))
                      for q in group if isinstance(q, QuestionArrived))
    return EpisodeLog(path, header.scenario, header.method, header.step_seconds, end_t, tuple(group), steps,
                      questions, summarize(results), all(q.answer is not None for q in questions),
                      (scheduling or {}).get(header.method), tuple(team))


def _one_line(exc: MessageError, prefix: str = "") -> MessageError:
    """The same error with its problems folded into one line (the CLI prints errors as one line)."""
    head = str(exc.args[0]).split("\n", 1)[0] if exc.args else "malformed episode log"
    detail = "; ".join(_problem_text(p, head) for p in exc.problems[:3])
    more = f" (and {len(exc.problems) - 3} more)" if len(exc.problems) > 3 else ""
    return MessageError(f"{prefix}{head}{': ' + detail if detail else ''}{more}")


def _problem_text(p: Problem, head: str) -> str:
    field = "" if p.field.startswith("(") else f"{p.field}: "
    return f"{field}{p.reason}" if p.where and p.where in head else f"{p.where}: {field}{p.reason}"


def _short_label(qid: str, scenario: str) -> str:
    return qid[len(scenario) + 1:] if scenario and qid.startswith(scenario + "-") else qid


def _timeline(events: list[Event], arrived: QuestionArrived, scenario: str, steps: tuple[StepTaken, ...],
              step_seconds: float, team: bool = False) -> QuestionTimeline:
    qid = arrived.qid
    mine = [e for e in events if getattr(e, "qid", None) == qid]
    answered = next((e for e in mine if isinstance(e, Answered)), None)
    selected = [e.t for e in mine if isinstance(e, Selected)]
    parsed = next((e for e in mine if isinstance(e, QuestionParsed)), None)
    enqueued = next((e for e in mine if isinstance(e, Enqueued)), None)
    preemptions = tuple((e.t, e.by) for e in mine if isinstance(e, Preempted))
    robot_runs = _robot_runs(steps, qid, step_seconds) if team else ()
    runs = _merged([(a, b) for _, a, b in robot_runs]) if team else _runs(steps, qid, step_seconds)
    t_end = answered.t if answered else max(e.t for e in events)
    own_steps = sum(1 for s in steps if s.qid == qid)
    return QuestionTimeline(
        qid=qid, label=_short_label(qid, scenario), text=arrived.text, category=arrived.category,
        urgency=arrived.urgency, truth=arrived.answer, t_arrived=arrived.t,
        t_first_selected=selected[0] if selected else None, runs=runs, preemptions=preemptions,
        waits=_waits(arrived.t, t_end, runs, steps, preemptions),
        depends_on=parsed.depends_on if parsed else (), pending=enqueued is not None and enqueued.status == "pending",
        answer=answered.answer if answered else None, t_answer=answered.t if answered else None,
        direct=answered is not None and (answered.direct or own_steps == 0),
        budget_spent=answered.budget_spent if answered else False, steps=own_steps, robot_runs=robot_runs)


def _runs(steps: tuple[StepTaken, ...], qid: str, step_seconds: float) -> tuple[tuple[float, float], ...]:
    """Consecutive steps for ``qid`` as (start, end) clock intervals; a step ending at t began at t - dt."""
    runs: list[list[float]] = []
    prev_was_mine = False
    for s in steps:
        mine = s.qid == qid
        if mine and prev_was_mine:
            runs[-1][1] = s.t
        elif mine:
            runs.append([max(0.0, s.t - step_seconds), s.t])
        prev_was_mine = mine
    return tuple((a, b) for a, b in runs)


def _robot_runs(steps: tuple[StepTaken, ...], qid: str, step_seconds: float) -> tuple[tuple[int, float, float], ...]:
    """A team's runs for ``qid``, robot by robot: each robot's consecutive steps for it (in that robot's own
    sequence of steps) as (robot, start, end)."""
    out = []
    for r in sorted({s.robot for s in steps}):
        out += [(r, a, b) for a, b in _runs(tuple(s for s in steps if s.robot == r), qid, step_seconds)]
    return tuple(sorted(out, key=lambda x: (x[1], x[0])))


def _merged(spans: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """Overlapping or touching intervals joined, in order."""
    out: list[list[float]] = []
    for a, b in sorted(spans):
        if out and a <= out[-1][1] + 1e-9:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return tuple((a, b) for a, b in out)


def _waits(t_arrived: float, t_end: float, runs: tuple[tuple[float, float], ...], steps: tuple[StepTaken, ...],
           preemptions: tuple[tuple[float, str], ...]) -> tuple[Wait, ...]:
    """The gaps of [arrival, answer] not covered by the question's own runs, with who got the steps."""
    gaps, t = [], t_arrived
    for a, b in runs:
        if a > t + 1e-9:
            gaps.append((t, a))
        t = max(t, b)
    if t_end > t + 1e-9:
        gaps.append((t, t_end))
    out = []
    for a, b in gaps:
        served = tuple(dict.fromkeys(s.qid for s in steps if a < s.t <= b + 1e-9))
        by = next((who for tp, who in preemptions if abs(tp - a) < 1e-6), None)
        out.append(Wait(a, b, served, by))
    return tuple(out)


# ------------------------------------------------------------------------------------------ pool
def pool_at(ep: EpisodeLog, t: float) -> dict[str, float]:
    """The pool's priorities at ``t``: the latest ``Selected`` snapshot, updated by later ``Enqueued``
    events, without the questions answered by then."""
    pool: dict[str, float] = {}
    for e in ep.events:
        if e.t > t + 1e-9:
            break
        if isinstance(e, Selected):
            pool = dict(e.priorities)
        elif isinstance(e, Enqueued):
            pool[e.qid] = e.priority
        elif isinstance(e, Answered):
            pool.pop(e.qid, None)
    return pool
