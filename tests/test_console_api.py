"""The console's HTTP API on a real server (uvicorn on a free loopback port): who may ask and watch, every bad
request a 4xx naming its field, the event stream numbered and resumed by Last-Event-ID without loss, and an
agent in this process that keeps answering after all of it."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Sequence

import pytest

pytest.importorskip("starlette", reason="the console extra is not installed")
httpx = pytest.importorskip("httpx", reason="the test extra is not installed")

from coneqsa.console.access import Access  # noqa: E402
from coneqsa.console.events import Feed, House  # noqa: E402
from coneqsa.console.serve import ConsoleServer  # noqa: E402
from coneqsa.console.state import Robot  # noqa: E402
from coneqsa.errors import ConEQsAError, Problem, ValidationError  # noqa: E402
from coneqsa.protocol.messages import QuestionAsked  # noqa: E402
from coneqsa.runtime.live_events import LiveEvent  # noqa: E402

TOKEN = "k" * 24
PAD = "(Do not choose this option)"


class StubAgent:
    """A source that takes questions into its feed at once (the app's side alone, no agent)."""

    def __init__(self) -> None:
        self.feed = Feed(House(0, "live-0", method="coneqsa"), Robot(1.0, 1.0, 0.0))
        self.asked: list[tuple[str, tuple[str, ...], str | None]] = []
        self.started = self.stopped = False
        self.refuse: str | None = None

    def start(self) -> None:
        self.started = True

    def stop(self) -> None:
        self.stopped = True

    def ask(self, text: str, choices: Sequence[str], user: str | None) -> str:
        if self.refuse == "agent":
            raise ValidationError("question refused", [Problem("question", "(agent)", "the agent has stopped")])
        if self.refuse == "broker":
            raise ConEQsAError("cannot reach Redis at redis://u:***@127.0.0.1:1/0")
        self.asked.append((text, tuple(choices), user))
        qid = f"{user or 'q'}-{len(self.asked)}"
        padded = (*choices, *[PAD] * (4 - len(choices)))
        self.feed.publish(LiveEvent(qid, QuestionAsked(t=0, qid=qid, text=text, choices=padded, user=user)))
        return qid


@pytest.fixture
def stub() -> Iterator[tuple[StubAgent, str]]:
    agent = StubAgent()
    server = ConsoleServer(agent, Access(TOKEN), port=0).start()
    try:
        yield agent, server.url
    finally:
        server.stop()


def _events(client: httpx.Client, headers: dict[str, str] | None = None, *, n: int) -> list[tuple[str, str, dict]]:
    """The first ``n`` server-sent events of ``/api/events``: (event, id, data)."""
    out: list[tuple[str, str, dict]] = []
    with client.stream("GET", "/api/events", headers=headers or {}, timeout=30) as r:
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
        kind = eid = ""
        for line in r.iter_lines():
            if line.startswith("event: "):
                kind = line[7:]
            elif line.startswith("id: "):
                eid = line[4:]
            elif line.startswith("data: "):
                out.append((kind, eid, json.loads(line[6:])))
                if len(out) == n:
                    return out
    return out


def _ask(client: httpx.Client, body: bytes | dict, token: str | None = TOKEN) -> httpx.Response:
    headers = {"x-coneqsa-token": token} if token is not None else {}
    if isinstance(body, dict):
        return client.post("/api/ask", json=body, headers=headers)
    return client.post("/api/ask", content=body, headers={**headers, "content-type": "application/json"})


def test_asking_needs_the_token_and_each_bad_request_is_a_4xx_naming_its_field(stub):
    agent, url = stub
    good = {"text": "Is the stove on?", "choices": ["Yes", "No"], "user": "alice"}
    with httpx.Client(base_url=url) as c:
        assert _ask(c, good, token=None).status_code == 401
        wrong = _ask(c, good, token="x" * 24)
        assert wrong.status_code == 401 and wrong.json()["problems"][0]["field"] == "token"
        assert c.post("/api/ask", json=good, headers={"authorization": f"Bearer {TOKEN}"}).status_code == 202
        cases = [
            ({**good, "text": ""}, 422, "text", "is empty"),
            (b'{"text": "' + b"x" * 100_000 + b'", "choices": ["Yes", "No"]}', 413, "(body)", "at most"),
            ({**good, "text": "Is it on?\x1b[2J"}, 422, "text", "control or invisible"),
            (b'{"text": "Is it \xc3\x28on?", "choices": ["Yes", "No"]}', 400, "(body)", "not UTF-8"),
            ({**good, "choices": ["a", "b", "c", "d", "e"]}, 422, "choices", "5 given; 2 to 4 needed"),
            ({**good, "user": "al ice"}, 422, "user", "letters, digits"),
            (b"{", 400, "(body)", "not JSON"),
        ]
        for body, status, field, says in cases:
            r = _ask(c, body)
            assert r.status_code == status, (body[:40], r.text)
            problems = r.json()["problems"]
            assert problems[0]["field"] == field and says in problems[0]["reason"], problems
        assert _ask(c, good).json() == {"qid": "alice-2"}
        agent.refuse = "agent"
        assert _ask(c, good).status_code == 422
        agent.refuse = "broker"
        down = _ask(c, good)
        assert down.status_code == 503 and "***" in down.text
    assert [a[0] for a in agent.asked] == ["Is the stove on?"] * 2  # nothing bad reached the agent
    assert agent.started


def test_the_stream_numbers_every_change_and_a_reconnecting_page_resumes_without_loss(stub):
    agent, url = stub
    with httpx.Client(base_url=url) as c:
        (first,) = _events(c, n=1)
        assert first[0] == "snapshot"
        epoch, seq = first[1].rsplit("-", 1)
        for i in range(3):
            agent.ask(f"question {i}", ["Yes", "No"], "bob")
        got = _events(c, {"last-event-id": first[1]}, n=3)
        assert [(k, e) for k, e, _ in got] == [("update", f"{epoch}-{int(seq) + i}") for i in (1, 2, 3)]
        assert [d["questions"][0]["text"] for _, _, d in got] == ["question 0", "question 1", "question 2"]
        agent.ask("question 3", ["Yes", "No"], "bob")
        (later,) = _events(c, {"last-event-id": got[-1][1]}, n=1)
        assert later[1] == f"{epoch}-{int(seq) + 4}" and later[2]["questions"][0]["text"] == "question 3"
        (fresh,) = _events(c, {"last-event-id": "another-console-3"}, n=1)
        assert fresh[0] == "snapshot" and fresh[1] == f"{epoch}-{int(seq) + 4}"
        assert [q["qid"] for q in fresh[2]["questions"]] == ["bob-1", "bob-2", "bob-3", "bob-4"]
        state = c.get("/api/state").json()
        assert state["id"] == fresh[1] and state["house"]["seed"] == 0


def test_the_page_is_local_and_guarded_and_a_foreign_host_is_refused(stub):
    _agent, url = stub
    with httpx.Client(base_url=url) as c:
        page = c.get("/")
        assert page.status_code == 200 and "/static/console.js" in page.text
        assert "http" not in page.text.replace('xmlns="http://www.w3.org/2000/svg"', "")  # nothing from elsewhere
        csp = page.headers["content-security-policy"]
        assert "default-src 'self'" in csp and "frame-ancestors 'none'" in csp
        assert page.headers["x-content-type-options"] == "nosniff"
        assert c.get("/static/console.js").status_code == 200
        plan = c.get("/api/plan.svg", timeout=120)  # drawn on first use
        assert plan.status_code == 200 and plan.content.lstrip().startswith(b"<?xml")
        x0, y0, x1, y1 = map(float, plan.headers["x-plan-view"].split(","))
        assert x0 < x1 and y0 < y1
        assert c.get("/", headers={"host": "evil.example:80"}).status_code == 400


def test_a_private_console_needs_the_token_to_watch():
    agent = StubAgent()
    server = ConsoleServer(agent, Access(TOKEN, private=True), port=0).start()
    try:
        with httpx.Client(base_url=server.url) as c:
            assert c.get("/api/info").json()["private"] is True
            for path in ("/api/state", "/api/events", "/api/plan.svg"):
                assert c.get(path).status_code == 401, path
                assert c.get(path, params={"token": "x" * 24}).status_code == 401, path
            assert c.get("/api/state", params={"token": TOKEN}).status_code == 200
            assert c.get("/api/plan.svg", headers={"x-coneqsa-token": TOKEN}, timeout=120).status_code == 200
    finally:
        server.stop()
    assert agent.stopped


def test_a_taken_port_is_one_line_naming_it(stub):
    _agent, url = stub
    port = int(url.rsplit(":", 1)[1])
    with pytest.raises(ConEQsAError, match=f"cannot listen on 127.0.0.1:{port}: .*--port"):
        ConsoleServer(StubAgent(), Access(TOKEN), port=port)


@pytest.mark.slow  # the agent explores a house
def test_the_agent_in_this_process_answers_and_keeps_running_after_bad_requests():
    from coneqsa.console.embedded import EmbeddedAgent

    agent = EmbeddedAgent(0, speed=200)
    server = ConsoleServer(agent, Access(TOKEN), port=0).start()
    try:
        with httpx.Client(base_url=server.url) as c:
            for bad in (b"\xff", b"{}", json.dumps({"text": "x\x00", "choices": ["a", "b"]}).encode(), b"x" * 50_000):
                assert 400 <= _ask(c, bad).status_code < 500
            r = _ask(c, {"text": "Is there a sofa in the living room?", "choices": ["Yes", "No"], "user": "alice"})
            assert r.status_code == 202, r.text
            qid = r.json()["qid"]
            card: dict = {}
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not card.get("answer"):
                time.sleep(0.2)
                card = next((q for q in c.get("/api/state").json()["questions"] if q["qid"] == qid), {})
            assert card.get("answer") in ("A", "B"), card
            assert card["status"] in ("answered directly", "answered after exploring")
            assert card["urgency"] is not None and card["priority"] is not None and card["evidence"]
            state = c.get("/api/state").json()
            assert len(state["path"]) == state["step"] + 1 and state["notice"] == ""
            assert agent.error is None
    finally:
        server.stop()
