"""Assessments reused on the same model (``runtime.calls``, ``modules/answering.py``): a module does not ask
again about a snapshot it has assessed, and the Answering Module answers with the assessment the Stopping or
Finishing Module carries in ``AnswerRequested`` when it gets the same snapshot from the same model."""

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


def test_a_module_does_not_ask_its_model_twice_about_the_same_snapshot():
    calls = CallCounter()
    model = _Model()
    finishing = CountingReasoner(model, calls, "finishing")
    first = finishing.assess([_req()])
    assert finishing.assess([_req()]) == first and model.asked == [["q1"]]
    assert calls.counts() == {"assess:finishing": 1, "assessed:finishing": 1, "reused:finishing": 1}


def test_another_version_question_or_module_is_asked_again():
    """A module's memory of its assessments is its own: another module on the same model asks again (an
    assessment crosses modules in a message only, so that services make the same calls)."""
    calls = CallCounter()
    model = _Model()
    a = CountingReasoner(model, calls, "stopping")
    a.assess([_req()])
    a.assess([_req(version=4)])  # memory changed
    a.assess([_req(version=3)])  # older than the newest kept
    CountingReasoner(model, calls, "answering").assess([_req(version=4)])  # another module
    assert model.asked == [["q1"], ["q1"], ["q1"], ["q1"]]
    assert not any(k.startswith("reused") for k in calls.counts())


def test_a_batch_asks_only_for_what_it_cannot_reuse_and_keeps_the_order():
    calls = CallCounter()
    model = _Model()
    finishing = CountingReasoner(model, calls, "finishing")
    finishing.assess([_req("q2")])
    got = finishing.assess([_req("q1"), _req("q2"), _req("q3")])
    assert model.asked == [["q2"], ["q1", "q3"]]
    assert [a.reason for a in got] == ["m:q1", "m:q2", "m:q3"]
    assert calls.counts()["reused:finishing"] == 1 and calls.counts()["assessed:finishing"] == 3


def _answer(answering_model: object, sender_model: object, *, version: int = 3) -> tuple[list, CallCounter]:
    """The Stopping Module's assessment of a snapshot, carried to an Answering Module that gets ``version``."""
    from coneqsa.modules.answering import AnsweringModule, carried_assessment
    from coneqsa.protocol.messages import AnswerRequested, EvidenceProvided, QuestionParsed

    calls = CallCounter()
    sender = CountingReasoner(sender_model, calls, "stopping")
    req = _req()
    a = sender.assess([req])[0]
    mod = AnsweringModule(CountingReasoner(answering_model, calls, "answering"))
    q = req.question
    mod.handle(QuestionParsed(t=0.0, qid="q1", text=q.text, choices=q.choices, urgency=0.5, scope="local",
                              kind=q.kind, targets=(), grounded=True, id="e#1"))
    mod.handle(AnswerRequested(t=1.0, qid="q1", confidence=a.confidence, used_steps=2,
                               **carried_assessment(sender, a, req.evidence), id="e#2"))
    out = mod.handle(EvidenceProvided(t=1.0, to="answering", purpose="answer:q1",
                                      snapshots=(EvidenceSnapshot(qid="q1", memory_version=version),), id="e#3"))
    return out, calls


def test_the_answering_module_answers_with_the_carried_assessment_of_the_same_snapshot_and_model():
    model = _Model()
    out, calls = _answer(model, model)
    assert [m.answer for m in out] == ["A"] and model.asked == [["q1"]]
    assert calls.counts()["reused:answering"] == 1 and "assess:answering" not in calls.counts()


def test_the_answering_module_asks_again_on_another_snapshot_or_model():
    model = _Model()
    _, calls = _answer(model, model, version=4)  # memory changed between the stop check and the answer
    assert model.asked == [["q1"], ["q1"]] and calls.counts()["assess:answering"] == 1
    other = _Model("other")
    _, calls = _answer(other, model)
    assert other.asked == [["q1"]] and "reused:answering" not in calls.counts()


def test_symbolic_reasoners_always_compute():
    calls = CallCounter()
    reqs = sample_requests()
    r = CountingReasoner(SymbolicReasoner(), calls, "stopping")
    r.assess(reqs)
    r.assess(reqs)
    assert calls.counts()["assess:stopping"] == 2 and not any(k.startswith("reused") for k in calls.counts())


# ------------------------------------------------------------ the Stopping Module carries the re-check
def _parsed(qid: str, i: int):
    from coneqsa.protocol.messages import QuestionParsed

    return QuestionParsed(t=0.0, qid=qid, text="Is the stove on?", choices=("Yes", "No", "-", "-"), urgency=0.5,
                          scope="local", kind="state", targets=(), grounded=True, id=f"e#p{i}")


