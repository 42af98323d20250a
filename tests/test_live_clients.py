"""`coneqsa ask` and `coneqsa watch` on a real redis-server, with a stand-in agent that writes the events:
entries they cannot read are skipped and reported in one line each (never rc 1), and `ask` prints the
confidence, how the answer came and the agent's notes on what it did not understand."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

import pytest

if os.environ.get("CONEQSA_REQUIRE_REDIS") != "1":
    pytest.importorskip("redis", reason="the redis extra is not installed")

from coneqsa.errors import ValidationError
from coneqsa.protocol.codec import to_line
from coneqsa.protocol.messages import Answered, QuestionParsed, StepTaken, Tick
from coneqsa.runtime.redis import Keys, connect
from coneqsa.runtime.redis.live_clients import Reply, ask, reply_lines, watch
from coneqsa.runtime.redis.testing import LocalRedis

pytestmark = pytest.mark.slow  # Redis servers

#: What another program might leave on the events stream; each must be skipped, and said.
FOREIGN: list[dict] = [
    {"hello": "world"},
    {"m": "not json at all"},
    {"m": b"\xff\xfe"},
    {"m": to_line(Tick(t=1.0, id="e#0", episode="e"))},  # a message, but not an event of the live agent
    {"m": '{"type": "answered", "qid": 7}'},
    {"rejected": b"\xff", "qid": "q-1"},
    {"m": "{}", "notes": "[1, 2]"},
]
NOTE = "part of the question was dropped: 'garage' is not a room the agent knows"


@pytest.fixture(scope="module")
def server(tmp_path_factory, redis_server_binary):
    srv = LocalRedis(tmp_path_factory.mktemp("redis")).start()
    yield srv
    srv.stop()


def _agent(url: str, keys: Keys, answer: str = "B") -> threading.Thread:
    """Waits for one ask entry, then writes the foreign entries and this question's events: parsed (with a
    note), two steps, answered."""

    def run() -> None:
        client = connect(url)
        got = client.xread({keys.live("ask"): "0-0"}, count=1, block=30_000)
        qid = got[0][1][0][1][b"qid"].decode()
        events = keys.live("events")
        for fields in FOREIGN:
            client.xadd(events, fields)
        parsed = QuestionParsed(qid=qid, text="Is there a chair in the garage?", urgency=0.2, scope="global",
                                kind="existence", id="e#1", episode="e")
        client.xadd(events, {"m": to_line(parsed), "notes": json.dumps([NOTE])})
        for i in (1, 2):
            client.xadd(events, {"m": to_line(StepTaken(qid=qid, step=i, pose=(0.0, 0.0, 0.0), id=f"e#{i + 1}",
                                                        episode="e"))})
        client.xadd(events, {"m": to_line(Answered(qid=qid, answer=answer, confidence=0.875, id="e#4", episode="e")),
                             "steps": "2"})

    th = threading.Thread(target=run, daemon=True)
    th.start()
    return th


def test_ask_skips_what_it_cannot_read_and_returns_the_answer_with_what_to_trust(server):
    keys, reported = Keys("asker"), []
    agent = _agent(server.url, keys)
    reply = ask(connect(server.url), keys, "Is there a chair in the garage?", ["Yes", "No"], timeout_s=30,
                url=server.url, report=reported.append)
    agent.join(timeout=10)
    assert reply == Reply("q-1", "B", "No", 0.875, False, 2, False, (NOTE,))
    assert len(reported) == len(FOREIGN) and all(f"of {keys.live('events')}:" in r for r in reported), reported


def test_watch_skips_what_it_cannot_read_and_goes_on(server):
    keys, reported, shown = Keys("watcher"), [], []
    client = connect(server.url)
    th = threading.Thread(target=lambda: watch(connect(server.url), keys, say=shown.append, timeout_s=4.0,
                                               url=server.url, steps=True, report=reported.append))
    th.start()
    time.sleep(1.0)  # watch prints from the moment it starts
    agent = _agent(server.url, keys)
    client.xadd(keys.live("ask"), {"qid": "q-1", "text": "x", "choices": "[]"})  # wakes the stand-in agent
    agent.join(timeout=10)
    th.join(timeout=20)
    assert len(reported) == len(FOREIGN), reported
    assert any("parsed     q-1" in s for s in shown) and any(f"note       {NOTE}" in s for s in shown), shown
    assert sum("step       q-1" in s for s in shown) == 2
    assert any("answered   q-1  B  confidence 0.88, after 2 step(s)" in s for s in shown), shown


def test_the_ask_command_prints_answer_confidence_steps_and_notes_and_reports_on_stderr(server):
    keys = Keys("askcli")
    agent = _agent(server.url, keys, answer="A")
    r = subprocess.run([sys.executable, "-m", "coneqsa.cli", "ask", "Is there a chair in the garage?", "--prefix",
                        "askcli", "--timeout", "60"], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "CONEQSA_REDIS": server.url})
    agent.join(timeout=10)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["A: Yes", "  confidence 0.88, answered after exploring 2 steps for it",
                                     f"  warning: {NOTE}"]
    skipped = [ln for ln in r.stderr.splitlines() if ln.startswith("skipped entry ")]
    assert len(skipped) == len(FOREIGN) == len(r.stderr.splitlines()), r.stderr


@pytest.mark.parametrize(("reply", "how"), [
    (Reply("q", "A", "Yes", 0.9, True, 0, False), "confidence 0.90, answered from memory, without exploring for it"),
    (Reply("q", "B", "No", 0.61, False, 1, False), "confidence 0.61, answered after exploring 1 step for it"),
    (Reply("q", "B", "No", 0.4, False, 30, True), "confidence 0.40, answered after exploring 30 steps for it (the "
     "step budget ran out first)"),
])
def test_reply_lines_say_how_the_answer_came(reply, how):
    assert reply_lines(reply) == [f"{reply.letter}: {reply.choice}", f"  {how}"]


def test_a_refused_question_is_one_error_naming_the_field(server):
    keys = Keys("refused")
    client = connect(server.url)

    def refuse() -> None:
        c = connect(server.url)
        got = c.xread({keys.live("ask"): "0-0"}, count=1, block=30_000)
        qid = got[0][1][0][1][b"qid"].decode()
        c.xadd(keys.live("events"), {"rejected": "ask entry: choices: must be a JSON list of strings", "qid": qid,
                                     "field": "choices"})

    th = threading.Thread(target=refuse, daemon=True)
    th.start()
    with pytest.raises(ValidationError, match="choices: must be a JSON list of strings"):
        ask(client, keys, "Is the stove on?", ["Yes", "No"], timeout_s=30, url=server.url)
    th.join(timeout=10)
