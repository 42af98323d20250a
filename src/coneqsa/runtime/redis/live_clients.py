"""The people's side of live mode: ``ask`` a question and wait for its answer, ``watch`` what the agent does.

Both read the events stream from the moment they start. An entry they cannot read (not a message of the
live agent, bad notes, not UTF-8: anything another program may have written there) is skipped and
reported in one line naming the stream, the entry and the reason; it never ends the client. ``ask``
returns a ``Reply``: the answer, its confidence, whether memory gave it or how many steps the agent
explored for it, and the agent's notes on what it did not understand of the question.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from coneqsa.errors import MessageError, Problem, ValidationError
from coneqsa.protocol.codec import decode
from coneqsa.protocol.messages import (
    Answered,
    DirectlyAnswered,
    Enqueued,
    Preempted,
    QuestionAsked,
    QuestionParsed,
    Selected,
    StepTaken,
)
from coneqsa.runtime.live_events import EVENT_TYPES, LiveEvent
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._errors import DeliveryError
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis.live_entry import check_question
from coneqsa.runtime.redis.live_intake import ensure_ask_group

__all__ = ["EVENT_TYPES", "Event", "Reply", "ask", "describe", "read_event", "read_events", "reply_lines", "submit",
           "watch"]

Report = Callable[[str], None]


#: One readable entry of the events stream (``runtime.live_events.LiveEvent``).
Event = LiveEvent


@dataclass(frozen=True, slots=True)
class Reply:
    """The answer to one question, and what a person needs to trust it."""

    qid: str
    letter: str
    choice: str
    confidence: float
    direct: bool
    steps: int | None
    budget_spent: bool
    notes: tuple[str, ...] = ()
    robots: tuple[int, ...] | None = None  # a team's: the robots that explored for it


def _text(raw: bytes, field: str) -> str:
    try:
        return raw.decode()
    except UnicodeDecodeError:
        raise ValueError(f"field {field!r} is not UTF-8") from None


def read_event(eid: bytes, fields: dict[bytes, bytes]) -> Event | str:
    """The event in an entry of the events stream, or why it cannot be read (one line)."""
    sid = eid.decode(errors="replace")
    try:
        if b"rejected" in fields:
            return Event(sid, rejected=_text(fields[b"rejected"], "rejected"),
                         qid=_text(fields.get(b"qid", b"?"), "qid"))
        if b"m" not in fields:
            return "neither a message ('m') nor a refusal ('rejected')"
        msg = decode(fields[b"m"], where="m")
        if msg.type not in EVENT_TYPES:
            return f"a {msg.type!r} message is not an event of the live agent"
        lines = {}
        for name in ("notes", "evidence"):
            got = json.loads(_text(fields[name.encode()], name)) if name.encode() in fields else []
            if not isinstance(got, list) or not all(isinstance(n, str) for n in got):
                return f"field {name!r} is not a JSON list of strings"
            lines[name] = tuple(got)
        steps = int(_text(fields[b"steps"], "steps")) if b"steps" in fields else None
        robot = int(_text(fields[b"robot"], "robot")) if b"robot" in fields else None
        robots = (tuple(int(r) for r in _text(fields[b"robots"], "robots").split(",") if r)
                  if b"robots" in fields else None)
    except MessageError as exc:
        return f"not a message of the protocol: {exc.problems[0] if exc.problems else exc}"
    except ValueError as exc:  # UTF-8, JSON, an int
        return str(exc).splitlines()[0][:200]
    return Event(sid, msg, lines["notes"], steps, fields.get(b"recovered") == b"1", evidence=lines["evidence"],
                 robot=robot, robots=robots)


def read_events(client: Any, key: str, cursor: bytes, report: Report, block_ms: int = 500):
    """(cursor after the batch, readable events) of the next batch after ``cursor``; the rest reported."""
    got = client.xread({key: cursor}, count=100, block=block_ms)
    out = []
    for _s, entries in got or ():
        for eid, fields in entries:
            cursor = eid
            ev = read_event(eid, fields)
            if isinstance(ev, str):
                report(f"skipped entry {eid.decode(errors='replace')} of {key}: {ev}")
            else:
                out.append(ev)
    return cursor, out


def _start(client: Any, key: str) -> bytes:
    last = client.xrevrange(key, count=1)
    return last[0][0] if last else b"0-0"


def submit(client: Any, keys: Keys, text: str, choices: Sequence[str], *, user: str | None = None,
           url: str = "") -> str:
    """Check a question (a ``ValidationError`` listing every problem), give it an id from ``P:live:qids`` and
    put it on the ask stream; its id. The answer comes on the events stream (``ask`` waits for it)."""
    check_question(text, choices, user)
    ensure_ask_group(client, keys, url)
    with translate(url, "asking"):
        qid = f"{user or 'q'}-{int(client.incr(keys.live('qids')))}"
        fields = {"qid": qid, "text": text, "choices": json.dumps(list(choices))}
        if user:
            fields["user"] = user
        client.xadd(keys.live("ask"), fields, maxlen=10_000, approximate=True)
    return qid


def ask(client: Any, keys: Keys, text: str, choices: Sequence[str], *, user: str | None = None,
        timeout_s: float = 120.0, url: str = "", report: Report = lambda _line: None) -> Reply:
    """Submit a question and wait for its answer. Refused questions raise a ``ValidationError``; entries
    of the events stream that cannot be read go to ``report``."""
    check_question(text, choices, user)
    events_key = keys.live("events")
    notes: tuple[str, ...] = ()
    with translate(url, "asking"):
        cursor = _start(client, events_key)
    qid = submit(client, keys, text, choices, user=user, url=url)
    with translate(url, "asking"):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            cursor, events = read_events(client, events_key, cursor, report)
            for ev in events:
                if ev.rejected is not None and ev.qid == qid:
                    raise ValidationError("question refused by the agent", [Problem("question", "(agent)",
                                                                                    ev.rejected)])
                match ev.msg:
                    case QuestionParsed(qid=q) if q == qid:
                        notes = ev.notes
                    case Answered(qid=q) as a if q == qid:
                        i = "ABCD".index(a.answer)
                        return Reply(qid, a.answer, choices[i] if i < len(choices) else "(none of the choices)",
                                     a.confidence, a.direct, ev.steps, a.budget_spent, notes, ev.robots)
    raise DeliveryError(f"no answer to {qid} in {timeout_s:g} s (is `coneqsa live` running on this prefix?)")


def reply_lines(r: Reply) -> list[str]:
    """The answer first (``B: No``), then how it came and every note, for people."""
    if r.direct:
        how = "answered from memory, without exploring for it"
    elif r.steps:
        how = f"answered after exploring {r.steps} step{'s' if r.steps != 1 else ''} for it"
    else:
        how = "answered after exploring"
    if r.budget_spent:
        how += " (the step budget ran out first)"
    if r.robots:
        how += f", by robot{'s' if len(r.robots) > 1 else ''} {_robots(r.robots)}"
    return [f"{r.letter}: {r.choice}", f"  confidence {r.confidence:.2f}, {how}",
            *(f"  warning: {n}" for n in r.notes)]


def _robots(robots: Sequence[int]) -> str:
    names = [str(r) for r in robots]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + f" and {names[-1]}"


def describe(ev: Event) -> list[str]:
    """The lines for people about an event (``watch``); none for events not shown."""
    if ev.rejected is not None:
        return [f"refused    {ev.qid}: {ev.rejected}"]
    t = f"{ev.msg.t:7.1f}s" if ev.msg is not None else ""
    by = f"  robot {ev.robot}" if ev.robot is not None else ""
    match ev.msg:
        case QuestionAsked() as m:
            return [f"{t}  arrived    {m.qid}  {m.text!r}" + (f"  (from {m.user})" if m.user else "")
                    + ("  (taken over from an agent that stopped)" if ev.recovered else "")]
        case QuestionParsed() as m:
            return [f"{t}  parsed     {m.qid}  urgency {m.urgency:.2f}, {m.scope}",
                    *(f"{'':9}  note       {n}" for n in ev.notes)]
        case Enqueued() as m:
            return [f"{t}  queued     {m.qid}  priority {m.priority:.3f} ({m.status})"]
        case Selected() as m:
            pri = ", ".join(f"{q}={p:.3f}" for q, p in m.priorities.items())
            return [f"{t}  selected   {m.qid}{by}  priorities: {pri}"]
        case Preempted() as m:
            return [f"{t}  preempted  {m.qid}  by {m.by}{by}"]
        case StepTaken() as m:
            return [f"{t}  step       {m.qid}  {m.step} at ({m.pose[0]:.1f}, {m.pose[1]:.1f}){by}"]
        case DirectlyAnswered() as m:
            return [f"{t}  from memory {m.qid}  confidence {m.confidence:.2f}"]
        case Answered() as m:
            how = "from memory" if m.direct else (f"after {ev.steps} step(s)" if ev.steps else "after exploring")
            if ev.robots:
                how += f" by robot{'s' if len(ev.robots) > 1 else ''} {_robots(ev.robots)}"
            return [f"{t}  answered   {m.qid}  {m.answer}  confidence {m.confidence:.2f}, {how}"]
    return []


def watch(client: Any, keys: Keys, *, say: Callable[[str], None] = print, timeout_s: float | None = None,
          url: str = "", steps: bool = False, report: Report = lambda _line: None) -> int:
    """Print events as they happen (from now on) until ``timeout_s``; the number of lines printed.
    Entries that cannot be read go to ``report``."""
    events_key = keys.live("events")
    n = 0
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    with translate(url, "watching"):
        cursor = _start(client, events_key)
        while deadline is None or time.monotonic() < deadline:
            cursor, events = read_events(client, events_key, cursor, report)
            for ev in events:
                if ev.msg is not None and ev.msg.type == "step_taken" and not steps:
                    continue
                for line in describe(ev):
                    say(line)
                    n += 1
    return n
