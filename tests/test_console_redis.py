"""The console on a deployment: the live agent (`coneqsa live`'s ``run_live``) on a real redis-server with a
password, two consoles (one in this process, one `coneqsa console --redis` in its own) and an ``ask`` client
(`coneqsa ask`'s). Each console lists every question, whoever asked it, and every answer; a question the agent
refuses is shown refused in both; the password reaches no page, no API answer and no line the console prints."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time

import pytest

pytest.importorskip("starlette", reason="the console extra is not installed")
httpx = pytest.importorskip("httpx", reason="the test extra is not installed")

from coneqsa.console.access import Access  # noqa: E402
from coneqsa.console.redis_source import RedisAgent  # noqa: E402
from coneqsa.console.serve import ConsoleServer  # noqa: E402
from coneqsa.runtime.redis import Keys, connect  # noqa: E402
from coneqsa.runtime.redis.live import run_live  # noqa: E402
from coneqsa.runtime.redis.live_clients import ask  # noqa: E402
from coneqsa.runtime.redis.testing import LocalRedis  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.serial]  # a live agent and its clients on Redis; timing

PASSWORD = "s3cret-hunter2-pw"
TOKEN = "r" * 24


def _card(url: str, qid: str, timeout_s: float, answered: bool = False) -> dict:
    """``qid``'s card on the console at ``url`` once it is there (answered, if asked)."""
    deadline = time.monotonic() + timeout_s
    card: dict = {}
    while time.monotonic() < deadline:
        state = httpx.get(f"{url}/api/state", timeout=10).json()
        card = next((q for q in state["questions"] if q["qid"] == qid), {})
        if card and (not answered or card.get("answer") or card.get("refused")):
            return card
        time.sleep(0.2)
    raise AssertionError(f"{qid} not {'answered' if answered else 'listed'} on {url} in {timeout_s} s: {card}")


def test_two_consoles_and_an_ask_client_share_one_live_agent_and_no_password_reaches_them(tmp_path,
                                                                                           redis_server_binary):
    srv = LocalRedis(tmp_path / "redis", password=PASSWORD).start()
    env = {**os.environ, "CONEQSA_REDIS": srv.url, "CONEQSA_CONSOLE_TOKEN": TOKEN}
    procs: list[subprocess.Popen] = []
    here, stop, said = None, threading.Event(), []
    keys = Keys("C")
    live = threading.Thread(target=run_live, args=(connect(srv.url), keys), daemon=True,
                            kwargs={"seed": 2, "speed": 200, "url": srv.url, "stop": stop.is_set, "say": said.append})
    try:
        live.start()
        there = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "console", "--prefix", "C", "--port", "0",
                                  "--duration", "120"], env=env, text=True, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE)
        procs.append(there)
        opened = there.stderr.readline() + there.stderr.readline()
        m = re.search(r"open (http://127\.0\.0\.1:\d+)/#token=(\S+)", opened)
        assert m and m.group(2) == TOKEN, opened
        url_b = m.group(1)
        agent = RedisAgent(srv.url, prefix="C")
        here = ConsoleServer(agent, Access(TOKEN), port=0).start()
        url_a = here.url
        deadline = time.monotonic() + 60
        while httpx.get(f"{url_a}/api/state").json()["house"]["seed"] != 2:
            assert time.monotonic() < deadline, "the console never saw the live agent's house"
            time.sleep(0.2)

        asked = httpx.post(f"{url_a}/api/ask", headers={"x-coneqsa-token": TOKEN}, timeout=10,
                           json={"text": "Is there a sofa in the living room?", "choices": ["Yes", "No"],
                                 "user": "alice"})
        assert asked.status_code == 202, asked.text
        alice = asked.json()["qid"]
        bob = ask(connect(srv.url), keys, "Is the stove on?", ["Yes", "No"], user="bob", timeout_s=90, url=srv.url)
        connect(srv.url).xadd(keys.live("ask"), {"qid": "bad id!", "text": "Is it on?", "choices": '["a"]'})
        for url in (url_a, url_b):
            for qid, who in ((alice, "alice"), (bob.qid, "bob")):
                card = _card(url, qid, 90, answered=True)
                assert card["user"] == who and card["status"].startswith("answered"), card
            refused = _card(url, "bad id!", 30, answered=True)
            assert refused["status"] == "refused" and "qid" in refused["refused"], refused
        assert _card(url_b, bob.qid, 1)["answer"] == bob.letter

        seen = []
        for url in (url_a, url_b):
            for path in ("/", "/api/info", "/api/state", "/static/console.js", "/api/plan.svg"):
                seen.append(httpx.get(f"{url}{path}", timeout=120).text)
            with httpx.stream("GET", f"{url}/api/events", timeout=30) as r:
                for line in r.iter_lines():
                    seen.append(line)
                    if line.startswith("data: "):
                        snapshot = json.loads(line[6:])
                        assert len(snapshot["questions"]) == 3
                        break
        stop.set()  # the agent stops: the consoles say so, and keep its last picture
        live.join(timeout=30)
        deadline = time.monotonic() + 30
        while "no `coneqsa live` holds prefix 'C'" not in (state := httpx.get(f"{url_a}/api/state").json())["notice"]:
            assert time.monotonic() < deadline, state["notice"]
            time.sleep(0.2)
        assert len(state["questions"]) == 3
        there.send_signal(2)
        printed = "".join(there.communicate(timeout=30)) + opened + "".join(said)
        assert "console: stopped" in printed
        assert PASSWORD not in "".join(seen) + printed
    finally:
        stop.set()
        live.join(timeout=30)
        if here is not None:
            here.stop()
        for p in procs:
            if p.poll() is None:
                p.kill()
        srv.stop()
