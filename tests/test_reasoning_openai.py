"""The OpenAI-compatible reasoning backend against a real loopback HTTP server (pytest-httpserver)
speaking chat completions: scripted faults, the symbolic fallback, the cache, and delegation.

The server answers by decoding the request's data block and running the symbolic reasoner on it
(``coneqsa.reasoning.openai.testing``), so a backend that loses nothing on the way must give the
embedded run's answers. The ``openai`` client itself is never mocked.
"""

from __future__ import annotations

import json
import time

import pytest

pytest.importorskip("openai")
pytest_httpserver = pytest.importorskip("pytest_httpserver")

from werkzeug import Request, Response  # noqa: E402

from coneqsa.config.models import CacheSettings, ConeqsaConfig, RoleSettings  # noqa: E402
from coneqsa.dataset.generator import generate_dataset  # noqa: E402
from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS  # noqa: E402
from coneqsa.methods import method  # noqa: E402
from coneqsa.protocol import to_line  # noqa: E402
from coneqsa.reasoning.checker import check_reasoner  # noqa: E402
from coneqsa.reasoning.openai.backends import REASONING_ROLES, ModelBackends  # noqa: E402
from coneqsa.reasoning.openai.caller import CallSink  # noqa: E402
from coneqsa.reasoning.openai.render import data_block  # noqa: E402
from coneqsa.reasoning.openai.testing import (  # noqa: E402
    completion,
    request_text,
    server_reasoner,
    symbolic_completion,
)
from coneqsa.runtime.embedded import Toolkit, run_scenario  # noqa: E402

PATH = "/v1/chat/completions"
SECRET = "sk-test-SECRET-0123456789"


def _delegate(request: Request) -> Response:
    return Response(json.dumps(symbolic_completion(request.get_json())), content_type="application/json")


def _config(url: str, roles=("answering",), *, max_retries: int = 2, timeout_s: float = 10.0,
            cache: CacheSettings | None = None) -> ConeqsaConfig:
    rs = RoleSettings(backend="openai", base_url=url, model="test-model", api_key_env="CONEQSA_TEST_KEY",
                      max_retries=max_retries, timeout_s=timeout_s)
    return ConeqsaConfig(roles={r: rs for r in roles}, cache=cache or CacheSettings())


class _Sleeps(list):
    def __call__(self, s: float) -> None:
        self.append(s)


def _run(scenario, cfg: ConeqsaConfig, sleeps: _Sleeps | None = None, name: str = "coneqsa"):
    models = ModelBackends(cfg, sleep=sleeps if sleeps is not None else _Sleeps(),
                           environ={"CONEQSA_TEST_KEY": SECRET})
    return run_scenario(scenario, method(name), toolkit=Toolkit(models=models))


def _answers(result):
    return [(e.qid, e.answer) for e in result.events if e.type == "answered"]


def _calls(result, role: str | None = None):
    return [e for e in result.events if e.type == "model_call" and (role is None or e.role == role)]


def _complete(result, scenario) -> None:
    """Every question answered exactly once, with a valid option, and no key in the log."""
    answered = [e for e in result.events if e.type == "answered"]
    assert sorted(e.qid for e in answered) == sorted(q.id for q in scenario.questions)
    by_id = {q.id: q for q in scenario.questions}
    for e in answered:
        assert by_id[e.qid].choices[LETTERS.index(e.answer)].strip() != DUMMY_CHOICE
    assert not any(SECRET in to_line(e) for e in result.events)


