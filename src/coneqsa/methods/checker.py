"""Conformance checks for a method's implementations (as ``envs/checker.py`` for environments).

``check_scheduler``, ``check_stop_rule`` and ``check_answer_rule`` feed an implementation synthetic but
well-formed inputs of its role and check what its Protocol promises: every question scored with a
finite number, valid letters and confidences, answers of the right types, and the same answers from two
fresh instances given the same inputs in the same order (a service rebuilt from its log must decide as
the one that died). A scheduler's scores must be a pure function of the pool it is shown: the pool asks
again whenever anything changes, and a service may ask it again after a restart.
A plugin's tests call them on its classes; each raises ``ConformanceError`` naming what broke.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from coneqsa.errors import ConformanceError

__all__ = ["check_answer_rule", "check_scheduler", "check_stop_rule"]


def _fail(what: str, why: str) -> ConformanceError:
    return ConformanceError(f"{what}: {why}")


def _views() -> list[Any]:
    """Pools a scheduler may see: one question, several with a pending one, costs known or not."""
    from coneqsa.modules.scheduling import PooledQuestion, PoolView
    from coneqsa.protocol.evidence import FrontierView, MapSummary

    def q(qid: str, t: float, u: float, status: str = "ready", targets: tuple[str, ...] = ("chair",)) -> Any:
        return PooledQuestion(qid, f"Is there a {targets[0]}?", t, u, "global", frozenset(targets), "existence",
                              status)  # type: ignore[arg-type]

    summary = MapSummary(step=3, explored_m2=24.0, rooms_seen=("kitchen",),
                         frontiers=(FrontierView(centroid=(2.0, 1.0), gain_m2=4.0, cell=(10, 20), room="kitchen"),))
    many = (q("a", 0.0, 0.15), q("b", 0.0, 0.9, targets=("stove",)), q("c", 120.0, 0.5, "pending"))
    return [
        PoolView(questions=(q("only", 0.0, 0.5),)),
        PoolView(questions=many, prerequisites={"a": (), "b": (), "c": ("a",)},
                 waiting_for={"a": frozenset({"c"}), "b": frozenset(), "c": frozenset()}, max_steps=20),
        PoolView(questions=many, prerequisites={"a": (), "b": (), "c": ("a",)},
                 waiting_for={"a": frozenset({"c"}), "b": frozenset(), "c": frozenset()},
                 costs={"a": 0.4, "b": 1.2, "c": 0.1}, position=(0.0, 0.0), summary=summary, max_steps=20),
    ]


def check_scheduler(make: Callable[[], Any], what: str = "scheduler") -> None:
    """``make()`` gives a fresh scheduler (``Scheduler`` in ``modules/scheduling.py``)."""
    a, b = make(), make()
    if not isinstance(getattr(a, "gate", None), bool) or not isinstance(getattr(a, "uses_costs", None), bool):
        raise _fail(what, "needs boolean attributes 'gate' and 'uses_costs'")
    if getattr(a, "order", None) not in ("score", "arrival"):
        raise _fail(what, f"'order' must be 'score' or 'arrival', got {getattr(a, 'order', None)!r}")
    for view in _views():
        got = dict(a.scores(view))
        want = {q.qid for q in view.questions}
        if set(got) != want:
            raise _fail(what, f"scores {sorted(got)} for the questions {sorted(want)}")
        bad = {k: v for k, v in got.items()
               if isinstance(v, bool) or not (isinstance(v, int | float) and math.isfinite(v))}
        if bad:
            raise _fail(what, f"scores must be finite numbers, got {bad}")
        if dict(b.scores(view)) != got or dict(a.scores(view)) != got:
            raise _fail(what, "two schedulers (or two calls) gave other scores for the same pool")


def _cases() -> list[Any]:
    from coneqsa.modules.stopping import Progress, StopCase
    from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
    from coneqsa.reasoning.port import Assessment

    q = QuestionView(qid="q", text="How many chairs are there?", choices=("1", "2", "3", "4"), kind="counting",
                     targets=("chair",), object="chair")
    ev = EvidenceSnapshot(qid="q", memory_version=3)
    out = []
    for used, max_steps, exhausted, grounded in ((1, 20, False, True), (20, 20, False, True), (4, 20, True, True),
                                                 (2, 20, False, False)):
        p = Progress("q", used, max_steps, exhausted, "no frontier left" if exhausted else "", grounded)
        for a in (Assessment("B", 0.9, "counted 2", (0.1, 0.9, 0.3, 0.0)), Assessment("A", 0.2, "counted 1"),
                  Assessment("C", 0.5, "counted 3", (0.45, 0.0, 0.5, 0.0))):
            out.append(StopCase(p, q, a, ev))
    return out


def check_stop_rule(make: Callable[[], Any], what: str = "stop rule") -> None:
    """``make()`` gives a fresh stop rule (``StopRule`` in ``modules/stopping.py``)."""
    a, b = make(), make()
    for case in _cases():
        due, reason = a.due(case.progress), a.decide(case)
        if not isinstance(due, bool):
            raise _fail(what, f"due() must return a bool, got {due!r}")
        if not isinstance(reason, str):
            raise _fail(what, f"decide() must return a str ('' to go on), got {reason!r}")
        if (b.due(case.progress), b.decide(case)) != (due, reason):  # the same calls in the same order
            raise _fail(what, "two rules decided otherwise on the same cases")


def check_answer_rule(make: Callable[[], Any], what: str = "answer rule") -> None:
    """``make()`` gives a fresh answer rule (``AnswerRule`` in ``modules/answering.py``)."""
    from coneqsa.modules.answering import AnswerCase

    a, b = make(), make()
    for stop in _cases():
        case = AnswerCase(stop.question, stop.assessment, stop.progress.used_steps, stop.progress.budget_spent)
        got = a.choose(case)
        if not (isinstance(got, tuple) and len(got) == 2):
            raise _fail(what, f"choose() must return (letter, confidence), got {got!r}")
        letter, conf = got
        if letter not in ("A", "B", "C", "D")[: len(case.question.choices)]:
            raise _fail(what, f"letter {letter!r} is not one of the question's choices")
        if isinstance(conf, bool) or not (isinstance(conf, int | float) and 0.0 <= conf <= 1.0):
            raise _fail(what, f"confidence must be in [0, 1], got {conf!r}")
        if b.choose(case) != got:
            raise _fail(what, "two rules answered otherwise on the same case")
