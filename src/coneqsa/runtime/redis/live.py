"""Live mode: the same modules on a wall clock, exploring a built-in house, taking questions from people.

``LiveKernel`` is the event kernel with a real-time clock (SimPy's ``rt`` idea): it waits for the
wall-clock moment of the next message, and while it waits it takes questions from the ask stream,
each posted at the current simulated time (a step of ``step_seconds`` lasts ``step_seconds/speed``
wall seconds). Every message of interest goes to the events stream, which ``ask`` (for its own
answer) and ``watch`` (for people) read. Question text is data: bounded, no control characters.
"""

from __future__ import annotations

import json
import math
import time
import unicodedata
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from coneqsa.dataset.schema import DUMMY_CHOICE, InitPose, Question, Scenario
from coneqsa.errors import Problem, ValidationError
from coneqsa.methods import MethodLike, ResolvedMethod, resolve
from coneqsa.protocol.codec import decode, to_line
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import EpisodeDrained, EpisodeStart, QuestionAsked
from coneqsa.runtime.assembly import MODULE_ROLES, build_module
from coneqsa.runtime.embedded import Toolkit, episode
from coneqsa.runtime.kernel import InProcessTransport, Kernel, Transport
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._episodes import ROLES, EpisodeConfig, subscriptions
from coneqsa.runtime.redis._errors import DeliveryError
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis.lockstep import RedisTransport, new_run
from coneqsa.runtime.redis.service import ensure_groups
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.scenegen import generate_scene

__all__ = ["MAX_CHOICES", "MAX_TEXT", "LiveKernel", "WallClock", "live_scenario", "question_problems", "run_live"]

MAX_TEXT = 300
MAX_CHOICE = 80
MAX_CHOICES = 4
MAX_USER = 32
#: Types the events stream carries (what ``watch`` shows and ``ask`` waits for).
EVENT_TYPES = frozenset({"question_asked", "question_parsed", "enqueued", "selected", "preempted", "step_taken",
                         "directly_answered", "answered"})


def _bad_chars(s: str) -> bool:
    return any(unicodedata.category(c) in ("Cc", "Cf", "Cs", "Co", "Cn") for c in s)


def question_problems(text: str, choices: Sequence[str], user: str | None = None) -> list[Problem]:
    """Every reason a question is refused: text length and characters, 2-4 choices, the user name."""
    out = []
    if not text.strip():
        out.append(Problem("question", "text", "is empty"))
    if len(text) > MAX_TEXT:
        out.append(Problem("question", "text", f"{len(text)} characters; at most {MAX_TEXT}"))
    if _bad_chars(text):
        out.append(Problem("question", "text", "contains control or invisible characters"))
    if not 2 <= len(choices) <= MAX_CHOICES:
        out.append(Problem("question", "choices", f"{len(choices)} given; 2 to {MAX_CHOICES} needed"))
    for i, c in enumerate(choices):
        if not c.strip() or len(c) > MAX_CHOICE or _bad_chars(c) or c.strip() == DUMMY_CHOICE:
            out.append(Problem("question", f"choices[{i}]", f"must be 1-{MAX_CHOICE} printable characters"))
    if user is not None and (not user or len(user) > MAX_USER or not all(c.isalnum() or c in "_.-" for c in user)):
        out.append(Problem("question", "user", f"1-{MAX_USER} letters, digits, '_', '.' or '-'"))
    return out


def check_question(text: str, choices: Sequence[str], user: str | None = None) -> None:
    problems = question_problems(text, choices, user)
    if problems:
        raise ValidationError("question refused", problems)


@dataclass(slots=True)
class WallClock:
    """Simulated seconds from the wall clock: ``speed`` simulated seconds pass per wall second."""

    speed: float = 10.0
    start: float = 0.0

    def __post_init__(self) -> None:
        self.start = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self.start) * self.speed

    def advance_to(self, t: float) -> None:
        """The kernel's ``Clock``: live mode waits in ``LiveKernel`` instead, so this never sleeps."""

    def wall_until(self, t: float) -> float:
        return max(0.0, t / self.speed - (time.monotonic() - self.start))