@pytest.mark.slow
def test_good_replies_on_every_role_give_the_embedded_answers(httpserver, scenario, embedded):
    httpserver.expect_request(PATH, method="POST").respond_with_handler(_delegate)
    got = _run(scenario, _config(httpserver.url_for("/v1"), REASONING_ROLES))
    _complete(got, scenario)
    assert _answers(got) == _answers(embedded)
    calls = _calls(got)
    # every answer reuses the assessment the Stopping or Finishing Module just made of the same snapshot;
    # all roles on one model: parse+urgency+dependencies go in one request, and so do a stop check and
    # the re-check of the waiting questions
    roles = {c.role for c in calls}
    assert {"understand", "stop_recheck", "frontier_relevance"} <= roles <= {
        "understand", "stop_recheck", "stopping", "finishing", "frontier_relevance"}
    assert len(_calls(got, "understand")) == len(scenario.questions)
    assert got.model_calls["reused:finishing"] >= len(_calls(got, "stop_recheck"))
    assert got.model_calls["reused:answering"] == len(scenario.questions)
    assert all(c.fallback is None and c.faults == () and c.attempts == 1 for c in calls)
    assert sum(c.prompt_tokens for c in calls) > 0
    first = httpserver.log[0][0]
    assert first.headers["Authorization"] == f"Bearer {SECRET}"  # the key is sent, and only there
    body = first.get_json()
    assert body["response_format"]["type"] == "json_schema"
    assert body["response_format"]["json_schema"]["strict"] is True
    # one request per batched call: as many model calls as the counters saw reasoner calls
    counts = got.model_calls
    assert len(_calls(got, "frontier_relevance")) == counts["advise"]
    assert len(_calls(got, "finishing")) == counts["assess:finishing"]


def test_429_with_retry_after_then_success(httpserver, scenario, embedded):
    httpserver.expect_oneshot_request(PATH).respond_with_json({"error": {"message": "slow down"}}, status=429,
                                                               headers={"Retry-After": "4"})
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    sleeps = _Sleeps()
    got = _run(scenario, _config(httpserver.url_for("/v1")), sleeps)
    _complete(got, scenario)
    first = _calls(got, "answering")[0]
    assert first.faults == ("429",) and first.attempts == 2 and first.fallback is None
    assert sleeps == [4.0]
    assert _answers(got) == _answers(embedded)


def test_500_three_times_then_the_symbolic_fallback(httpserver, scenario, embedded):
    for _ in range(3):
        httpserver.expect_oneshot_request(PATH).respond_with_json({"error": {"message": "boom"}}, status=500)
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    sleeps = _Sleeps()
    got = _run(scenario, _config(httpserver.url_for("/v1"), max_retries=2), sleeps)
    _complete(got, scenario)
    first, *rest = _calls(got, "answering")
    assert first.faults == ("500", "500", "500") and first.attempts == 3 and first.fallback == "500"
    assert all(c.fallback is None for c in rest)
    assert len(sleeps) == 2 and 0.25 <= sleeps[0] <= 0.5 and 0.5 <= sleeps[1] <= 1.0  # backoff with jitter
    assert _answers(got) == _answers(embedded)  # the fallback is the symbolic reasoner itself


def test_a_timeout_falls_back(httpserver, scenario):
    def slow(request: Request) -> Response:
        time.sleep(1.0)
        return _delegate(request)

    httpserver.expect_oneshot_request(PATH).respond_with_handler(slow)
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    got = _run(scenario, _config(httpserver.url_for("/v1"), max_retries=0, timeout_s=0.3))
    _complete(got, scenario)
    first = _calls(got, "answering")[0]
    assert first.faults == ("timeout",) and first.fallback == "timeout"


@pytest.mark.parametrize(("content", "fault"), [
    ("The answer is probably A.", "malformed"),
    (json.dumps({"answers": [{"qid": "nope", "letter": "A", "confidence": 2.0, "reason": ""}]}), "off-schema"),
    (json.dumps({"answer": "A"}), "off-schema"),
])
def test_unusable_replies_are_retried_then_fall_back(httpserver, scenario, embedded, content, fault):
    for _ in range(3):
        httpserver.expect_oneshot_request(PATH).respond_with_json(completion(content))
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    got = _run(scenario, _config(httpserver.url_for("/v1"), max_retries=2))
    _complete(got, scenario)
    first = _calls(got, "answering")[0]
    assert first.faults == (fault,) * 3 and first.fallback == fault
    assert _answers(got) == _answers(embedded)