def _pool_with_q1_explored(mod) -> None:
    from coneqsa.protocol.messages import PoolEntry, PoolUpdated, Selected

    for i, qid in enumerate(("q1", "q2")):
        mod.handle(_parsed(qid, i))
    entries = tuple(PoolEntry(qid=q, priority=1.0, status="ready", arrival_t=0.0) for q in ("q1", "q2"))
    mod.handle(PoolUpdated(t=0.0, entries=entries, id="e#pool"))
    mod.handle(Selected(t=0.0, qid="q1", id="e#sel"))


def _recheck(carried_by: str, carried_version: int, version: int = 3):
    """A Finishing Module on model "m" that got a ``Prechecked`` of q2 (made on ``carried_version``) and then
    re-checks q2 on a snapshot of ``version``."""
    from coneqsa.modules.answering import snapshot_digest
    from coneqsa.modules.finishing import FinishingModule
    from coneqsa.protocol.messages import EvidenceProvided, MemoryChanged, Prechecked, PrecheckItem

    calls, model = CallCounter(), _Model()
    mod = FinishingModule(CountingReasoner(model, calls, "finishing"))
    _pool_with_q1_explored(mod)
    made_on = EvidenceSnapshot(qid="q2", memory_version=carried_version)
    mod.handle(Prechecked(t=1.0, assessed_by=carried_by, items=(PrecheckItem(
        qid="q2", snapshot=snapshot_digest(made_on), letter="B", confidence=0.9, reason="carried"),), id="e#pre"))
    (ask,) = mod.handle(MemoryChanged(t=1.0, version=version, id="e#mem"))
    assert [q.qid for q in ask.questions] == ["q2"]  # the explored question is not re-checked
    out = mod.handle(EvidenceProvided(t=1.0, to="finishing", purpose=ask.purpose,
                                      snapshots=(EvidenceSnapshot(qid="q2", memory_version=version),), id="e#ev"))
    return out, model, calls


def test_the_finishing_module_rechecks_with_a_carried_assessment_of_the_same_snapshot_and_model():
    out, model, calls = _recheck("m", 3)
    assert model.asked == [] and calls.counts()["reused:finishing"] == 1
    assert [(m.type, m.letter) for m in out if m.type == "answer_requested"] == [("answer_requested", "B")]


def test_the_finishing_module_asks_again_on_another_snapshot_or_model():
    for by, version in (("m", 2), ("other", 3)):
        _, model, calls = _recheck(by, version)
        assert model.asked == [["q2"]] and "reused:finishing" not in calls.counts()


class _RecheckModel(_Model):
    """A model that can also assess the Finishing Module's waiting questions in a stop check."""

    recheck = True

    def assess_with_recheck(self, own, waiting):
        got = self.assess([own, *waiting])
        return got[0], got[1:]


def _stop(reasoner_model, recheck_waiting: bool):
    from coneqsa.modules.stopping import StoppingModule
    from coneqsa.protocol.messages import EvidenceProvided, StopRequested

    calls = CallCounter()
    mod = StoppingModule(CountingReasoner(reasoner_model, calls, "stopping"), recheck_waiting=recheck_waiting)
    _pool_with_q1_explored(mod)
    (ask,) = mod.handle(StopRequested(t=1.0, qid="q1", used_steps=1, max_steps=10, id="e#stop"))
    snaps = tuple(EvidenceSnapshot(qid=q.qid, memory_version=3) for q in ask.questions)
    out = mod.handle(EvidenceProvided(t=1.0, to="stopping", purpose=ask.purpose, snapshots=snaps, id="e#ev"))
    return ask, out, calls


def test_a_stop_check_on_a_shared_model_carries_the_recheck_of_the_waiting_questions():
    from coneqsa.modules.answering import snapshot_digest

    model = _RecheckModel()
    ask, out, calls = _stop(model, True)
    assert [q.qid for q in ask.questions] == ["q1", "q2"] and model.asked == [["q1", "q2"]]
    (pre,) = [m for m in out if m.type == "prechecked"]
    assert pre.assessed_by == "m" and [i.qid for i in pre.items] == ["q2"]
    assert pre.items[0].snapshot == snapshot_digest(EvidenceSnapshot(qid="q2", memory_version=3))
    assert calls.counts()["assess:stopping"] == 1 and calls.counts()["assessed:recheck_in_stop"] == 1


def test_a_stop_check_asks_about_its_question_alone_without_finishing_or_a_shared_model():
    for model, recheck_waiting in ((_RecheckModel(), False), (_Model(), True)):
        ask, out, _ = _stop(model, recheck_waiting)
        assert [q.qid for q in ask.questions] == ["q1"] and model.asked == [["q1"]]
        assert not any(m.type == "prechecked" for m in out)
