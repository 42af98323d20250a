"""The circuit breaker of a model server: a dead server costs a bounded number of requests per run,
calls while it is open fall back at once (``circuit-open``), and a probe closes it when the server is back.

The state machine is tested on its own with a hand-driven clock, then against a real loopback server
(pytest-httpserver) through whole episodes. Request counts are asserted, never wall-clock time.
"""

from __future__ import annotations

import json

import pytest

pytest.importorskip("openai")
pytest.importorskip("pytest_httpserver")

from werkzeug import Request, Response

from coneqsa.config.loader import ConfigError, parse_config
from coneqsa.config.models import CircuitSettings, ConeqsaConfig, RoleSettings
from coneqsa.dataset.schema import LETTERS
from coneqsa.methods import method
from coneqsa.reasoning.openai.backends import REASONING_ROLES, ModelBackends
from coneqsa.reasoning.openai.breaker import CIRCUIT_OPEN, CircuitBreaker
from coneqsa.reasoning.openai.testing import symbolic_completion
from coneqsa.runtime.embedded import Toolkit, run_scenario

PATH = "/v1/chat/completions"


class _Clock:
    """A clock that moves only when told to (or by ``tick`` per reading)."""

    def __init__(self, tick: float = 0.0) -> None:
        self.now, self.tick = 0.0, tick

    def __call__(self) -> float:
        self.now += self.tick
        return self.now


def _run(scenario, url: str, clock, *, breaker: CircuitSettings | None = None, roles=REASONING_ROLES):
    rs = RoleSettings(backend="openai", base_url=url, model="test-model")  # default max_retries = 3
    cfg = ConeqsaConfig(roles={r: rs for r in roles}, circuit_breaker=breaker or CircuitSettings())
    models = ModelBackends(cfg, sleep=lambda s: None, clock=clock)
    return run_scenario(scenario, method("coneqsa"), toolkit=Toolkit(models=models))


def _calls(result):
    return [e for e in result.events if e.type == "model_call"]


def _answers(result):
    return [(e.qid, e.answer) for e in result.events if e.type == "answered"]


def _all_answered(result, scenario) -> None:
    answered = sorted(e.qid for e in result.events if e.type == "answered")
    assert answered == sorted(q.id for q in scenario.questions)
    assert all(e.answer in LETTERS for e in result.events if e.type == "answered")


def test_the_breaker_opens_after_k_failures_probes_once_and_closes_on_a_reply():
    clock = _Clock()
    b = CircuitBreaker(failures=3, cooldown_s=10.0, clock=clock)
    for _ in range(2):
        assert b.permit() == "call"
        b.record("call", ok=False)
    assert not b.is_open
    b.record(b.permit(), ok=False)
    assert b.is_open and b.permit() == "refuse"
    clock.now += 9.9
    assert b.permit() == "refuse"
    clock.now += 0.2
    assert b.permit() == "probe"
    assert b.permit() == "refuse"  # one probe at a time
    b.record("probe", ok=False)  # still dead: another whole cool-down
    assert b.is_open and b.permit() == "refuse"
    clock.now += 10.0
    assert b.permit() == "probe"
    b.record("probe", ok=True)
    assert not b.is_open and b.permit() == "call"
    b.record("call", ok=True)
    b.record(b.permit(), ok=False)
    assert not b.is_open  # the count of consecutive failures restarted at the reply


def test_a_rate_limit_the_call_could_not_wait_out_opens_the_circuit_at_once():
    clock = _Clock()
    b = CircuitBreaker(failures=3, cooldown_s=10.0, clock=clock)
    b.record(b.permit(), ok=False, rate_limited=True)
    assert b.is_open and b.permit() == "refuse"
    clock.now += 10.0
    assert b.permit() == "probe"
    b.record("probe", ok=True)
    assert not b.is_open


def test_a_disabled_breaker_always_calls():
    b = CircuitBreaker(failures=1, cooldown_s=1.0, enabled=False)
    for _ in range(5):
        b.record(b.permit(), ok=False)
    assert b.permit() == "call" and not b.is_open


def test_an_always_failing_server_costs_a_bounded_number_of_requests(httpserver, scenario, embedded):
    httpserver.expect_request(PATH).respond_with_json({"error": {"message": "down"}}, status=500)
    got = _run(scenario, httpserver.url_for("/v1"), _Clock())  # the cool-down never ends
    _all_answered(got, scenario)
    assert _answers(got) == _answers(embedded)  # every call answered by the symbolic fallback
    calls = _calls(got)
    failures, retries = CircuitSettings().failures, RoleSettings().max_retries
    # K calls tried with all their retries, then the circuit is open for the rest of the episode
    assert len(httpserver.log) == failures * (retries + 1) == got.model_calls["model_requests"]
    assert len(calls) > 10 * failures
    assert [c.fallback for c in calls[:failures]] == ["500"] * failures
    assert all(c.fallback == CIRCUIT_OPEN and c.attempts == 0 and c.faults == (CIRCUIT_OPEN,)
               for c in calls[failures:])
    assert got.model_calls["model_circuit_open"] == len(calls) - failures


@pytest.mark.slow
def test_the_circuit_closes_again_when_the_server_recovers(httpserver, scenario, embedded):
    failures, retries = CircuitSettings().failures, RoleSettings().max_retries
    for _ in range(failures * (retries + 1)):
        httpserver.expect_oneshot_request(PATH).respond_with_json({"error": {"message": "down"}}, status=500)

    def delegate(request: Request) -> Response:
        return Response(json.dumps(symbolic_completion(request.get_json())), content_type="application/json")

    httpserver.expect_request(PATH).respond_with_handler(delegate)
    # each reading of the clock moves it 1 s: a 5 s cool-down ends after a few refused calls. (Urgency
    # stays symbolic: its requests go out beside the parse requests, and a call refused while the
    # probe is in flight could be logged after the probe.)
    roles = tuple(r for r in REASONING_ROLES if r != "urgency")
    got = _run(scenario, httpserver.url_for("/v1"), _Clock(tick=1.0),
               breaker=CircuitSettings(failures=failures, cooldown_s=5.0), roles=roles)
    _all_answered(got, scenario)
    assert _answers(got) == _answers(embedded)
    calls = _calls(got)
    reasons = [c.fallback for c in calls]
    assert reasons[:failures] == ["500"] * failures
    first_ok = reasons.index(None)
    assert set(reasons[failures:first_ok]) == {CIRCUIT_OPEN}  # refused during the cool-down
    assert calls[first_ok].attempts == 1  # the probe: one request, no retries
    assert all(r is None for r in reasons[first_ok:])  # closed again: every later call reached the server
    refused = first_ok - failures
    assert len(httpserver.log) == failures * (retries + 1) + len(calls) - failures - refused


def test_breaker_settings_are_validated_by_name(tmp_path):
    with pytest.raises(ConfigError) as err:
        parse_config({"circuit_breaker": {"failures": 0, "cooldown_s": -1, "open": True}}, base_dir=tmp_path)
    fields = {p.field for p in err.value.problems}
    assert fields == {"circuit_breaker.failures", "circuit_breaker.cooldown_s", "circuit_breaker.open"}
    cfg = parse_config({"circuit_breaker": {"failures": 5, "cooldown_s": 2.5}}, base_dir=tmp_path)
    assert cfg.circuit_breaker == CircuitSettings(failures=5, cooldown_s=2.5)
    assert parse_config({}, base_dir=tmp_path).circuit_breaker == CircuitSettings()
