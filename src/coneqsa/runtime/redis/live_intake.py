"""The live agent's side of the ask stream: one agent per deployment, and no question it took in is lost
or answered twice, even when the agent is killed.

- **One agent.** The agent holds a lease on ``P:live:agent`` (a redis-py lock with a TTL of ``lease_s``,
  renewed by a thread every third of it). A second ``coneqsa live`` on the prefix waits up to the TTL
  for it (a killed agent's lease runs out) and then refuses to start, naming the key.
- **Acknowledged with its answer.** An ask entry stays pending in the group ``live`` while its question
  is open; the MULTI that publishes its ``answered`` (or ``rejected``) event also XACKs it, so an entry is
  acknowledged exactly when the events stream holds its answer.
- **Recovered on restart.** Holding the lease, the agent takes every pending entry over (XAUTOCLAIM from
  the start, idle 0), acknowledges without answering again those whose answer or rejection is on the
  events stream already, refuses one delivered more than ``max_deliveries`` times (a question that
  stops the agent every time), and takes the rest in again, oldest first, before any new question.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Mapping
from typing import Any

from coneqsa.errors import MessageError, Problem
from coneqsa.protocol.codec import decode, to_line
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import QuestionAsked
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._errors import BrokerError
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis.live_entry import admit

__all__ = ["CONSUMER", "GROUP", "AskIntake", "answered_qids", "ensure_ask_group"]

GROUP = CONSUMER = "live"
_ANSWERED = b'{"type":"answered"'  # how the codec's canonical line of an ``Answered`` begins


def ensure_ask_group(client: Any, keys: Keys, url: str = "") -> None:
    """The live agent's consumer group on the ask stream; both sides create it, so no question is missed."""
    with translate(url, "opening the ask stream"):
        try:
            client.xgroup_create(keys.live("ask"), GROUP, id="$", mkstream=True)
        except Exception as exc:
            if "BUSYGROUP" not in str(exc):
                raise


def answered_qids(client: Any, events_key: str, url: str = "") -> set[str]:
    """The question ids the events stream holds an ``answered`` or a ``rejected`` event for."""
    done: set[str] = set()
    start: bytes | str = "-"
    with translate(url, "reading the answers already given"):
        while True:
            got = client.xrange(events_key, min=start, max="+", count=1000)
            for _eid, f in got:
                if b"rejected" in f:
                    done.add(f.get(b"qid", b"").decode(errors="replace"))
                raw = f.get(b"m", b"")
                if raw.startswith(_ANSWERED):
                    with contextlib.suppress(MessageError):
                        done.add(decode(raw).qid)  # type: ignore[attr-defined]
            if len(got) < 1000:
                return done
            start = b"(" + got[-1][0]