Intake = Callable[[float], list[QuestionAsked]]


class LiveKernel(Kernel):
    """The kernel driven on a wall clock (``Kernel.step`` when a message is due), with questions arriving
    from outside while it waits."""

    def run_live(self, first: Message, intake: Intake, clock: WallClock, *, stop: Callable[[], bool]) -> list[Message]:
        self.post(first)
        closing, polled = False, -1.0
        while True:
            due = self.next_due()
            wait = min(clock.wall_until(due) if due is not None else 0.5, 0.5)
            asked: list[QuestionAsked] = []
            if not closing and (wait > 0 or time.monotonic() - polled > 0.02):
                asked, polled = intake(wait), time.monotonic()
            now = max(clock.now(), self.clock_now())
            for q in asked:
                self.post(q.model_copy(update={"t": now}))
            if asked:
                continue
            if not closing and stop():
                closing = True
                self.post(EpisodeDrained(t=now))
                continue
            if due is None:
                if closing:
                    return self.log
                continue
            if clock.now() + 1e-9 < due and not closing:
                continue
            self.step()


def live_scenario(seed: int) -> Scenario:
    """A built-in house with the agent in the hallway; the one placeholder question is never asked."""
    spec = generate_scene(seed)
    grid = NavGrid.from_scene(spec)
    hall = next((r for r in spec.rooms if r.type == "hallway"), spec.rooms[0])
    x0, y0, x1, y1 = hall.rect
    fx, fy = grid.nearest_free((x0 + x1) / 2, (y0 + y1) / 2)
    placeholder = Question(id="placeholder", text="Is there a chair?", choices=("Yes", "No", DUMMY_CHOICE,
                           DUMMY_CHOICE), answer="A", urgency=0.1, arrival_s=0.0, category="existence")
    return Scenario(id=f"live-{seed}", scene=spec, max_steps=int(3 * math.sqrt(grid.navigable_area_m2)),
                    init_pose=InitPose(x=fx, y=fy, yaw=0.0), questions=(placeholder,))


def _ask_group(client: Any, ask_key: str, url: str) -> None:
    """The live agent's consumer group on the ask stream; both sides create it, so no question is missed."""
    with translate(url, "opening the ask stream"):
        try:
            client.xgroup_create(ask_key, "live", id="$", mkstream=True)
        except Exception as exc:
            if "BUSYGROUP" not in str(exc):
                raise


def _live_keys(keys: Keys) -> tuple[str, str, str]:
    return f"{keys.prefix}:live:ask", f"{keys.prefix}:live:events", f"{keys.prefix}:live:qids"


def _in_process(sc: Scenario, method: ResolvedMethod, seed: int,
                config: Any = None) -> tuple[Transport, list[tuple[str, tuple]]]:
    """The episode's modules in this process (the generator aside: people ask the questions)."""
    ep = episode(sc, method, Toolkit(config), seed=seed)
    modules = [build_module(role, ep) for role in MODULE_ROLES if role != "generator"]
    return InProcessTransport({x.name: x for x in modules}), [(x.name, x.subscribes) for x in modules]


def _on_services(client: Any, keys: Keys, sc: Scenario, method: ResolvedMethod, seed: int, url: str,
                 ttl_s: int, config: Any = None) -> tuple[RedisTransport, list[tuple[str, tuple]], list[str]]:
    """The episode on the services of ``keys.prefix`` (`coneqsa serve all`), as a lockstep run of its own:
    its config in Redis, the kernel's transport over the streams; and the run's keys, to delete at the end."""
    run = new_run(client, keys, url)
    episode = EpisodeConfig.of(method, sc, seed, config)
    ensure_groups(client, keys, url)
    with translate(url, "writing the live episode config"):
        client.set(keys.episode(run, episode.episode), episode.model_dump_json(), ex=ttl_s)
    run_keys = [keys.episode(run, episode.episode), keys.reply(run, episode.episode),
                keys.calls(run, episode.episode), *(keys.log(run, episode.episode, r) for r in ROLES)]
    subs = [(r, kinds) for r, kinds in subscriptions() if r != "generator"]
    return RedisTransport(client, keys, run, episode.episode, url=url), subs, run_keys


