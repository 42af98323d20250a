"""The Redis runtime against a real redis-server: lockstep equality, duplicates, kill -9, poison messages.

Each test starts from its own redis-server on a free loopback port (no fake Redis). Without the
binary the tests skip with the reason, unless CONEQSA_REQUIRE_REDIS=1 (as in CI) makes them fail.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

if os.environ.get("CONEQSA_REQUIRE_REDIS") != "1":
    pytest.importorskip("redis", reason="the redis extra is not installed")

from coneqsa.bench.redis_runners import lockstep_runner
from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import METHODS, method, resolve
from coneqsa.protocol.codec import encode, to_line
from coneqsa.protocol.messages import QuestionAsked
from coneqsa.runtime.assembly import MODULE_ROLES
from coneqsa.runtime.embedded import Toolkit, build_modules, episode, run_scenario
from coneqsa.runtime.redis import BrokerError, BrokerUnreachableError, Keys, connect, redact
from coneqsa.runtime.redis._episodes import ROLES, EpisodeConfig
from coneqsa.runtime.redis.lockstep import RedisTransport, new_run, run_episode
from coneqsa.runtime.redis.service import Service, ServiceConfig, dead_letters
from coneqsa.runtime.redis.testing import LocalRedis, ServeAll

pytestmark = pytest.mark.slow  # Redis services in subprocesses

METHOD_NAMES = tuple(METHODS)



@pytest.fixture(scope="module")
def server(tmp_path_factory, redis_server_binary):
    srv = LocalRedis(tmp_path_factory.mktemp("redis"), appendonly=True).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def services(server, tmp_path_factory):
    with ServeAll.serving(server.url, tmp_path_factory.mktemp("serve") / "serve.log", ROLES,
                          "--prefix", "coneqsa") as svc:
        yield svc


@pytest.fixture(scope="module")
def client(server):
    return connect(server.url)


@pytest.fixture(scope="module")
def kit():
    return Toolkit()


@pytest.fixture(scope="module")
def dataset():
    return generate_dataset("test", 3, 0)


def _lines(events) -> list[str]:
    return [to_line(e) for e in events]


def _embedded(dataset, kit, i: int, name: str) -> list[str]:
    return _lines(run_scenario(dataset.scenarios[i], method(name), toolkit=kit).events)


# --------------------------------------------------------------------------------------- no services
def test_roles_are_the_embedded_modules_in_delivery_order(dataset, kit):
    sc = dataset.scenarios[0]
    mods = build_modules(episode(sc, "coneqsa", kit))
    assert [m.name for m in mods] == list(ROLES) == list(MODULE_ROLES)
    assert [type(m) for m in mods] == list(ROLES.values())


def test_credentials_never_appear_in_errors():
    assert redact("redis://alice:s3cret@db.example:6380/2") == "redis://alice:***@db.example:6380/2"
    assert redact("rediss://db.example") == "rediss://db.example"
    with pytest.raises(BrokerUnreachableError) as err:
        connect("redis://alice:s3cret@127.0.0.1:1/0", timeout_s=0.5)
    assert "s3cret" not in str(err.value) and "alice:***@127.0.0.1:1" in str(err.value)
    with pytest.raises(BrokerError, match="not a Redis URL"):
        connect("http://alice:s3cret@host")


def test_wrong_password_is_one_clear_error_without_the_password(tmp_path, redis_server_binary):
    srv = LocalRedis(tmp_path, password="right-one").start()
    try:
        assert connect(srv.url).ping()
        with pytest.raises(BrokerError) as err:
            connect(f"redis://default:wrong-one@127.0.0.1:{srv.port}/0")
        assert "wrong-one" not in str(err.value) and "***" in str(err.value)
    finally:
        srv.stop()


# ------------------------------------------------------------------------------- in-process service
def test_a_message_delivered_twice_changes_nothing_twice_and_a_new_consumer_replays(client, dataset, kit):
    """The parser handles a question once; the same entry again leaves its state as it was; a fresh
    consumer of the role (a restart) rebuilds the same state from the episode's input log."""
    keys, run, sc = Keys("dup"), "r1", dataset.scenarios[0]
    cfg = EpisodeConfig.of(resolve("coneqsa"), sc, 0)
    client.set(keys.episode(run, cfg.episode), cfg.model_dump_json())
    first = Service("parser", client, keys, config=ServiceConfig(block_ms=50), toolkit=kit, consumer="a")
    stream = keys.stream("question_asked")
    q = [QuestionAsked(t=0.0, qid=f"q{i}", text=x.text, choices=x.choices, id=f"{cfg.episode}#{i}",
                       episode=cfg.episode) for i, x in enumerate(sc.questions[:2])]
    client.xadd(stream, {"m": encode(q[0]), "run": run})
    assert first.run_once() == 1
    once = first.fingerprint(run, cfg.episode)
    client.xadd(stream, {"m": encode(q[0]), "run": run})  # the same message again
    assert first.run_once() == 1
    assert first.fingerprint(run, cfg.episode) == once
    replies = client.xrange(keys.reply(run, cfg.episode))
    assert [len(_outbox(f)) for _, f in replies] == [1, 0]  # parsed once; the duplicate emits nothing
    # A new consumer (as after a crash) gets the next question: it replays the log first.
    second = Service("parser", client, keys, config=ServiceConfig(block_ms=50), toolkit=kit, consumer="b")
    client.xadd(stream, {"m": encode(q[1]), "run": run})
    assert second.run_once() == 1
    both = build_modules(episode(sc, "coneqsa", kit))
    parser = next(m for m in both if m.name == "parser")
    parser.handle(q[0])
    parser.handle(q[1])
    assert second.fingerprint(run, cfg.episode) == parser.fingerprint()
    assert client.xpending(stream, "parser")["pending"] == 0
    client.delete(keys.episode(run, cfg.episode))  # the coordinator's end of the episode
    second.forget_finished()
    assert second.fingerprint(run, cfg.episode) is None


