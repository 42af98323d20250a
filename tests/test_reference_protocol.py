"""The authors' evaluator, reproduced: the worked example of the reference notes and the rules behind it.

The worked example (three questions; ns = steps / budget): Q1 initial, u = 0.2, requested at 0.01 s,
started at 105 s, 10/20 steps; Q2 initial, u = 0.9, requested at 0 s, started at 10 s, 6/20; Q3 a
follow-up, u = 0.5, requested at 120 s, started at 305 s, 8/16. The notes give NUWL 0.340 (time
branch), 0.257 when Q3 is answered directly at 125 s (DAR 1/3, NS 0.40), and for a FIFO baseline
serving Q1, Q2, Q3 with all requests at about 0: 0.490 by the order branch, 0.207 by the time branch.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from coneqsa.methods import method, resolve
from coneqsa.metrics import question_results, summarize
from coneqsa.protocol import Answered, Enqueued, Event, QuestionArrived, ScenarioStarted, Selected, StepTaken
from coneqsa.reference_protocol import (
    AnswerRecord,
    records_from_results,
    reference_for,
    reference_metrics,
    uses_order_branch,
)


def _log(name: str, plan: list[tuple]) -> list[Event]:
    """A scenario log from (t, kind, qid, arg) entries; budgets are 10 steps, a step takes 10 s."""
    events: list[Event] = [ScenarioStarted(t=0.0, scenario=name, method="test", max_steps=10, step_seconds=10.0,
                                           n_questions=sum(1 for p in plan if p[1] == "arrive"))]
    step = 0
    for t, kind, qid, arg in plan:
        if kind == "arrive":
            events.append(QuestionArrived(t=t, qid=qid, text="?", choices=("a", "b", "c", "d"), answer="A",
                                          urgency=arg, category="existence", max_steps=10))
        elif kind == "select":
            events.append(Selected(t=t, qid=qid))
        elif kind == "enqueue":
            events.append(Enqueued(t=t, qid=qid, priority=0.5, status="ready"))
        elif kind == "steps":
            for k in range(arg):
                step += 1
                events.append(StepTaken(t=t + 10.0 * (k + 1), qid=qid, step=step, pose=(0.0, 0.0, 0.0)))
        else:
            events.append(Answered(t=t, qid=qid, answer=arg))
    return events


def schedule_b() -> list[Event]:
    """FIFO: q1, q2, q3 arrive at 0 and take 4, 3 and 2 steps; q3 is answered wrong."""
    return _log("b", [(0, "arrive", "q1", 0.2), (0, "arrive", "q2", 0.9), (0, "arrive", "q3", 0.5),
                      (0, "select", "q1", None), (0, "steps", "q1", 4), (40, "answer", "q1", "A"),
                      (40, "select", "q2", None), (40, "steps", "q2", 3), (70, "answer", "q2", "A"),
                      (70, "select", "q3", None), (70, "steps", "q3", 2), (90, "answer", "q3", "B")])


def schedule_d() -> list[Event]:
    """q1 explores 0-60 (6 steps); q2 arrives at 20, waits, and is settled from memory at 60 with no step."""
    return _log("d", [(0, "arrive", "q1", 0.4), (0, "select", "q1", None), (0, "steps", "q1", 2),
                      (20, "arrive", "q2", 0.6), (20, "enqueue", "q2", None), (20, "steps", "q1", 4),
                      (60, "answer", "q1", "A"), (60, "answer", "q2", "A")])


def rec(u: float, request: float, start: float, used: int, budget: int, *, correct: bool = True,
        group: str = "g") -> AnswerRecord:
    return AnswerRecord(group=group, urgency=u, correct=correct, used_steps=used, max_steps=budget,
                        request=request, start=start)


# In finish order: Q2 (started 10 s), Q1 (105 s), Q3 (305 s).
Q1, Q2, Q3 = rec(0.2, 0.01, 105, 10, 20), rec(0.9, 0.0, 10, 6, 20), rec(0.5, 120, 305, 8, 16)


def test_worked_example_time_branch():
    m = reference_metrics([Q2, Q1, Q3], order_branch=False)
    # W1 = 0.5, W2 = 0.3 (nothing started before 0.01 s or 0 s), W3 = 0.5 + 0.3 + 0.5 (Q2, Q1 started before 120 s)
    assert round(m.nuwl, 3) == 0.340
    assert m.nuwl == pytest.approx((0.2 * 0.5 + 0.9 * 0.3 + 0.5 * 1.3) / 3)
    assert m.ns == pytest.approx((0.5 + 0.3 + 0.5) / 3)
    assert (m.dar, m.acc, m.n_questions, m.n_groups) == (0.0, 1.0, 3, 1)


def test_worked_example_direct_follow_up():
    q3_direct = rec(0.5, 120, 125, 0, -1)
    m = reference_metrics([Q2, Q1, q3_direct], order_branch=False)
    assert round(m.nuwl, 3) == 0.257  # W3 = 0 + 0.3 + 0.5
    assert m.dar == pytest.approx(1 / 3)
    assert round(m.ns, 2) == 0.40  # mean over the two explored questions only; the paper's formula: 0.267


def test_worked_example_fifo_baseline_both_branches():
    # All three requested at about 0 and served Q1, Q2, Q3; every start comes after every request.
    b1, b2, b3 = rec(0.2, 0.0, 1, 10, 20), rec(0.9, 0.01, 200, 6, 20), rec(0.5, 0.02, 320, 8, 16)
    order = reference_metrics([b1, b2, b3], order_branch=True)
    assert round(order.nuwl, 3) == 0.490  # W = 0.5, 0.8, 1.3
    time = reference_metrics([b1, b2, b3], order_branch=False)
    assert round(time.nuwl, 3) == 0.207  # only u_i * ns_i: (0.10 + 0.27 + 0.25) / 3
    assert order.ns == time.ns and order.acc == time.acc


def test_acc_dar_ns_are_macro_over_groups_nuwl_micro():
    small = [rec(1.0, 0, 0, 2, 4, group="small")]  # correct, ns 0.5, u*W = 0.5
    big = [rec(0.5, 0, 0, 4, 4, correct=False, group="big"), rec(0.5, 0, 1, 0, -1, correct=False, group="big"),
           rec(0.5, 0, 2, 0, -1, correct=False, group="big")]  # ns 1, 0, 0; u*W = 0.5, 0, 0
    m = reference_metrics(small + big, order_branch=False)
    assert m.acc == pytest.approx((1.0 + 0.0) / 2)  # micro would be 1/4
    assert m.dar == pytest.approx((0.0 + 2 / 3) / 2)  # micro would be 2/4
    assert m.ns == pytest.approx((0.5 + 1.0) / 2)  # "big": mean over its one explored question
    assert m.nuwl == pytest.approx((0.5 + 0.5) / 4)  # micro: every question counts once


def test_our_logs_scored_the_authors_way():
    # The time branch is the printed equation: on one of our logs it equals our nuwl_printed.
    results = question_results(schedule_b()) + question_results(schedule_d())
    time = reference_metrics(records_from_results(results), order_branch=False)
    assert time.nuwl == pytest.approx(summarize(results).nuwl_printed)
    # Schedule d: q2 was settled from memory (direct); NS leaves it out, DAR counts it.
    d = reference_metrics(records_from_results(question_results(schedule_d())), order_branch=False)
    assert (d.dar, d.ns) == (pytest.approx(0.5), pytest.approx(0.6))
    # FIFO schedule b in finish order q1, q2, q3: running sums 0.4, 0.7, 0.9.
    order = reference_metrics(records_from_results(question_results(schedule_b())), order_branch=True)
    assert order.nuwl == pytest.approx((0.2 * 0.4 + 0.9 * 0.7 + 0.5 * 0.9) / 3)


def test_only_the_sequential_baselines_use_the_order_branch():
    assert [uses_order_branch(resolve(n)) for n in ("explore-eqa", "memory-eqa")] == [True, True]
    assert not any(uses_order_branch(resolve(n)) for n in ("coneqsa", "wo-priority", "wo-urgency", "oracle"))
    with pytest.raises(TypeError, match="resolved method"):
        uses_order_branch(method("explore-eqa"))  # a spec, not resolved: refused rather than guessed
    row = reference_for(question_results(schedule_b()), resolve("explore-eqa"))
    assert row["nuwl_branch"] == "order" and set(row) >= {"acc", "dar", "ns", "nuwl"}


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_bench_protocol_reference_adds_the_authors_numbers(tmp_path):
    out = tmp_path / "b"
    r = _cli("-q", "bench", "--scenes", "2", "--methods", "coneqsa,explore-eqa", "--protocol", "reference",
             "--out", str(out))
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    for name, branch in (("coneqsa", "time"), ("explore-eqa", "order")):
        ref = summary[name]["reference"]
        assert ref["nuwl_branch"] == branch and ref["n_groups"] == 2 and ref["n_questions"] == 10
        assert ref["acc"] == pytest.approx(summary[name]["acc"])  # 5 questions per scenario: macro = micro
    # The time branch is the printed equation.
    assert summary["coneqsa"]["reference"]["nuwl"] == pytest.approx(summary["coneqsa"]["nuwl_printed"])
    assert "authors' evaluator" in r.stdout
    r = _cli("bench", "--scenes", "1", "--protocol", "paper", "--out", str(tmp_path / "c"))
    assert r.returncode != 0 and "--protocol" in r.stderr and "Traceback" not in r.stderr