def run_live(client: Any, keys: Keys, *, seed: int = 0, speed: float = 10.0, method: MethodLike = "coneqsa",
             duration_s: float | None = None, url: str = "", say: Callable[[str], None] = print,
             stop: Callable[[], bool] = lambda: False, services: bool = False,
             ttl_s: int = 24 * 3600, config: Any = None) -> list[Message]:
    """Explore scene ``seed`` until ``duration_s`` (wall) or ``stop()``, answering asked questions; the
    modules run in this process, or with ``services`` on `coneqsa serve all` (same prefix). ``config`` (a
    ``ConeqsaConfig``) puts reasoning roles on models, as in ``run`` and ``bench``. ``method``: a name, a
    method file or a spec (resolved here: a bad one fails before anything starts)."""
    ask_key, events_key, _ = _live_keys(keys)
    sc = live_scenario(seed)
    method = resolve(method)
    run_keys: list[str] = []
    if services:
        transport, subs, run_keys = _on_services(client, keys, sc, method, seed, url, ttl_s, config)
    else:
        transport, subs = _in_process(sc, method, seed, config)
    _ask_group(client, ask_key, url)
    seen: set[str] = set()

    def publish(msg: Message) -> None:
        if msg.type in EVENT_TYPES:
            with translate(url, "publishing an event"):
                client.xadd(events_key, {"m": to_line(msg)}, maxlen=10_000, approximate=True)

    def intake(wait_s: float) -> list[QuestionAsked]:
        with translate(url, "reading questions"):
            got = client.xreadgroup("live", "live", {ask_key: ">"}, count=16, block=max(1, int(wait_s * 1000)))
        out = []
        for _s, entries in got or ():
            for eid, f in entries:
                client.xack(ask_key, "live", eid)
                q = _admit(f, seen)
                if isinstance(q, str):
                    client.xadd(events_key, {"rejected": q, "qid": f.get(b"qid", b"?")[:64]}, maxlen=10_000,
                                approximate=True)
                    say(f"refused a question: {q}")
                else:
                    seen.add(q.qid)
                    out.append(q)
        return out

    kernel = LiveKernel(f"{sc.id}/{method.name}", subs, transport, on_message=publish)
    t_end = None if duration_s is None else time.monotonic() + duration_s
    where = f"on the services of prefix {keys.prefix!r}" if services else "in this process"
    say(f"live: exploring scene {seed} ({sc.id}) {where}, {speed:g} simulated s per wall s; waiting for questions")
    try:
        return kernel.run_live(EpisodeStart(scenario=sc.id, max_steps=sc.max_steps), intake, WallClock(speed),
                               stop=lambda: stop() or (t_end is not None and time.monotonic() > t_end))
    finally:
        if isinstance(transport, RedisTransport):
            transport.close()
        if run_keys:
            with translate(url, "cleaning up the live episode"):
                client.delete(*run_keys)


def _admit(f: dict, seen: set[str]) -> QuestionAsked | str:
    """The asked question, or why it is refused (a string: it is never parsed)."""
    try:
        qid = f[b"qid"].decode()
        text = f[b"text"].decode()
        choices = tuple(json.loads(f[b"choices"]))
        user = f[b"user"].decode() if b"user" in f else None
    except (KeyError, UnicodeDecodeError, ValueError, TypeError):
        return "malformed ask entry"
    if not all(isinstance(c, str) for c in choices):
        return "choices must be strings"
    problems = question_problems(text, choices, user)
    if not qid or len(qid) > 64 or qid in seen:
        problems.append(Problem("question", "qid", "empty, too long or already used"))
    if problems:
        return "; ".join(str(p) for p in problems)
    padded = (*choices, *([DUMMY_CHOICE] * (MAX_CHOICES - len(choices))))
    return QuestionAsked(qid=qid, text=text, choices=padded, user=user)