def _outbox(fields: dict) -> list:
    return json.loads(fields[b"outbox"])


def test_poison_messages_are_dead_lettered_with_their_reason_and_never_run(client, dataset, kit):
    keys = Keys("poison")
    svc = Service("parser", client, keys, config=ServiceConfig(block_ms=50, max_message_bytes=10_000),
                  toolkit=kit, consumer="p")
    stream = keys.stream("question_asked")
    ok = QuestionAsked(t=0.0, qid="q0", text="Is the stove on?", choices=("Yes", "No"), id="x/y#0", episode="x/y")
    client.xadd(stream, {"m": b"{not json", "run": "r1"})
    client.xadd(stream, {"m": b"x" * 20_000, "run": "r1"})
    client.xadd(stream, {"m": encode(ok).replace(b'"qid":"q0"', b'"qid":7'), "run": "r1"})
    client.xadd(stream, {"other": b"1"})
    client.xadd(stream, {"m": encode(ok), "run": "r1"})  # well formed, but no episode config: never built
    client.xadd(stream, {"m": encode(ok), "run": "../../etc"})
    while svc.run_once():
        pass
    reasons = [d["reason"] for d in dead_letters(client, keys)]
    assert len(reasons) == 6
    assert reasons[0].startswith("malformed") and reasons[1].startswith("oversize: 20000 bytes")
    assert "qid" in reasons[2] and "no 'm' field" in reasons[3]
    assert "no episode config" in reasons[4] and "bad run field" in reasons[5]
    assert svc.handled == 0 and svc.dead_lettered == 6
    assert client.xpending(stream, "parser")["pending"] == 0


# --------------------------------------------------------------------------------- serve all (processes)
def test_lockstep_equals_the_embedded_runtime_byte_for_byte_for_every_method(services, server, dataset, kit):
    """Every method on one scenario, to keep the CI run short (5 scenarios x every method, with the files:
    benchmarks/redis_equality.py; the other tests here run more scenarios)."""
    one = dataset.model_copy(update={"scenarios": dataset.scenarios[:1]})
    runner = lockstep_runner(server.url)
    run = runner(one, list(METHOD_NAMES), workers=3, seed=0)
    for ep in run.episodes:
        emb = run_scenario(dataset.scenarios[ep.scenario_index], method(ep.method), toolkit=kit)
        assert _lines(ep.events) == _lines(emb.events), (ep.method, ep.scenario)
        assert ep.model_calls == emb.model_calls, (ep.method, ep.scenario)
    assert len(run.episodes) == len(METHOD_NAMES)


