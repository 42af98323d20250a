"""Live mode with a team of two robots (issue 21): `watch` and `ask` say which robot took which question."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

import pytest

from coneqsa.runtime.redis.live_clients import Event, Reply, describe, reply_lines
from coneqsa.runtime.redis.testing import LocalRedis

pytestmark = [pytest.mark.slow, pytest.mark.serial]  # the live agent and its clients on Redis; timing


def _cli(url: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "coneqsa.cli", *args, "--prefix", "T"], text=True,
                            env={**os.environ, "CONEQSA_REDIS": url}, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_a_reply_and_the_watch_lines_name_the_robots():
    r = Reply("q1", "B", "No", 0.9, False, 4, False, (), (0, 1))
    assert reply_lines(r)[1] == "  confidence 0.90, answered after exploring 4 steps for it, by robots 0 and 1"
    assert "by robot" not in reply_lines(Reply("q1", "B", "No", 0.9, False, 4, False))[1]
    from coneqsa.protocol.messages import Selected

    line = describe(Event("1-0", Selected(t=10.0, qid="q1", robot=1), robot=1))[0]
    assert line.startswith("   10.0s  selected   q1  robot 1")


def test_two_robots_take_two_questions_asked_at_once(tmp_path, redis_server_binary):
    srv = LocalRedis(tmp_path / "redis").start()
    procs: list[subprocess.Popen] = []
    try:
        live = _cli(srv.url, "live", "--scene", "3", "--speed", "20", "--duration", "90", "--robots", "2")
        watch = _cli(srv.url, "watch", "--timeout", "90")
        procs += [live, watch]
        time.sleep(1.0)
        asks = [_cli(srv.url, "ask", text, "--user", user, "--timeout", "80")
                for user, text in (("alice", "How many chairs are there in the house?"),
                                   ("bob", "Is there a sofa in the living room?"))]
        procs += asks
        answers = []
        for p in asks:
            out, err = p.communicate(timeout=100)
            assert p.returncode == 0, err
            answers.append(out)
        live.send_signal(2)
        live.wait(timeout=30)
        watch.terminate()
        shown, _ = watch.communicate(timeout=30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        srv.stop()
    selected = re.findall(r"selected\s+(\S+)\s+robot (\d)", shown)
    assert {q.split("-")[0] for q, _ in selected} == {"alice", "bob"}, shown
    assert {r for _, r in selected} == {"0", "1"}, shown  # each robot took a question
    assert all(re.search(r"by robots? \d", a) or "from memory" in a for a in answers), answers
