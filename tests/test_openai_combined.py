"""Combined requests on an OpenAI-compatible model (``schemas.COMBINED_PARTS``): one ``understand``
request for a question's parse, urgency and dependencies, one ``stop_recheck`` request for a stop check
and the Finishing Module's re-check, against a loopback chat-completions server (pytest-httpserver).

A delegating server must give what the separate roles give; a reply part that breaks its role's rules
falls back alone, without a retry, and the call's record names the part; a reply that is unusable as a
whole is retried and then every part falls back. Roles on different models keep their own requests.
"""

from __future__ import annotations

import json

import pytest

pytest.importorskip("openai")
pytest.importorskip("pytest_httpserver")

from werkzeug import Request, Response

from coneqsa.config.models import CircuitSettings, ConeqsaConfig, RoleSettings
from coneqsa.dataset.generator import generate_dataset
from coneqsa.reasoning.checker import check_reasoner, sample_requests
from coneqsa.reasoning.dependencies import infer_dependencies
from coneqsa.reasoning.openai.backends import REASONING_ROLES, ModelBackends
from coneqsa.reasoning.openai.breaker import CIRCUIT_OPEN
from coneqsa.reasoning.openai.caller import CallSink
from coneqsa.reasoning.openai.testing import completion, server_reasoner, symbolic_completion
from coneqsa.reasoning.parsing import Parser
from coneqsa.reasoning.port import Assessment
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.reasoning.urgency import UrgencyClassifier

PATH = "/v1/chat/completions"


def _config(url: str, roles=REASONING_ROLES, *, other: tuple[str, ...] = (), max_retries: int = 2) -> ConeqsaConfig:
    """Every role of ``roles`` on one model, those of ``other`` on another model of the same server."""
    def rs(model: str) -> RoleSettings:
        return RoleSettings(backend="openai", base_url=url, model=model, max_retries=max_retries)
    return ConeqsaConfig(roles={r: rs("other-model" if r in other else "test-model") for r in roles})


def _models(cfg: ConeqsaConfig) -> ModelBackends:
    return ModelBackends(cfg, sleep=lambda s: None)


def _delegate(request: Request) -> Response:
    return Response(json.dumps(symbolic_completion(request.get_json())), content_type="application/json")


def _edited(edit):
    """A handler that answers as the symbolic reasoner, with ``edit`` applied to the reply's JSON."""
    def handler(request: Request) -> Response:
        body = request.get_json()
        reply = json.loads(symbolic_completion(body)["choices"][0]["message"]["content"])
        return Response(json.dumps(completion(json.dumps(edit(reply)), body)), content_type="application/json")
    return handler


class _Fixed:
    """An urgency estimator that always says ``value`` (so a fallback to it is visible)."""

    def __init__(self, value: float) -> None:
        self.value = value

    def estimate(self, text: str) -> float:
        return self.value


# ------------------------------------------------------------------------------------- understand
def _sample():
    """Two scenarios of the default test split; in test-005 the Parser reads that a question needs another's
    answer (test-004 did in the world of the 63-category catalog)."""
    return generate_dataset("test", 6, 0).scenarios[4:]


def _understood(models: ModelBackends, sink: CallSink, urgency_fallback=None):
    """Each scenario's questions read in order through ``understand``, with their dependencies."""
    classifier = UrgencyClassifier.from_examples()
    est = models.urgency(sink, urgency_fallback or classifier)
    parser = models.parser(sink, Parser(classifier), est)
    assert parser is not None and parser.combined is not None
    out = []
    for sc in _sample():
        history = []
        for q in sc.questions:
            p, deps = parser.understand(q.id, q.text, q.choices, history)
            out.append((p, deps))
            history.append((q.id, p))
    return out


def _separately():
    symbolic = Parser(UrgencyClassifier.from_examples())
    out = []
    for sc in _sample():
        history = []
        for q in sc.questions:
            p = symbolic.parse(q.text, q.choices)
            out.append((p, infer_dependencies((q.id, p), history)))
            history.append((q.id, p))
    return out


def test_one_understand_request_reads_a_question_and_its_dependencies_as_the_separate_roles(httpserver):
    httpserver.expect_request(PATH, method="POST").respond_with_handler(_delegate)
    sink = CallSink()
    got = _understood(_models(_config(httpserver.url_for("/v1"))), sink)
    assert got == _separately()
    assert any(deps for _, deps in got), "the sample must hold a dependency"
    records = sink.drain()
    assert len(httpserver.log) == len(records) == len(got)  # one request per question, not three
    assert {r["role"] for r in records} == {"understand"} and not any(r["fallback"] for r in records)
    schema = httpserver.log[0][0].get_json()["response_format"]["json_schema"]
    assert schema["strict"] is True and set(schema["schema"]["required"]) == {"parse", "urgency", "dependencies"}


def test_an_off_schema_urgency_part_falls_back_alone_and_the_log_says_so(httpserver):
    httpserver.expect_request(PATH).respond_with_handler(_edited(lambda r: {**r, "urgency": {"urgency": 7.0}}))
    sink = CallSink()
    got = _understood(_models(_config(httpserver.url_for("/v1"))), sink, _Fixed(0.123))
    want = _separately()
    assert all(p.urgency == 0.123 for p, _ in got)  # the urgency estimator's own fallback
    assert [(p.kind, p.targets, p.object, p.room, deps) for p, deps in got] == \
        [(p.kind, p.targets, p.object, p.room, deps) for p, deps in want]  # parse and dependencies kept
    records = sink.drain()
    assert all(r["fallback"] == "urgency:off-schema" and r["faults"] == ("urgency:off-schema",)
               and r["attempts"] == 1 for r in records)  # a part's fault is not retried
    assert sink.counts["model_fallbacks"] == len(records) == len(httpserver.log)


