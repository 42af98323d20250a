"""Live mode keeps every question it took in, on a real redis-server: one agent per prefix, an ask entry
acknowledged only with its answer, what a stopped or killed agent left pending taken over by the next
(kill -9 of the real `coneqsa live` included), and ask entries checked strictly."""

from __future__ import annotations

import collections
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

if os.environ.get("CONEQSA_REQUIRE_REDIS") != "1":
    pytest.importorskip("redis", reason="the redis extra is not installed")

from coneqsa.protocol.codec import to_line
from coneqsa.protocol.messages import Answered, QuestionAsked
from coneqsa.runtime.redis import BrokerError, Keys, connect
from coneqsa.runtime.redis.live_intake import GROUP, AskIntake, ensure_ask_group
from coneqsa.runtime.redis.testing import LocalRedis

pytestmark = [pytest.mark.slow, pytest.mark.serial]  # Redis servers and `coneqsa live` in subprocesses


@pytest.fixture(scope="module")
def server(tmp_path_factory, redis_server_binary):
    srv = LocalRedis(tmp_path_factory.mktemp("redis")).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def client(server):
    return connect(server.url)


def _ask(client, keys: Keys, qid: str, **fields) -> bytes:
    """An ask entry as `coneqsa ask` writes it (which makes the group first), with ``fields`` changed."""
    ensure_ask_group(client, keys)
    entry = {"qid": qid, "text": "Is the stove on?", "choices": json.dumps(["Yes", "No"]), **fields}
    return client.xadd(keys.live("ask"), {k: v for k, v in entry.items() if v is not None})


def _pending(client, keys: Keys) -> int:
    return int(client.xpending(keys.live("ask"), GROUP)["pending"])


def _answered(qid: str) -> Answered:
    return Answered(qid=qid, answer="A", confidence=0.9, id=f"e#{qid}", episode="e")


def _intake(client, keys: Keys, lines: list[str] | None = None, **kw) -> AskIntake:
    return AskIntake(client, keys, say=(lines.append if lines is not None else lambda _l: None), lease_s=0.5, **kw)


def test_one_agent_per_prefix_a_second_one_waits_for_the_lease_then_refuses(client):
    keys = Keys("lease")
    first, lines = _intake(client, keys), []
    first.start()
    second = _intake(client, keys, lines)
    try:
        with pytest.raises(BrokerError, match=r"another `coneqsa live` is running on prefix 'lease' .*live:agent"):
            second.start()  # the first renews its lease meanwhile: it never runs out
        assert "waiting up to 1.5 s" in lines[0]
    finally:
        first.close()
    second.start()  # given back: taken at once
    second.close()


def test_an_entry_is_acknowledged_only_in_the_transaction_that_publishes_its_answer(client):
    keys = Keys("ack")
    intake = _intake(client, keys)
    intake.start()
    try:
        _ask(client, keys, "q-1")
        assert [q.qid for q in intake.take(2.0)] == ["q-1"] and intake.open == ("q-1",)
        intake.publish(QuestionAsked(qid="q-1", text="Is the stove on?", choices=("Yes", "No"), id="e#1", episode="e"))
        assert _pending(client, keys) == 1  # taken in, parsed, not answered: still pending
        intake.publish(_answered("q-1"))
        assert _pending(client, keys) == 0 and intake.open == ()
        assert json.loads(client.xrevrange(keys.live("events"), count=1)[0][1][b"m"])["type"] == "answered"
    finally:
        intake.close()


def test_the_next_agent_takes_over_what_was_pending_and_never_answers_twice(client):
    keys = Keys("over")
    first = _intake(client, keys)
    first.start()
    for qid in ("q-1", "q-2", "q-3"):
        _ask(client, keys, qid)
    assert [q.qid for q in first.take(2.0)] == ["q-1", "q-2", "q-3"]
    first.publish(_answered("q-1"))
    # q-2's answer is on the events stream but its entry still pending (as if the agent died between the
    # two, which the MULTI rules out; a foreign writer could do it): it must not be answered again
    client.xadd(keys.live("events"), {"m": to_line(_answered("q-2"))})
    first.close()  # stopped with q-2 and q-3 open: they stay pending
    assert _pending(client, keys) == 2
    lines: list[str] = []
    second = _intake(client, keys, lines)
    second.start()
    try:
        assert [q.qid for q in second.take(0.1)] == ["q-3"] and second.recovered == {"q-3"}
        assert _pending(client, keys) == 1
        assert any("already answered, not answered again: q-2" in ln for ln in lines), lines
        assert any("took over 1 question(s) a previous agent had taken in: q-3" in ln for ln in lines), lines
        _ask(client, keys, "q-2")  # a reused id is refused, not answered again
        assert second.take(2.0) == []
        last = client.xrevrange(keys.live("events"), count=1)[0][1]
        assert last[b"qid"] == b"q-2" and last[b"field"] == b"qid"
    finally:
        second.close()