class AskIntake:
    """Questions in, events out, for one live agent (see the module docstring for what is promised)."""

    def __init__(self, client: Any, keys: Keys, *, url: str = "", say: Callable[[str], None] = print,
                 lease_s: float = 5.0, max_deliveries: int = 5, maxlen: int = 10_000) -> None:
        self.client, self.keys, self._url, self._say = client, keys, url, say
        self.lease_s, self.max_deliveries, self.maxlen = lease_s, max_deliveries, maxlen
        self.ask_key, self.events_key = keys.live("ask"), keys.live("events")
        self._open: dict[str, bytes] = {}  # qid -> its ask entry, for questions taken in and not answered
        self._seen: set[str] = set()
        self._backlog: list[QuestionAsked] = []
        self.recovered: frozenset[str] = frozenset()
        self._lock: Any = None
        self._stop = threading.Event()
        self._renewer: threading.Thread | None = None

    # --------------------------------------------------------------------------------- life
    def start(self) -> None:
        """Take the lease, make sure of the group, and take over what a previous agent left pending."""
        self._take_lease()
        ensure_ask_group(self.client, self.keys, self._url)
        self._recover()

    def close(self) -> None:
        """Stop renewing and give the lease back; open questions stay pending for the next agent."""
        self._stop.set()
        if self._renewer is not None:
            self._renewer.join(timeout=self.lease_s)
        if self._lock is not None:
            with contextlib.suppress(Exception):  # expired or Redis gone: the lease runs out by itself
                self._lock.release()

    @property
    def open(self) -> tuple[str, ...]:
        """The questions taken in and not answered yet, oldest first."""
        return tuple(self._open)

    def _take_lease(self) -> None:
        key = self.keys.live("agent")
        lock = self.client.lock(key, timeout=self.lease_s, sleep=0.1, thread_local=False)
        with translate(self._url, "taking the live agent's lease"):
            if not lock.acquire(blocking=False):
                self._say(f"live: another agent holds {key}; waiting up to {self.lease_s + 1:g} s for it to "
                          "end (the lease of a killed agent runs out)")
                if not lock.acquire(blocking=True, blocking_timeout=self.lease_s + 1):
                    raise BrokerError(f"another `coneqsa live` is running on prefix {self.keys.prefix!r} (it holds "
                                      f"{key}); stop it first, or use another --prefix")
        self._lock = lock
        self._renewer = threading.Thread(target=self._renew, name="live-lease", daemon=True)
        self._renewer.start()

    def _renew(self) -> None:
        """Every third of the TTL: extend the lease, or take it again if it ran out (a stalled process)."""
        while not self._stop.wait(self.lease_s / 3):
            try:
                self._lock.reacquire()
            except Exception as exc:
                try:
                    ok = self._lock.acquire(blocking=False)
                except Exception:
                    ok = False
                if not ok:
                    self._say(f"live: could not renew the lease {self.keys.live('agent')} "
                              f"({type(exc).__name__}); another agent may take questions meanwhile")

    # ------------------------------------------------------------------------------ questions
    def _recover(self) -> None:
        done = answered_qids(self.client, self.events_key, self._url)
        self._seen |= done
        claimed: list[tuple[bytes, dict]] = []
        start: bytes | str = "0-0"
        with translate(self._url, "taking over pending questions"):
            while True:
                nxt, got, *_ = self.client.xautoclaim(self.ask_key, GROUP, CONSUMER, 0, start, count=100)
                claimed += got
                if nxt in (b"0-0", "0-0") or not got:
                    break
                start = nxt
            pending = self.client.xpending_range(self.ask_key, GROUP, "-", "+", count=max(1, len(claimed)))
        times = {p["message_id"]: int(p["times_delivered"]) for p in pending}
        again, skipped = [], []
        for eid, fields in claimed:
            qid = (fields or {}).get(b"qid", b"").decode(errors="replace")
            if not fields or qid in done:  # trimmed away, or answered already
                skipped.append(qid or eid.decode())
                with translate(self._url, "acknowledging an answered question"):
                    self.client.xack(self.ask_key, GROUP, eid)
            elif times.get(eid, 1) > self.max_deliveries:
                self._reject(eid, fields, [Problem("ask entry", "(delivery)", f"taken in {times[eid]} times "
                                                   "without an answer: does it stop the agent?")])
            else:
                q = self._admit(eid, fields)
                if q is not None:
                    self._backlog.append(q)
                    again.append(q.qid)
        self.recovered = frozenset(again)
        if skipped:
            self._say(f"live: {len(skipped)} pending question(s) already answered, not answered again: "
                      + ", ".join(skipped[:10]))
        if again:
            self._say(f"live: took over {len(again)} question(s) a previous agent had taken in: "
                      + ", ".join(again[:10]))

    def take(self, wait_s: float) -> list[QuestionAsked]:
        """Questions taken over at start first; then new entries, waiting up to ``wait_s`` for one."""
        if self._backlog:
            out, self._backlog = self._backlog, []
            return out
        with translate(self._url, "reading questions"):
            got = self.client.xreadgroup(GROUP, CONSUMER, {self.ask_key: ">"}, count=16,
                                         block=max(1, int(wait_s * 1000)))
        out = []
        for _s, entries in got or ():
            for eid, fields in entries:
                q = self._admit(eid, fields)
                if q is not None:
                    out.append(q)
        return out

    def _admit(self, eid: bytes, fields: dict) -> QuestionAsked | None:
        q = admit(fields, self._seen)
        if isinstance(q, list):
            self._reject(eid, fields, q)
            return None
        self._seen.add(q.qid)
        self._open[q.qid] = eid
        return q

    def _reject(self, eid: bytes, fields: dict, problems: list[Problem]) -> None:
        """Publish the ``rejected`` event (the reasons, the first bad field) and acknowledge, in one MULTI."""
        reason = "; ".join(str(p) for p in problems)
        raw = fields.get(b"qid", b"")
        qid = raw.decode() if raw.isascii() and 0 < len(raw) <= 64 and raw.decode().isprintable() else "?"
        with translate(self._url, "refusing a question"), self.client.pipeline(transaction=True) as p:
            p.xadd(self.events_key, {"rejected": reason, "qid": qid, "field": problems[0].field},
                   maxlen=self.maxlen, approximate=True)
            p.xack(self.ask_key, GROUP, eid)
            p.execute()
        self._say(f"live: refused question {qid} ({eid.decode()}): {reason}")

    def publish(self, msg: Message, extra: Mapping[str, str] | None = None) -> None:
        """XADD ``msg`` (and ``extra`` fields) to the events stream; an ``answered`` acknowledges its
        question's ask entry in the same MULTI."""
        fields = {"m": to_line(msg), **(extra or {})}
        eid = self._open.get(getattr(msg, "qid", "")) if msg.type == "answered" else None
        with translate(self._url, "publishing an event"):
            if eid is None:
                self.client.xadd(self.events_key, fields, maxlen=self.maxlen, approximate=True)
                return
            with self.client.pipeline(transaction=True) as p:
                p.xadd(self.events_key, fields, maxlen=self.maxlen, approximate=True)
                p.xack(self.ask_key, GROUP, eid)
                p.execute()
        del self._open[msg.qid]  # type: ignore[attr-defined]
