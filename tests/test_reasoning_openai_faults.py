"""Model servers that answer, but badly: a body that is not JSON, garbage content, rate limiting.

Each fault must end in the documented way (retries, then the symbolic fallback; the circuit breaker
opening on a server that only answers garbage; Retry-After waited out within its bound), never in an
exception out of the run. A real loopback server (pytest-httpserver) and the real ``openai`` client;
the waits go through an injected sleep and the breaker's clock is a hand-driven one, so no test
depends on wall-clock time.
"""

from __future__ import annotations

import json

import pytest

pytest.importorskip("openai")
pytest.importorskip("pytest_httpserver")

from werkzeug import Request, Response

from coneqsa.config.models import CircuitSettings, ConeqsaConfig, RoleSettings
from coneqsa.methods import method
from coneqsa.reasoning.openai.backends import REASONING_ROLES, ModelBackends
from coneqsa.reasoning.openai.breaker import CIRCUIT_OPEN
from coneqsa.reasoning.openai.testing import GARBAGE, garbage_completion, symbolic_completion
from coneqsa.runtime.embedded import Toolkit, run_scenario

PATH = "/v1/chat/completions"
ASSESS_ROLES = ("finishing", "stopping", "answering")


class _Sleeps(list):
    def __call__(self, s: float) -> None:
        self.append(s)


def _delegate(request: Request) -> Response:
    return Response(json.dumps(symbolic_completion(request.get_json())), content_type="application/json")


def _run(scenario, url: str, *, roles=("answering",), max_retries: int = 2, failures: int = 3,
         max_retry_after_s: float = 5.0, sleeps: _Sleeps | None = None):
    rs = RoleSettings(backend="openai", base_url=url, model="test-model", max_retries=max_retries,
                      max_retry_after_s=max_retry_after_s)
    cfg = ConeqsaConfig(roles={r: rs for r in roles}, circuit_breaker=CircuitSettings(failures=failures))
    models = ModelBackends(cfg, sleep=sleeps if sleeps is not None else _Sleeps(), clock=lambda: 0.0)
    return run_scenario(scenario, method("coneqsa"), toolkit=Toolkit(models=models))


def _calls(result):
    return [e for e in result.events if e.type == "model_call"]


def _answers(result):
    return [(e.qid, e.answer) for e in result.events if e.type == "answered"]


_DEEP = "[" * 100_000 + "]" * 100_000


@pytest.mark.parametrize(("content_type", "body"), [
    ("application/json", b"<html><body><h1>502 Bad Gateway</h1></body></html>"),  # was: JSONDecodeError
    ("text/html", b"<html><body><h1>502 Bad Gateway</h1></body></html>"),
    ("application/json", b"\xff\xfe\x00garbage"),  # not UTF-8
    ("application/json", _DEEP.encode()),  # nested past the decoder's recursion limit
    ("application/json", b'{"choices": [1]}'),  # JSON, but not a chat completion
    ("application/json", b'{"choices": [{"message": null}], "usage": {"prompt_tokens": "many"}}'),
], ids=["html-as-json", "text-html", "not-utf8", "too-deep", "choices-of-numbers", "no-message"])
def test_a_body_that_is_not_a_chat_completion_is_retried_then_falls_back(httpserver, scenario, embedded,
                                                                         content_type, body):
    for _ in range(3):
        httpserver.expect_oneshot_request(PATH).respond_with_data(body, content_type=content_type)
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    got = _run(scenario, httpserver.url_for("/v1"), max_retries=2)
    first, *rest = _calls(got)
    assert first.faults == ("malformed",) * 3 and first.attempts == 3 and first.fallback == "malformed"
    assert all(c.fallback is None for c in rest)
    assert _answers(got) == _answers(embedded)  # the symbolic fallback answered that call