def test_an_entry_taken_in_too_often_without_an_answer_is_refused(client):
    keys = Keys("poison")
    _ask(client, keys, "q-1")
    for _ in range(3):  # delivered 1, 2, then 3 times: 3 > 2 is refused
        intake = _intake(client, keys, max_deliveries=2)
        intake.start()
        got = intake.take(1.0)
        intake.close()
    assert got == [] and _pending(client, keys) == 0
    last = client.xrevrange(keys.live("events"), count=1)[0][1]
    assert last[b"qid"] == b"q-1" and b"taken in 3 times without an answer" in last[b"rejected"]


@pytest.mark.parametrize(("fields", "field"), [
    ({"choices": json.dumps("abc")}, "choices"),  # once became three choices a, b, c
    ({"choices": json.dumps(["Yes", 2])}, "choices[1]"),
    ({"choices": json.dumps(["Yes"])}, "choices"),
    ({"choices": "Yes,No"}, "choices"),
    ({"choices": json.dumps({"A": "Yes", "B": "No"})}, "choices"),
    ({"text": None}, "text"),
    ({"text": b"Is the stove \xff on?"}, "text"),
    ({"user": "bob smith"}, "user"),
    ({"urgency": "1.0"}, "urgency"),
])
def test_an_ask_entry_is_checked_strictly_and_refused_naming_the_field(client, fields, field):
    keys = Keys("strict")
    intake = _intake(client, keys)
    intake.start()
    try:
        qid = f"q-{abs(hash(field + str(fields))) % 10**8}"
        _ask(client, keys, qid, **fields)
        assert intake.take(2.0) == []
        last = client.xrevrange(keys.live("events"), count=1)[0][1]
        assert last[b"qid"] == qid.encode() and last[b"field"].decode() == field, last
        assert field in last[b"rejected"].decode() and _pending(client, keys) == 0
    finally:
        intake.close()


def _events(client, keys: Keys, kind: str) -> list[dict]:
    out = []
    for _id, f in client.xrange(keys.live("events")):
        if b"m" in f and json.loads(f[b"m"])["type"] == kind:
            out.append(json.loads(f[b"m"]))
    return out


def test_live_killed_9_after_taking_in_a_question_then_restarted_answers_it_exactly_once(server, tmp_path):
    keys, cli = Keys("K"), [sys.executable, "-m", "coneqsa.cli"]
    env = {**os.environ, "CONEQSA_REDIS": server.url}
    client = connect(server.url)

    def live(name: str) -> subprocess.Popen:
        return subprocess.Popen([*cli, "live", "--scene", "3", "--speed", "20", "--prefix", "K"], env=env,
                                stdout=subprocess.DEVNULL, stderr=(tmp_path / name).open("w"))

    def wait_for(name: str, text: str, timeout_s: float = 120.0) -> None:
        deadline = time.monotonic() + timeout_s
        while text not in (tmp_path / name).read_text():
            assert time.monotonic() < deadline, (tmp_path / name).read_text()
            time.sleep(0.1)

    procs = [live("first.log")]
    try:
        wait_for("first.log", "waiting for questions")
        # "where" with the default Yes/No choices: the agent explores for it, and says the choices cannot answer
        ask = subprocess.Popen([*cli, "ask", "Where is the stove?", "--timeout", "150", "--prefix", "K"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(ask)
        deadline = time.monotonic() + 60
        while not _events(client, keys, "question_asked") and time.monotonic() < deadline:
            time.sleep(0.02)
        qid = _events(client, keys, "question_asked")[0]["qid"]
        os.kill(procs[0].pid, signal.SIGKILL)
        procs[0].wait(timeout=30)
        assert _events(client, keys, "answered") == [], "answered before the kill: the test shows nothing"
        assert _pending(client, keys) == 1  # taken in, not answered: still in Redis
        procs.append(live("second.log"))
        out, err = ask.communicate(timeout=200)
        assert ask.returncode == 0, err
        procs[-1].send_signal(signal.SIGINT)
        procs[-1].wait(timeout=60)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    answered = collections.Counter(e["qid"] for e in _events(client, keys, "answered"))
    assert answered == {qid: 1}, answered
    assert _pending(client, keys) == 0
    assert f"took over 1 question(s) a previous agent had taken in: {qid}" in (tmp_path / "second.log").read_text()
    lines = out.splitlines()
    assert re.fullmatch(r"[AB]: (Yes|No)", lines[0]), out
    assert re.fullmatch(r"  confidence \d\.\d\d, answered (from memory|after exploring).*", lines[1]), out
    assert any("warning: a 'where' question with Yes/No choices" in ln for ln in lines[2:]), out