def test_a_letter_that_is_not_an_option_falls_back(httpserver, scenario):
    def padded_letter(request: Request) -> Response:
        data = data_block(request_text(request.get_json()))
        answers = []
        for x in data["questions"]:
            q = x["question"]
            bad = [LETTERS[i] for i, c in enumerate(q["choices"]) if c.strip() == DUMMY_CHOICE]
            answers.append({"qid": q["qid"], "letter": bad[0] if bad else "A", "confidence": 0.9, "reason": ""})
        return Response(json.dumps(completion(json.dumps({"answers": answers}))), content_type="application/json")

    padded = [q for q in scenario.questions if DUMMY_CHOICE in q.choices]
    assert padded, "the scenario must hold a yes/no question (padded choices)"
    httpserver.expect_request(PATH).respond_with_handler(padded_letter)
    got = _run(scenario, _config(httpserver.url_for("/v1"), max_retries=1))
    _complete(got, scenario)
    invalid = [c for c in _calls(got, "answering") if c.fallback == "invalid-option"]
    assert len(invalid) == len(padded)
    assert all(c.faults == ("invalid-option", "invalid-option") for c in invalid)


@pytest.mark.slow
def test_a_replayed_run_makes_no_request_and_writes_the_same_log(httpserver, scenario, tmp_path):
    httpserver.expect_oneshot_request(PATH).respond_with_json({"error": {"message": "boom"}}, status=503)
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    url = httpserver.url_for("/v1")
    recorded = _run(scenario, _config(url, REASONING_ROLES, cache=CacheSettings(dir=tmp_path, mode="record")))
    sent = len(httpserver.log)
    assert sent == recorded.model_calls["model_requests"] > 0
    httpserver.clear_log()
    replayed = _run(scenario, _config(url, REASONING_ROLES, cache=CacheSettings(dir=tmp_path, mode="replay")))
    assert len(httpserver.log) == 0
    assert "model_requests" not in replayed.model_calls
    assert replayed.model_calls["model_cache_hits"] == len(_calls(replayed))
    assert [to_line(e) for e in replayed.events] == [to_line(e) for e in recorded.events]
    # the first question's one understand request met the 503, and its retry succeeded
    first = _calls(recorded)[0]
    assert first.role == "understand" and first.faults == ("503",) and first.attempts == 2 and first.fallback is None
    for f in tmp_path.rglob("*.json"):
        assert SECRET not in f.read_text()


@pytest.mark.slow
def test_a_replay_miss_falls_back_without_a_request(httpserver, scenario, tmp_path, embedded):
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    got = _run(scenario, _config(httpserver.url_for("/v1"), cache=CacheSettings(dir=tmp_path, mode="replay")))
    assert len(httpserver.log) == 0
    assert {c.fallback for c in _calls(got)} == {"cache-miss"}
    assert _answers(got) == _answers(embedded)


@pytest.mark.slow
def test_check_reasoner_passes_on_a_delegating_server(httpserver):
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    models = ModelBackends(_config(httpserver.url_for("/v1"), REASONING_ROLES), environ={"CONEQSA_TEST_KEY": SECRET})
    for role in ("finishing", "stopping", "answering", "frontier_relevance"):
        reasoner = models.reasoner(role, CallSink())
        check_reasoner(reasoner)
    assert len(httpserver.log) > 0


def test_an_unset_key_variable_is_named_not_leaked():
    from coneqsa.reasoning.openai.errors import ModelSetupError

    with pytest.raises(ModelSetupError, match="CONEQSA_TEST_KEY"):
        ModelBackends(_config("http://127.0.0.1:9/v1"), environ={})


def test_retrieved_views_with_rgb_travel_as_image_parts_and_key_the_cache():
    import numpy as np

    from coneqsa.protocol.blobs import MemoryBlobStore, put_array
    from coneqsa.protocol.evidence import EvidenceSnapshot, MemoryItemView
    from coneqsa.reasoning.openai.cache import request_key
    from coneqsa.reasoning.openai.render import image_ref, rendered

    blobs = MemoryBlobStore()
    rgb = np.zeros((4, 6, 3), dtype=np.uint8)
    rgb[1, 2] = (255, 0, 0)
    ref = put_array(blobs, rgb)
    item = MemoryItemView(item_id=0, step=1, pose=(0.0, 0.0, 0.0), room="kitchen", caption="a stove",
                          image=image_ref(ref.sha256, ref.shape))
    missing = item.model_copy(update={"item_id": 1, "image": "scope/1"})  # no blob: text only
    ev = EvidenceSnapshot(qid="q", memory_version=1, items=(item, missing))
    msg = rendered("text", {"x": 1}, [ev], blobs)
    assert msg.image_hashes == (ref.sha256,)
    parts = msg.content()
    assert parts[0]["type"] == "text" and parts[1]["type"] == "image_url"
    assert parts[1]["image_url"]["url"].startswith("data:image/png;base64,")
    assert rendered("text", {"x": 1}, [ev], None).content() == msg.text  # no store, no images
    other = np.ones_like(rgb)
    ref2 = put_array(blobs, other)
    keys = {request_key("m", "answering", 1, 0.0, {}, msg.text, h) for h in ((ref.sha256,), (ref2.sha256,), ())}
    assert len(keys) == 3  # the images are part of the cache key


