"""Dead letters on a real redis-server: a handler that keeps failing, and an entry delivered too often.

Each goes to the dead-letter stream with its reason, the coordinator's reply stream says so, the entry
is acknowledged, and the service goes on with the next message. No fake Redis: the service is the real
one, in this process, on a redis-server of the test's own.
"""

from __future__ import annotations

import json
import os
import time

import pytest

if os.environ.get("CONEQSA_REQUIRE_REDIS") != "1":
    pytest.importorskip("redis", reason="the redis extra is not installed")

from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import resolve
from coneqsa.modules.parser import ParserModule
from coneqsa.protocol.codec import encode
from coneqsa.protocol.messages import QuestionAsked, Tick
from coneqsa.runtime.embedded import Toolkit
from coneqsa.runtime.redis import DeliveryError, Keys, connect
from coneqsa.runtime.redis._episodes import EpisodeConfig
from coneqsa.runtime.redis._wire import outbox_json
from coneqsa.runtime.redis.lockstep import RedisTransport
from coneqsa.runtime.redis.service import Service, ServiceConfig, dead_letters
from coneqsa.runtime.redis.testing import LocalRedis


@pytest.fixture(scope="module")
def client(tmp_path_factory, redis_server_binary):
    srv = LocalRedis(tmp_path_factory.mktemp("redis")).start()
    yield connect(srv.url)
    srv.stop()


@pytest.fixture(scope="module")
def kit():
    return Toolkit()


def _episode(client, keys: Keys, run: str) -> tuple[EpisodeConfig, list[QuestionAsked]]:
    """An episode config in Redis, and two of its questions as the coordinator would stamp them."""
    sc = generate_dataset("test", 1, 0).scenarios[0]
    cfg = EpisodeConfig.of(resolve("coneqsa"), sc, 0)
    client.set(keys.episode(run, cfg.episode), cfg.model_dump_json())
    qs = [QuestionAsked(t=0.0, qid=f"q{i}", text=q.text, choices=q.choices, id=f"{cfg.episode}#{i}",
                        episode=cfg.episode) for i, q in enumerate(sc.questions[:2])]
    return cfg, qs


def _replies(client, keys: Keys, run: str, episode: str) -> dict[str, dict[str, str]]:
    return {f[b"id"].decode(): {k.decode(): v.decode() for k, v in f.items()}
            for _, f in client.xrange(keys.reply(run, episode))}


@pytest.mark.parametrize("max_failures", [2, 4])
def test_a_handler_that_raises_is_tried_exactly_n_times_then_dead_lettered_and_the_next_runs(
        client, kit, monkeypatch, max_failures):
    keys, run = Keys(f"fail{max_failures}"), "r1"
    cfg, (bad, good) = _episode(client, keys, run)
    tries: list[str] = []
    original = ParserModule.handle

    def handle(self, msg):
        if getattr(msg, "qid", None) == bad.qid:
            tries.append(msg.id)
            raise RuntimeError("the parser broke on purpose")
        return original(self, msg)

    monkeypatch.setattr(ParserModule, "handle", handle)
    svc = Service("parser", client, keys, config=ServiceConfig(block_ms=50, max_failures=max_failures),
                  toolkit=kit, consumer="p")
    stream = keys.stream("question_asked")
    client.xadd(stream, {"m": encode(bad), "run": run})
    client.xadd(stream, {"m": encode(good), "run": run})
    while svc.run_once():
        pass
    assert tries == [bad.id] * max_failures
    dead = dead_letters(client, keys)
    assert len(dead) == 1 and dead[0]["role"] == "parser" and dead[0]["run"] == run
    assert dead[0]["reason"] == (f"handler failed {max_failures} times; last: RuntimeError: the parser broke on "
                                 "purpose")
    replies = _replies(client, keys, run, cfg.episode)
    assert replies[bad.id]["status"] == "dead" and "RuntimeError" in replies[bad.id]["error"]
    assert replies[good.id]["status"] == "ok" and len(json.loads(replies[good.id]["outbox"])) == 1
    assert (svc.handled, svc.dead_lettered) == (1, 1)
    assert client.xpending(stream, "parser")["pending"] == 0
    # The failed input never reached the log a restarted service replays; the good one did.
    logged = [json.loads(f[b"m"])["id"] for _, f in client.xrange(keys.log(run, cfg.episode, "parser"))]
    assert logged == [good.id]


