"""Assessments reused across modules on the same model (``runtime.calls``): the same question with the
same evidence snapshot is not asked again; another memory version, question or model is."""

from __future__ import annotations

from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.reasoning.checker import sample_requests
from coneqsa.reasoning.port import Assessment, AssessRequest
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.runtime.calls import CallCounter, CountingReasoner


class _Model:
    """A reasoner on a 'model' (it has a reuse key) that records what it was asked."""

    def __init__(self, key: str = "m") -> None:
        self.reuse_key = key
        self.asked: list[list[str]] = []

    def assess(self, requests):
        self.asked.append([r.question.qid for r in requests])
        return [Assessment("A", 0.5 + 0.1 * i, f"{self.reuse_key}:{r.question.qid}") for i, r in enumerate(requests)]

    def advise(self, question, frontiers, evidence):
        raise NotImplementedError


def _req(qid: str = "q1", version: int = 3) -> AssessRequest:
    q = QuestionView(qid=qid, text="Is the stove on?", choices=("Yes", "No", "-", "-"), kind="state")
    return AssessRequest(q, EvidenceSnapshot(qid=qid, memory_version=version))


def test_the_answering_call_reuses_the_stop_check_of_the_same_snapshot():
    calls = CallCounter()
    model = _Model()
    stopping, answering = CountingReasoner(model, calls, "stopping"), CountingReasoner(model, calls, "answering")
    first = stopping.assess([_req()])
    assert answering.assess([_req()]) == first and model.asked == [["q1"]]
    assert calls.counts() == {"assess:stopping": 1, "assessed:stopping": 1, "reused:answering": 1}


def test_another_version_question_or_model_is_asked_again():
    calls = CallCounter()
    model, other = _Model(), _Model("other")
    a = CountingReasoner(model, calls, "stopping")
    a.assess([_req()])
    CountingReasoner(model, calls, "answering").assess([_req(version=4)])  # memory changed
    CountingReasoner(model, calls, "answering").assess([_req(version=3)])  # older than the newest kept
    CountingReasoner(other, calls, "answering").assess([_req(version=4)])  # another model
    assert model.asked == [["q1"], ["q1"], ["q1"]] and other.asked == [["q1"]]
    assert "reused:answering" not in calls.counts()


def test_a_batch_asks_only_for_what_it_cannot_reuse_and_keeps_the_order():
    calls = CallCounter()
    model = _Model()
    CountingReasoner(model, calls, "stopping").assess([_req("q2")])
    got = CountingReasoner(model, calls, "finishing").assess([_req("q1"), _req("q2"), _req("q3")])
    assert model.asked == [["q2"], ["q1", "q3"]]
    assert [a.reason for a in got] == ["m:q1", "m:q2", "m:q3"]
    assert calls.counts()["reused:finishing"] == 1 and calls.counts()["assessed:finishing"] == 2


def test_symbolic_reasoners_always_compute():
    calls = CallCounter()
    reqs = sample_requests()
    r = CountingReasoner(SymbolicReasoner(), calls, "stopping")
    r.assess(reqs)
    r.assess(reqs)
    assert calls.counts()["assess:stopping"] == 2 and not any(k.startswith("reused") for k in calls.counts())