def test_dependencies_naming_an_unknown_question_fall_back_to_the_rule(httpserver):
    httpserver.expect_request(PATH).respond_with_handler(
        _edited(lambda r: {**r, "dependencies": {"depends_on": ["nobody"]}}))
    sink = CallSink()
    got = _understood(_models(_config(httpserver.url_for("/v1"))), sink)
    assert got == _separately()  # the offline rule gives the same links
    assert {r["fallback"] for r in sink.drain()} == {"dependencies:invalid-option"}


def test_a_malformed_combined_reply_is_retried_then_every_part_falls_back(httpserver):
    httpserver.expect_request(PATH).respond_with_json(completion("Sure! The kind is existence."))
    sink = CallSink()
    got = _understood(_models(_config(httpserver.url_for("/v1"), max_retries=1)), sink)
    assert got == _separately()  # symbolic parse, the classifier, the rule
    records = sink.drain()
    failures = CircuitSettings().failures  # then the server's circuit is open: garbage counts as no reply
    tried, refused = records[:failures], records[failures:]
    assert all(r["faults"] == ("malformed", "malformed") and r["fallback"] == "malformed" for r in tried)
    assert refused and all(r["fallback"] == CIRCUIT_OPEN for r in refused)
    assert len(httpserver.log) == 2 * failures


# ----------------------------------------------------------------------------------- stop_recheck
class _Marked(SymbolicReasoner):
    """The symbolic fallback, with its assessments marked so that a fallback is visible."""

    def assess(self, requests):
        return [Assessment(a.letter, a.confidence, "fallback") for a in super().assess(requests)]


def _stop_reasoner(url: str, sink: CallSink, **kw):
    r = _models(_config(url, **kw)).reasoner("stopping", sink, fallback=_Marked())
    assert r is not None
    return r


def test_one_stop_recheck_request_assesses_the_explored_and_the_waiting_questions(httpserver):
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    sink = CallSink()
    reqs = sample_requests()
    stop, pre = _stop_reasoner(httpserver.url_for("/v1"), sink).assess_with_recheck(reqs[0], reqs[1:])
    want = server_reasoner().assess(reqs)
    assert [(a.letter, a.confidence) for a in [stop, *pre]] == [(a.letter, a.confidence) for a in want]
    (record,) = sink.drain()
    assert record["role"] == "stop_recheck" and record["items"] == len(reqs) and record["fallback"] is None
    assert len(httpserver.log) == 1


def test_an_off_schema_finishing_part_leaves_the_stop_check_and_sends_nothing_to_carry(httpserver):
    def shuffled(reply):
        return {**reply, "finishing": {"answers": reply["finishing"]["answers"][::-1]}}

    httpserver.expect_request(PATH).respond_with_handler(_edited(shuffled))
    sink = CallSink()
    reqs = sample_requests()
    stop, pre = _stop_reasoner(httpserver.url_for("/v1"), sink).assess_with_recheck(reqs[0], reqs[1:])
    assert pre is None and stop.reason != "fallback"
    (record,) = sink.drain()
    assert record["fallback"] == "finishing:off-schema" and record["attempts"] == 1


def test_an_invalid_stopping_part_falls_back_to_the_symbolic_reasoner_and_keeps_the_recheck(httpserver):
    def padding(reply):
        (a,) = reply["stopping"]["answers"]
        return {**reply, "stopping": {"answers": [{**a, "letter": "D"}]}}

    reqs = sample_requests()
    own = next(r for r in reqs if r.question.choices[3].startswith("("))  # a padded yes/no question
    waiting = [r for r in reqs if r is not own]
    httpserver.expect_request(PATH).respond_with_handler(_edited(padding))
    sink = CallSink()
    stop, pre = _stop_reasoner(httpserver.url_for("/v1"), sink).assess_with_recheck(own, waiting)
    assert stop.reason == "fallback" and pre is not None and len(pre) == len(waiting)
    assert sink.drain()[0]["fallback"] == "stopping:invalid-option"


def test_roles_on_different_models_keep_their_own_requests(httpserver):
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    url = httpserver.url_for("/v1")
    models = _models(_config(url, other=("dependencies", "finishing")))
    sink = CallSink()
    classifier = UrgencyClassifier.from_examples()
    assert models.parser(sink, Parser(classifier), models.urgency(sink, classifier)).combined is None
    stopping = models.reasoner("stopping", sink)
    assert stopping.recheck is None
    reqs = sample_requests()
    _, pre = stopping.assess_with_recheck(reqs[0], reqs[1:])
    assert pre is None and [r["role"] for r in sink.drain()] == ["stopping"]
    assert _models(_config(url)).reasoner("finishing", sink).recheck is None  # only the Stopping Module's


def test_check_reasoner_passes_the_stopping_reasoner_that_carries_the_recheck(httpserver):
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    r = _stop_reasoner(httpserver.url_for("/v1"), CallSink())
    assert r.recheck is not None
    check_reasoner(r)
