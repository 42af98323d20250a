"""Live mode end to end on a real redis-server: two `ask` clients, three questions, `watch` shows them."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

import pytest

from coneqsa.errors import ValidationError
from coneqsa.runtime.redis.live_entry import check_question, question_problems
from coneqsa.runtime.redis.testing import LocalRedis

pytestmark = [pytest.mark.slow, pytest.mark.serial]  # the live agent and its clients on Redis; timing


def test_question_text_is_bounded_and_control_characters_are_refused():
    assert question_problems("Is the stove on?", ["Yes", "No"], "alice") == []
    fields = {p.field for p in question_problems("x" * 301, ["Yes"], "al ice")}
    assert fields == {"text", "choices", "user"}
    assert [p.field for p in question_problems("Is the stove on?\x1b[2J", ["Yes", "No"])] == ["text"]
    assert [p.field for p in question_problems("Is it on?", ["Yes", "N\u200bo"])] == ["choices[1]"]
    with pytest.raises(ValidationError, match="text: is empty"):
        check_question("   ", ["Yes", "No"])


def test_ask_refuses_a_bad_question_in_one_line_before_connecting():
    r = subprocess.run([sys.executable, "-m", "coneqsa.cli", "ask", "Is the stove on?\x07", "--redis",
                        "redis://u:hunter2@127.0.0.1:1"], capture_output=True, text=True)
    assert r.returncode == 1 and "control" in r.stderr and "Traceback" not in r.stderr and "hunter2" not in r.stderr


def _cli(url: str, *args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "coneqsa.cli", *args, "--prefix", "L"], text=True,
                            env={**os.environ, "CONEQSA_REDIS": url}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, **kw)


def test_two_clients_three_questions_all_answered_and_the_urgent_one_preempts(tmp_path, redis_server_binary):
    srv = LocalRedis(tmp_path / "redis").start()
    procs: list[subprocess.Popen] = []
    try:
        live = _cli(srv.url, "live", "--scene", "3", "--speed", "20", "--duration", "90")
        watch = _cli(srv.url, "watch", "--timeout", "90")
        procs += [live, watch]
        time.sleep(1.0)
        alice = _cli(srv.url, "ask", "How many chairs are there in the house?", "--choices", "1,2,3,4",
                     "--user", "alice", "--timeout", "80")
        procs.append(alice)
        lines: list[str] = []
        deadline = time.monotonic() + 60
        while not any("selected   alice-1" in x for x in lines) and time.monotonic() < deadline:
            lines.append(watch.stdout.readline())
        assert any("selected   alice-1" in x for x in lines), "".join(lines)
        bob = _cli(srv.url, "ask", "Is the stove on?", "--user", "bob", "--timeout", "80")
        procs.append(bob)
        # The second client asks once bob's question has preempted alice's first (two clients started
        # together reach the agent in either order: under load alice's second came first and was the one
        # preempted). The assertions below, on everything watch showed, say whether it did.
        while not any("preempted  alice-1" in x for x in lines) and time.monotonic() < deadline + 60:
            lines.append(watch.stdout.readline())
        alice2 = _cli(srv.url, "ask", "Is there a sofa in the living room?", "--user", "alice", "--timeout", "80")
        procs.append(alice2)
        answers = {}
        for name, p in (("alice", alice), ("bob", bob), ("alice2", alice2)):
            out, err = p.communicate(timeout=100)
            assert p.returncode == 0, err
            answers[name] = out.strip()
        live.send_signal(2)
        live.wait(timeout=30)
        watch.terminate()
        rest, _ = watch.communicate(timeout=30)
        shown = "".join(lines) + rest
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        srv.stop()
    assert all(re.fullmatch(r"[A-D]: .+", a.splitlines()[0]) for a in answers.values()), answers
    assert all(a.splitlines()[1].startswith("  confidence ") for a in answers.values()), answers
    qids = dict(re.findall(r"arrived\s+(\S+)\s+'([^']+)'", shown))
    bob_q = next(q for q, text in qids.items() if text == "Is the stove on?")
    assert len(qids) == 3 and len(re.findall(r"answered\s+(\S+)", shown)) == 3, shown
    assert re.search(rf"preempted\s+alice-1\s+by {bob_q}", shown), shown
    order = re.findall(r"selected\s+(\S+)", shown)
    assert order[:2] == ["alice-1", bob_q], shown  # the urgent question is selected before anything else waits