def ask(client: Any, keys: Keys, text: str, choices: Sequence[str], *, user: str | None = None,
        timeout_s: float = 120.0, url: str = "") -> tuple[str, str]:
    """Submit a question and wait for its answer: (letter, choice text). Refused questions raise."""
    check_question(text, choices, user)
    ask_key, events_key, qids = _live_keys(keys)
    _ask_group(client, ask_key, url)
    with translate(url, "asking"):
        qid = f"{user or 'q'}-{int(client.incr(qids))}"
        last = client.xrevrange(events_key, count=1)
        cursor = last[0][0] if last else b"0-0"
        fields = {"qid": qid, "text": text, "choices": json.dumps(list(choices))}
        if user:
            fields["user"] = user
        client.xadd(ask_key, fields, maxlen=10_000, approximate=True)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            got = client.xread({events_key: cursor}, count=100, block=500)
            for _s, entries in got or ():
                for eid, f in entries:
                    cursor = eid
                    if f.get(b"qid", b"").decode() == qid and b"rejected" in f:
                        raise ValidationError("question refused by the agent",
                                              [Problem("question", "(agent)", f[b"rejected"].decode())])
                    if b"m" in f:
                        msg = decode(f[b"m"])
                        if msg.type == "answered" and msg.qid == qid:
                            i = "ABCD".index(msg.answer)
                            return msg.answer, choices[i] if i < len(choices) else "(none of the choices)"
    raise DeliveryError(f"no answer to {qid} in {timeout_s:g} s (is `coneqsa live` running on this prefix?)")


def describe(msg: Message) -> str | None:
    """One line for people about an event (``watch``), or None for events not shown."""
    t = f"{msg.t:7.1f}s"
    kind = msg.type
    if kind == "question_asked":
        return f"{t}  arrived    {msg.qid}  {msg.text!r}" + (f"  (from {msg.user})" if msg.user else "")
    if kind == "question_parsed":
        return f"{t}  parsed     {msg.qid}  urgency {msg.urgency:.2f}, {msg.scope}"
    if kind == "enqueued":
        return f"{t}  queued     {msg.qid}  priority {msg.priority:.3f} ({msg.status})"
    if kind == "selected":
        pri = ", ".join(f"{q}={p:.3f}" for q, p in msg.priorities.items())
        return f"{t}  selected   {msg.qid}  priorities: {pri}"
    if kind == "preempted":
        return f"{t}  preempted  {msg.qid}  by {msg.by}"
    if kind == "directly_answered":
        return f"{t}  from memory {msg.qid}  confidence {msg.confidence:.2f}"
    if kind == "answered":
        return f"{t}  answered   {msg.qid}  {msg.answer}  confidence {msg.confidence:.2f}"
    return None


def watch(client: Any, keys: Keys, *, say: Callable[[str], None] = print, timeout_s: float | None = None,
          url: str = "", steps: bool = False) -> int:
    """Print events as they happen (from now on) until ``timeout_s``; the number of lines printed."""
    _, events_key, _ = _live_keys(keys)
    n = 0
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    with translate(url, "watching"):
        last = client.xrevrange(events_key, count=1)
        cursor = last[0][0] if last else b"0-0"
        while deadline is None or time.monotonic() < deadline:
            got = client.xread({events_key: cursor}, count=100, block=500)
            for _s, entries in got or ():
                for eid, f in entries:
                    cursor = eid
                    if b"rejected" in f:
                        say(f"refused    {f.get(b'qid', b'?').decode(errors='replace')}: "
                            f"{f[b'rejected'].decode(errors='replace')}")
                        n += 1
                        continue
                    msg = decode(f[b"m"])
                    line = describe(msg) if msg.type != "step_taken" or steps else None
                    if line is not None:
                        say(line)
                        n += 1
    return n