def test_each_message_sent_twice_gives_the_same_episode(services, client, dataset, kit):
    class Twice(RedisTransport):
        extra = 0

        def deliver_all(self, modules, msg):
            to = getattr(msg, "to", None)
            if msg.id != self._published and any(to in (None, m) for m in modules):
                self.client.xadd(self.keys.stream(msg.type, to), {"m": encode(msg), "run": self.run})
                Twice.extra += 1
            return super().deliver_all(modules, msg)

    keys = Keys("coneqsa")
    run = new_run(client, keys)
    import coneqsa.runtime.redis.lockstep as lockstep

    orig = lockstep.RedisTransport
    lockstep.RedisTransport = Twice
    try:
        r = run_episode(client, keys, run, dataset.scenarios[1], "coneqsa")
    finally:
        lockstep.RedisTransport = orig
    assert Twice.extra > 100  # the kernel delivers through deliver_all: every message really went twice
    assert _lines(r.events) == _embedded(dataset, kit, 1, "coneqsa")


@pytest.mark.parametrize("role", ["planner", "parser", "memory", "answering"])
def test_kill_9_of_a_service_mid_episode_then_restart_completes_equal(role, services, client, dataset, kit):
    keys = Keys("coneqsa")
    run = new_run(client, keys)
    sc = dataset.scenarios[2]
    episode = f"{sc.id}/coneqsa"
    out: dict = {}
    th = threading.Thread(target=lambda: out.update(r=run_episode(client, keys, run, sc, "coneqsa", timeout_s=90)))
    th.start()
    log_key = keys.log(run, episode, role)
    deadline = time.monotonic() + 60
    while client.xlen(log_key) < 3 and time.monotonic() < deadline:
        time.sleep(0.005)
    victim = services.pid(role)
    os.kill(victim, signal.SIGKILL)
    assert th.is_alive(), "the episode ended before the kill: not mid-episode"
    services.wait_serving(role, not_pid=victim)  # `serve all` restarts it
    th.join(timeout=120)
    assert "r" in out, "the episode did not complete after the restart"
    assert _lines(out["r"].events) == _embedded(dataset, kit, 2, "coneqsa")
    answered = [e.qid for e in out["r"].events if e.type == "answered"]
    assert sorted(answered) == sorted(q.id for q in sc.questions)  # none lost, none answered twice
    restarted = services.pid(role)
    replays = re.findall(rf"^{role}: replayed (\d+) input\(s\) of \S*:run:{run}:log:", services.log.read_text(), re.M)
    assert restarted != victim and replays and int(replays[0]) >= 3  # the new process rebuilt its state from the log


@pytest.mark.parametrize("extra", [["--methods", "coneqsa,memory-eqa"],
                                   ["--methods", "coneqsa,oracle", "--perception", "clean"]], ids=["default", "clean"])
def test_bench_cli_redis_runtime_writes_the_same_files(services, server, tmp_path, extra):
    """The oracle fixes its own profile (perfect) whatever --perception says; the others take the run's."""
    args = ["bench", "--scenes", "1", *extra]
    env = {**os.environ}
    env.pop("CONEQSA_REDIS", None)
    for out, extra in (("emb", []), ("red", ["--runtime", "redis", "--redis", server.url])):
        subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", *args, "--out", str(tmp_path / out), *extra],
                       check=True, env=env, stdout=subprocess.DEVNULL)
    emb, red = tmp_path / "emb", tmp_path / "red"
    files = sorted(p.relative_to(emb) for p in emb.rglob("*") if p.is_file())
    assert Path("summary.json") in files and Path("questions.csv") in files
    assert files == sorted(p.relative_to(red) for p in red.rglob("*") if p.is_file())
    for f in files:
        assert _comparable(emb / f) == _comparable(red / f), f