def test_a_missing_openai_extra_is_one_line_naming_the_extra():
    import subprocess
    import sys

    code = ("import sys; sys.modules['openai'] = None\n"
            "from coneqsa.reasoning.openai.client import ChatClient, Endpoint\n"
            "from coneqsa.errors import BackendUnavailableError\n"
            "try:\n    ChatClient(Endpoint('http://127.0.0.1:9/v1', 'm'))\n"
            "except BackendUnavailableError as e:\n    print(e)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("\n") == 1 and "pip install 'coneqsa[openai]'" in r.stdout


def test_a_split_batch_goes_out_concurrently_and_logs_in_input_order():
    from coneqsa.reasoning.checker import sample_requests
    from coneqsa.reasoning.openai.reasoner import OpenAIReasoner
    from coneqsa.reasoning.openai.testing import SymbolicServer

    reqs = sample_requests()
    with SymbolicServer() as url:
        models = ModelBackends(_config(url, ("answering",)), environ={"CONEQSA_TEST_KEY": SECRET})
        sink = CallSink()
        base = models.reasoner("answering", sink)
        split = OpenAIReasoner(base.caller, sink, max_batch=2)
        got = split.assess(reqs)
    want = server_reasoner().assess(reqs)
    assert [(a.letter, a.confidence) for a in got] == [(a.letter, a.confidence) for a in want]
    records = sink.drain()
    assert [r["items"] for r in records] == [2, 2, 2]
    assert sink.counts["model_requests"] == 3


def test_model_call_events_round_trip_through_the_codec_and_the_log(httpserver, scenario, tmp_path):
    from coneqsa.protocol import decode, encode, read_log, write_log

    httpserver.expect_oneshot_request(PATH).respond_with_json({"error": {"message": "boom"}}, status=500)
    httpserver.expect_request(PATH).respond_with_handler(_delegate)
    got = _run(scenario, _config(httpserver.url_for("/v1")))
    calls = _calls(got)
    assert calls and all(decode(encode(c)) == c for c in calls)
    write_log(got.events, tmp_path / "log.jsonl")
    assert [to_line(e) for e in read_log(tmp_path / "log.jsonl")] == [to_line(e) for e in got.events]


@pytest.mark.parametrize("roles", [("parse", "urgency"), ("parse",), ("urgency",)])
def test_the_parser_roles_on_a_delegating_server_read_questions_as_the_symbolic_parser(roles):
    from coneqsa.reasoning.openai.testing import SymbolicServer
    from coneqsa.reasoning.parsing import Parser
    from coneqsa.reasoning.urgency import UrgencyClassifier

    questions = [q for sc in generate_dataset("test", 4, 0).scenarios for q in sc.questions]
    classifier = UrgencyClassifier.from_examples()
    symbolic = Parser(classifier)
    with SymbolicServer() as url:
        models = ModelBackends(_config(url, roles), environ={"CONEQSA_TEST_KEY": SECRET})
        sink = CallSink()
        est = models.urgency(sink, classifier)
        parser = models.parser(sink, symbolic, est) or Parser(est)
        got = [parser.parse(q.text, q.choices) for q in questions]
    assert got == [symbolic.parse(q.text, q.choices) for q in questions]
    records = sink.drain()
    assert {r["role"] for r in records} == set(roles) and not any(r["fallback"] for r in records)