@pytest.mark.parametrize("kind", sorted(GARBAGE))
def test_a_server_answering_garbage_opens_the_circuit(httpserver, scenario, embedded, kind):
    httpserver.expect_request(PATH).respond_with_handler(
        lambda request: Response(json.dumps(garbage_completion(request.get_json(), kind)),
                                 content_type="application/json"))
    roles = ASSESS_ROLES if kind == "letter" else REASONING_ROLES
    failures, retries = 3, 2
    sleeps = _Sleeps()
    got = _run(scenario, httpserver.url_for("/v1"), roles=roles, max_retries=retries, failures=failures,
               sleeps=sleeps)
    assert _answers(got) == _answers(embedded)
    assert sleeps == []  # a reply that arrived is asked again at once: waiting would not mend it
    calls = _calls(got)
    assert len(calls) > 10 * failures
    # K calls tried with all their retries; then the circuit stays open (the clock never moves)
    assert len(httpserver.log) == failures * (retries + 1) == got.model_calls["model_requests"]
    tried, refused = calls[:failures], calls[failures:]
    expected = {GARBAGE[kind], "off-schema"} if kind == "letter" else {GARBAGE[kind]}
    assert all(c.attempts == retries + 1 and set(c.faults) <= expected and c.fallback in expected for c in tried)
    if kind == "letter":
        assert any("invalid-option" in c.faults for c in tried)
    assert all(c.fallback == CIRCUIT_OPEN and c.attempts == 0 for c in refused)


def _rate_limited(httpserver, times: int, retry_after: str) -> None:
    for _ in range(times):
        httpserver.expect_oneshot_request(PATH).respond_with_json(
            {"error": {"message": "rate limited"}}, status=429, headers={"Retry-After": retry_after})
    httpserver.expect_request(PATH).respond_with_handler(_delegate)


def test_a_429_with_retry_after_is_waited_out_without_spending_a_retry_or_opening(httpserver, scenario, embedded):
    _rate_limited(httpserver, 2, "2")
    sleeps = _Sleeps()
    # no retries, and a breaker that opens on the first failed call: only waiting can save the call
    got = _run(scenario, httpserver.url_for("/v1"), max_retries=0, failures=1, sleeps=sleeps)
    first, *rest = _calls(got)
    assert first.faults == ("429",) * 2 and first.attempts == 3 and first.fallback is None
    assert sleeps == [2.0, 2.0]  # 4 s of the default 5
    assert all(c.fallback is None and c.attempts == 1 for c in rest)  # never opened
    assert _answers(got) == _answers(embedded)


def test_an_absurd_retry_after_is_not_waited_for_and_opens_the_circuit(httpserver, scenario, embedded):
    httpserver.expect_request(PATH).respond_with_json({"error": {"message": "come back tomorrow"}}, status=429,
                                                      headers={"Retry-After": "86400"})
    sleeps = _Sleeps()
    got = _run(scenario, httpserver.url_for("/v1"), max_retries=3, failures=3, sleeps=sleeps)
    assert sleeps == []  # nothing waited, let alone a day
    first, *rest = _calls(got)
    assert first.fallback == "429" and first.attempts == 1
    # the server asked not to be called for now: the circuit opens at once, not after 3 such calls
    assert rest and {c.fallback for c in rest} == {CIRCUIT_OPEN}
    assert len(httpserver.log) == 1
    assert _answers(got) == _answers(embedded)


def test_rate_limit_waits_stop_at_the_bound(httpserver, scenario, embedded):
    httpserver.expect_request(PATH).respond_with_json({"error": {"message": "rate limited"}}, status=429,
                                                      headers={"Retry-After": "3"})
    sleeps = _Sleeps()
    got = _run(scenario, httpserver.url_for("/v1"), max_retries=5, max_retry_after_s=7.0, sleeps=sleeps)
    first, *rest = _calls(got)
    # the call waits 3 s twice (6 of its 7 s); a third wait would pass the bound: it falls back, and the
    # circuit opens (a rate limit it cannot wait out), its retries unspent
    assert first.attempts == 3 and first.faults == ("429",) * 3 and first.fallback == "429"
    assert sleeps == [3.0, 3.0]
    assert rest and {c.fallback for c in rest} == {CIRCUIT_OPEN}
    assert _answers(got) == _answers(embedded)