def test_bench_cli_redis_runtime_with_a_config_puts_roles_on_models_in_the_services(services, server, tmp_path):
    """--config reaches the services through the episode config: every reasoning role asks a loopback
    chat-completions server (one that delegates to the symbolic reasoner), as the embedded bench does."""
    pytest.importorskip("openai")
    from coneqsa.reasoning.openai.backends import REASONING_ROLES
    from coneqsa.reasoning.openai.testing import SymbolicServer

    env = {k: v for k, v in os.environ.items() if k != "CONEQSA_REDIS"}
    out: dict[str, dict] = {}
    with SymbolicServer() as url:
        toml = tmp_path / "c.toml"
        toml.write_text("".join(f'[roles.{r}]\nbackend = "openai"\nbase_url = "{url}"\nmodel = "m"\n\n'
                                for r in REASONING_ROLES))
        for name, extra in (("emb", []), ("red", ["--runtime", "redis", "--redis", server.url])):
            subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "bench", "--scenes", "1", "--methods",
                            "coneqsa", "--config", str(toml), "--out", str(tmp_path / name), *extra], check=True,
                           env=env, stdout=subprocess.DEVNULL)
            out[name] = json.loads((tmp_path / name / "summary.json").read_text())["coneqsa"]
    emb, red = out["emb"], out["red"]
    assert red["model_calls"]["model_calls"] == emb["model_calls"]["model_calls"] > 0
    assert red["model_calls"]["calls_by_role"] == emb["model_calls"]["calls_by_role"]
    same = {k: v for k, v in emb.items() if k != "model_calls"}
    assert {k: v for k, v in red.items() if k != "model_calls"} == same  # latencies aside, the same run
    assert (tmp_path / "emb" / "questions.csv").read_bytes() == (tmp_path / "red" / "questions.csv").read_bytes()


def test_live_mode_on_the_services_answers_a_question(services, server, client):
    """`coneqsa live --services`: the kernel on the wall clock, every module on `serve all`."""
    env = {**os.environ, "CONEQSA_REDIS": server.url}
    cli = [sys.executable, "-m", "coneqsa.cli"]
    live = subprocess.Popen([*cli, "live", "--services", "--scene", "3", "--speed", "20", "--duration", "120"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        ask = subprocess.run([*cli, "ask", "Is there a stove in the kitchen?", "--user", "carol", "--timeout", "100"],
                             env=env, capture_output=True, text=True, timeout=120)
        assert ask.returncode == 0, ask.stderr
        assert re.fullmatch(r"[AB]: (Yes|No)", ask.stdout.splitlines()[0]), ask.stdout  # then how it came
        logs = {role: list(client.scan_iter(f"coneqsa:run:*:log:live-3/coneqsa:{role}"))
                for role in ("parser", "answering", "body", "generator")}
        handled = {role: [json.loads(f[b"m"])["type"] for k in ks for _, f in client.xrange(k)]
                   for role, ks in logs.items()}
    finally:
        live.send_signal(signal.SIGINT)
        _, err = live.communicate(timeout=60)
    assert "on the services of prefix 'coneqsa'" in err and "1 question(s) answered" in err, err
    assert handled["parser"].count("question_asked") == 1 and "answer_requested" in handled["answering"]
    assert "move_command" in handled["body"]  # the services explored and answered, not this process
    # People ask the questions, not the scenario: the generator's group sees the shared episode_start stream,
    # but the kernel never awaits its reply, so the scenario's placeholder question is never posted.
    assert set(handled["generator"]) <= {"episode_start"}
    asked = [json.loads(f[b"m"]).get("qid") for _, f in client.xrange("coneqsa:live:events") if b"m" in f]
    assert "placeholder" not in asked and any(q and q.startswith("carol-") for q in asked)
    assert not list(client.scan_iter("coneqsa:run:*:episode:live-3/coneqsa"))  # the run's keys are gone


def _comparable(path: Path) -> bytes | dict:
    """A file's bytes; for an episode record (``episodes/``), its JSON without the wall time it measured."""
    if path.parent.parent.name == "episodes":
        rec = json.loads(path.read_text())
        rec.pop("wall_s")
        return rec
    return path.read_bytes()


def test_redis_server_restarted_with_aof_mid_episode_completes_equal(services, server, client, dataset, kit):
    """Last in this file: it restarts the shared server. Services and coordinator reconnect and go on."""
    keys = Keys("coneqsa")
    run = new_run(client, keys)
    sc = dataset.scenarios[0]
    out: dict = {}
    th = threading.Thread(target=lambda: out.update(r=run_episode(client, keys, run, sc, "coneqsa", timeout_s=90)))
    th.start()
    log_key = keys.log(run, f"{sc.id}/coneqsa", "planner")
    deadline = time.monotonic() + 60
    while client.xlen(log_key) < 5 and time.monotonic() < deadline:
        time.sleep(0.005)
    server.restart()
    assert th.is_alive(), "the episode ended before the restart: not mid-episode"
    th.join(timeout=120)
    assert "r" in out, "the episode did not complete after the Redis restart"
    assert _lines(out["r"].events) == _embedded(dataset, kit, 0, "coneqsa")