def test_an_entry_delivered_too_often_is_dead_lettered_by_xautoclaim_without_running(client, kit, monkeypatch):
    """Consumers that take the entry and die (as a handler that kills its process would make them)
    raise its delivery count; the service that reclaims it past ``max_deliveries`` dead-letters it."""
    keys, run = Keys("redeliver"), "r1"
    cfg, (bad, good) = _episode(client, keys, run)
    ran: list[str] = []
    original = ParserModule.handle
    monkeypatch.setattr(ParserModule, "handle", lambda self, msg: ran.append(msg.id) or original(self, msg))
    config = ServiceConfig(block_ms=50, claim_idle_ms=100, max_deliveries=3)
    svc = Service("parser", client, keys, config=config, toolkit=kit, consumer="survivor")
    stream = keys.stream("question_asked")
    client.xadd(stream, {"m": encode(bad), "run": run})
    client.xreadgroup("parser", "crashed-0", {stream: ">"}, count=1)  # delivery 1, never acknowledged
    for i in range(1, 3):  # deliveries 2 and 3: reclaimed by consumers that die in their turn
        time.sleep(0.15)
        _, claimed, *_ = client.xautoclaim(stream, "parser", f"crashed-{i}", 100, "0-0", count=1)
        assert len(claimed) == 1
    assert client.xpending_range(stream, "parser", "-", "+", 10)[0]["times_delivered"] == 3
    client.xadd(stream, {"m": encode(good), "run": run})
    time.sleep(0.15)
    while svc.run_once():  # the reclaim (delivery 4) comes first, then the new entry
        pass
    assert ran == [good.id]
    dead = dead_letters(client, keys)
    assert [d["reason"] for d in dead] == ["delivered 4 times without completing (a handler that crashes its "
                                           "service?)"]
    assert dead[0]["entry"] == client.xrange(stream, count=1)[0][0].decode()
    replies = _replies(client, keys, run, cfg.episode)
    assert replies[bad.id]["status"] == "dead" and replies[good.id]["status"] == "ok"
    assert client.xpending(stream, "parser")["pending"] == 0 and (svc.handled, svc.dead_lettered) == (1, 1)


def test_fan_out_returns_outboxes_in_subscriber_order_and_a_dead_letter_stops_the_wait_at_once(client):
    """Replies come back in any order; ``deliver_all`` gives them in the kernel's order. One dead-lettered
    reply fails the delivery with the role's reason at once, even while another role has not replied."""
    keys, run = Keys("fanout"), "r1"
    transport = RedisTransport(client, keys, run, "e", timeout_s=30.0)
    reply = keys.reply(run, "e")
    asked = QuestionAsked(t=1.0, qid="q", text="Is the stove on?", choices=("Yes", "No"), id="e#1", episode="e")
    tick = Tick(t=1.0, id="e#2", episode="e")
    client.xadd(reply, {"id": "e#1", "role": "pool", "status": "ok", "outbox": outbox_json([Tick(t=2.0)])})
    client.xadd(reply, {"id": "e#1", "role": "finishing", "status": "ok", "outbox": outbox_json([])})
    client.xadd(reply, {"id": "e#1", "role": "pool", "status": "ok", "outbox": b"[]"})  # a duplicate: dropped
    assert transport.deliver_all(["finishing", "pool"], asked) == [[], [Tick(t=2.0)]]
    client.xadd(reply, {"id": "e#2", "role": "planner", "status": "dead", "error": "malformed: on purpose"})
    t0 = time.monotonic()
    with pytest.raises(DeliveryError, match="planner service dead-lettered tick e#2: malformed: on purpose"):
        transport.deliver_all(["stopping", "planner"], tick)  # stopping never replies
    assert time.monotonic() - t0 < 10.0  # far below the 30 s timeout
    assert [json.loads(f[b"m"])["id"] for _, f in client.xrange(keys.stream("question_asked"))] == ["e#1"]
    transport.close()


def test_unusable_reply_entries_are_dead_lettered_and_the_coordinator_waits_for_the_real_reply(client):
    """Entries someone else wrote on a reply stream (no id, not UTF-8, a reply nothing awaits, a bad status,
    outboxes that do not decode) never end the episode: each is dead-lettered with its reason and said in
    one line, and the real reply is the one delivered."""
    keys, run = Keys("badreply"), "r1"
    lines: list[str] = []
    transport = RedisTransport(client, keys, run, "e", timeout_s=30.0, log=lines.append)
    reply = keys.reply(run, "e")
    asked = QuestionAsked(t=1.0, qid="q", text="Is the stove on?", choices=("Yes", "No"), id="e#1", episode="e")
    bad = [
        {"x": "1"},
        {"id": b"\xff\xfe", "role": "pool", "status": "ok", "outbox": "[]"},
        {"id": "e#9", "role": "pool", "status": "ok", "outbox": "[]"},
        {"id": "e#1", "role": "pool", "status": "maybe", "outbox": "[]"},
        {"id": "e#1", "role": "pool", "status": "ok", "outbox": b"\xff\xfe not json"},
        {"id": "e#1", "role": "pool", "status": "ok", "outbox": '[{"type": "no_such_message"}]'},
        {"id": "e#1", "role": "pool", "status": "ok"},
    ]
    for fields in bad:
        client.xadd(reply, fields)
    client.xadd(reply, {"id": "e#1", "role": "pool", "status": "ok", "outbox": outbox_json([Tick(t=2.0)])})
    assert transport.deliver_all(["pool"], asked) == [[Tick(t=2.0)]]
    transport.close()
    assert transport.skipped == len(bad) == len(lines)
    dead = [f for _, f in client.xrange(keys.dead)]
    assert len(dead) == len(bad) and all(f[b"role"] == b"coordinator" and f[b"stream"] == reply.encode()
                                         for f in dead)
    reasons = [f[b"reason"].decode() for f in dead]
    assert "no UTF-8 'id' and 'role'" in reasons[0] and "no UTF-8 'id' and 'role'" in reasons[1]
    assert "no message in flight awaits" in reasons[2] and "neither 'ok' nor 'dead'" in reasons[3]
    assert all("outbox does not decode" in r for r in reasons[4:]), reasons
    assert all(ln.startswith("coordinator: skipped entry ") and reply in ln and "\n" not in ln for ln in lines)
