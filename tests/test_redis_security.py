"""TLS (``rediss://``) and an ACL user on a real redis-server: a whole lockstep episode over TLS, and a
service whose user may touch only its deployment's keys. Certificates are made with ``openssl``."""

from __future__ import annotations

import os
import threading

import pytest

if os.environ.get("CONEQSA_REQUIRE_REDIS") != "1":
    pytest.importorskip("redis", reason="the redis extra is not installed")

from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method, resolve
from coneqsa.protocol.codec import encode, to_line
from coneqsa.protocol.messages import QuestionAsked
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.runtime.redis import BrokerError, BrokerUnreachableError, Keys, connect
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._episodes import ROLES, EpisodeConfig
from coneqsa.runtime.redis.lockstep import new_run, run_episode
from coneqsa.runtime.redis.service import Service, ServiceConfig
from coneqsa.runtime.redis.testing import LocalRedis, make_tls_files


@pytest.fixture(scope="module")
def kit():
    return Toolkit()


@pytest.mark.slow
def test_a_lockstep_episode_over_rediss_equals_the_embedded_one(tmp_path, kit, redis_server_binary):
    tls = make_tls_files(tmp_path / "tls")
    if tls is None:
        pytest.skip("no openssl command to make a test certificate")
    try:
        srv = LocalRedis(tmp_path / "redis", tls=tls).start()
    except RuntimeError:
        pytest.skip("this redis-server was built without TLS")
    plain = f"redis://127.0.0.1:{srv.port}/0"
    services: list[Service] = []
    threads: list[threading.Thread] = []
    try:
        url = srv.url
        assert url.startswith("rediss://") and "ssl_ca_certs=" in url
        with pytest.raises(BrokerUnreachableError, match="CERTIFICATE_VERIFY_FAILED"):
            connect(url.split("?")[0], timeout_s=2)  # without the test CA the server is not trusted
        with pytest.raises(BrokerUnreachableError):
            connect(plain, timeout_s=2)  # TLS only: a plain connection is refused
        keys = Keys("tls")
        for role in ROLES:  # the services in threads of this process, each with its own TLS connection
            svc = Service(role, connect(url), keys, config=ServiceConfig(block_ms=100), toolkit=kit, url=url)
            services.append(svc)
            threads.append(threading.Thread(target=svc.serve, daemon=True))
        for th in threads:
            th.start()
        client = connect(url)
        sc = generate_dataset("test", 1, 0).scenarios[0]
        r = run_episode(client, keys, new_run(client, keys, url), sc, "coneqsa", timeout_s=60, url=url)
    finally:
        for svc in services:
            svc.stop()
        for th in threads:
            th.join(timeout=10)
        srv.stop()
    embedded = run_scenario(sc, method("coneqsa"), toolkit=kit)
    assert [to_line(e) for e in r.events] == [to_line(e) for e in embedded.events]
    assert r.model_calls == embedded.model_calls
    assert sum(s.handled for s in services) > len(r.events) // 2  # the services did the work, over TLS


def test_an_acl_user_limited_to_the_prefix_runs_a_service_and_its_password_never_shows(
        tmp_path, kit, redis_server_binary):
    srv = LocalRedis(tmp_path / "redis").start()
    try:
        admin = connect(srv.url)
        admin.acl_setuser("alice", enabled=True, passwords=["+s3cret-pw"], keys=["acl:*"],
                          commands=["+@all", "-@dangerous", "+ping"])
        url = f"redis://alice:s3cret-pw@127.0.0.1:{srv.port}/0"
        client = connect(url)
        assert client.acl_whoami() in (b"alice", "alice")
        with pytest.raises(BrokerError) as denied, translate(url, "writing"):  # confined to its deployment's keys
            client.set("other:key", "x")
        assert "s3cret-pw" not in str(denied.value) and "alice:***@" in str(denied.value)
        keys, run = Keys("acl"), "r1"
        sc = generate_dataset("test", 1, 0).scenarios[0]
        cfg = EpisodeConfig.of(resolve("coneqsa"), sc, 0)
        client.set(keys.episode(run, cfg.episode), cfg.model_dump_json())
        svc = Service("parser", client, keys, config=ServiceConfig(block_ms=50), toolkit=kit, url=url)
        q = sc.questions[0]
        msg = QuestionAsked(t=0.0, qid="q0", text=q.text, choices=q.choices, id=f"{cfg.episode}#0",
                            episode=cfg.episode)
        client.xadd(keys.stream("question_asked"), {"m": encode(msg), "run": run})
        assert svc.run_once() == 1 and svc.handled == 1  # every key it touched is under acl:*
        assert client.xlen(keys.reply(run, cfg.episode)) == 1
        with pytest.raises(BrokerError) as wrong:
            connect(f"redis://alice:not-the-pw@127.0.0.1:{srv.port}/0")
        assert "not-the-pw" not in str(wrong.value) and "refused the credentials" in str(wrong.value)
    finally:
        srv.stop()
