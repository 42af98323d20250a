"""Lockstep mode: the kernel stays the coordinator and delivers each message over Redis to the services.

``RedisTransport.deliver_all(roles, msg)`` (the kernel's fan-out delivery) XADDs the message once to
its type's stream: every subscribing role's consumer group receives it, so the subscribers work in
parallel (a message with a ``to`` goes to that role's stream of the type only). It then reads the
episode's reply stream, correlated by (message id, role), until every addressed role has replied, and
returns the outboxes in the kernel's subscriber order; the kernel queues them exactly as the embedded
runtime does, hence the same logs byte for byte. Each round trip is one write on a ``Lane`` (XDEL of
the replies already read, in batches of 64; the XADD, the first time; a blocking XREAD), so the reply
stream holds only what is in flight and a few more. Messages travel in the wire form of ``_wire``.

A reply entry the coordinator cannot use (no readable id or role, a reply no message in flight awaits,
an unknown status, an outbox that does not decode) is dead-lettered with the reason, and the coordinator
goes on waiting for the real reply: an entry someone else wrote on the reply stream never ends the episode.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from coneqsa.config.models import ConeqsaConfig
from coneqsa.dataset.io import resolve_scene
from coneqsa.dataset.schema import Scenario
from coneqsa.errors import MessageError, Problem
from coneqsa.methods import MethodError, MethodLike, resolve
from coneqsa.perception.config import AnnotatorConfig
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import EpisodeStart
from coneqsa.runtime.embedded import EpisodeResult
from coneqsa.runtime.kernel import Kernel
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._episodes import EpisodeConfig, episode_id, run_roles, subscriptions
from coneqsa.runtime.redis._errors import PLUGIN_FAILED, BrokerUnreachableError, DeliveryError, PluginFailed
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis._wire import Lane, decode_outbox, entries, wire
from coneqsa.runtime.redis.service import ensure_groups

__all__ = ["RedisTransport", "new_run", "run_episode"]


@dataclass(frozen=True, slots=True)
class _Reply:
    """A service's reply to one (message, role): its outbox, or why the service dead-lettered the message."""

    outbox: list[Message] | None
    error: str = ""


def new_run(client: Any, keys: Keys, url: str = "") -> str:
    """A fresh run id (``r<n>`` from a counter: unique in the deployment, never random)."""
    with translate(url, "opening a run"):
        return f"r{int(client.incr(keys.runs))}"


class RedisTransport:
    """The kernel's ``FanOutTransport`` over Redis for one episode of one run (see the module docstring)."""

    def __init__(self, client: Any, keys: Keys, run: str, episode: str, *, timeout_s: float = 120.0,
                 maxlen: int = 100_000, url: str = "", log: Callable[[str], None] | None = None) -> None:
        self.client, self.keys, self.run, self.episode = client, keys, run, episode
        self.timeout_s, self.maxlen, self._url = timeout_s, maxlen, url
        self.reply_key = keys.reply(run, episode)
        self._lane = Lane(client)
        self._published: str | None = None
        self._replies: dict[tuple[str, str], _Reply] = {}
        self._awaited: frozenset[tuple[str, str]] = frozenset()
        self._done: set[tuple[str, str]] = set()
        self._cursor = b"0-0"
        self._read_ids: list[bytes] = []
        self._log = log or (lambda _line: None)
        self.sent = 0
        self.skipped = 0  # reply entries dead-lettered as unusable

    def deliver(self, module: str, msg: Message) -> list[Message]:
        return self.deliver_all((module,), msg)[0]

    def deliver_all(self, modules: Sequence[str], msg: Message) -> list[list[Message]]:
        """Each module's outbox for ``msg``, in the order of ``modules`` (one XADD for all of them)."""
        to = getattr(msg, "to", None)
        roles = [m for m in modules if to is None or to == m]
        if not roles:
            return [[] for _ in modules]  # addressed to another module: ``Module.handle`` would return []
        send = None
        if msg.id != self._published:
            send = ("XADD", self.keys.stream(msg.type, to), "MAXLEN", "~", self.maxlen, "*",
                    "m", wire(msg), "run", self.run)
        dead = self._await(msg, roles, time.monotonic() + self.timeout_s, send)
        if dead is not None:
            self._outbox(msg, dead)  # raises the DeliveryError, without waiting for the other roles
        return [self._outbox(msg, m) if to is None or to == m else [] for m in modules]

    def _await(self, msg: Message, roles: list[str], deadline: float, send: tuple | None) -> str | None:
        """Send ``msg`` (when ``send``) and read replies until every role's is in, or one says the
        message was dead-lettered (that role is returned); each round trip also deletes the replies
        already read and, the first time, adds the message: one write, one reply."""
        missing = [(msg.id, r) for r in roles]
        self._awaited = frozenset(missing)
        while True:
            got = [self._replies.get(k) for k in missing]
            dead = next((r for (_i, r), f in zip(missing, got, strict=True)
                         if f is not None and f.outbox is None), None)
            if dead is not None or all(f is not None for f in got):
                return dead
            left = deadline - time.monotonic()
            if left <= 0:
                role = next(r for i, r in missing if (i, r) not in self._replies)
                raise DeliveryError(f"no reply from the {role} service to {msg.type} {msg.id} in {self.timeout_s:g} s "
                                    "(is `coneqsa serve all` running on this Redis and prefix?)")
            try:
                with translate(self._url, f"delivering {msg.type} to {', '.join(roles)}"):
                    self._exchange(send, int(min(left, 1.0) * 1000) + 1)
            except BrokerUnreachableError:
                # Redis restarting, say: retry until the deadline. A resent XADD may add the message
                # twice: the handlers are idempotent and a second reply is dropped.
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
                continue
            if send is not None:
                self._published, send = msg.id, None
                self.sent += 1

    def _outbox(self, msg: Message, role: str) -> list[Message]:
        key = (msg.id, role)
        self._done.add(key)
        reply = self._replies.pop(key)
        if reply.outbox is None:
            if reply.error.startswith(PLUGIN_FAILED):
                raise PluginFailed(f"the {role} service: {reply.error.removeprefix(PLUGIN_FAILED)}")
            raise DeliveryError(f"the {role} service dead-lettered {msg.type} {msg.id}: {reply.error}")
        return reply.outbox

    def _exchange(self, send: tuple | None, block_ms: int) -> None:
        cmds: list[tuple] = []
        if len(self._read_ids) >= 64:
            cmds.append(("XDEL", self.reply_key, *self._read_ids))
            self._read_ids = []
        if send is not None:
            cmds.append(send)
        cmds.append(("XREAD", "COUNT", 256, "BLOCK", block_ms, "STREAMS", self.reply_key, self._cursor))
        res = self._lane.call(*cmds)
        for r in res:
            if isinstance(r, Exception):
                raise r
        for _stream, eid, fields in entries(res[-1]):
            self._cursor = eid
            self._read_ids.append(eid)
            self._take(eid, fields)

    def _take(self, eid: bytes, fields: dict[bytes, bytes]) -> None:
        """Keep a reply to a (message, role) in flight; drop a duplicate's; dead-letter what is unusable."""
        problem = self._keep(fields)
        if problem is not None:
            self._unusable(eid, fields, problem)

    def _keep(self, fields: dict[bytes, bytes]) -> str | None:
        """Store the reply in ``fields`` when it is one awaited; else why it is unusable (None: a duplicate)."""
        try:
            k = (fields[b"id"].decode(), fields[b"role"].decode())
        except (KeyError, UnicodeDecodeError):
            return "no UTF-8 'id' and 'role' fields"
        if k in self._done or k in self._replies:
            return None  # a duplicate's reply is dropped
        if k not in self._awaited:
            return f"a reply to {k[0][:80]!r} from {k[1][:40]!r}, which no message in flight awaits"
        status = fields.get(b"status")
        if status == b"dead":
            self._replies[k] = _Reply(None, fields.get(b"error", b"").decode(errors="replace"))
            return None
        if status != b"ok":
            return "status is neither 'ok' nor 'dead'"
        try:
            self._replies[k] = _Reply(decode_outbox(fields[b"outbox"], where=f"reply of {k[1]}"))
        except (KeyError, ValueError, MessageError) as exc:  # ValueError: not JSON at all
            why = f"{exc.problems[0]}" if isinstance(exc, MessageError) and exc.problems else repr(exc)[:200]
            return f"its outbox does not decode: {why}"
        return None

    def _unusable(self, eid: bytes, fields: dict[bytes, bytes], reason: str) -> None:
        """Dead-letter an unusable reply entry (the services' dead-letter stream), say so, and go on."""
        self.skipped += 1
        payload = b" ".join(k + b"=" + v[:256] for k, v in fields.items())[:1024]
        self._log(f"coordinator: skipped entry {eid.decode(errors='replace')} of {self.reply_key}: {reason}")
        with translate(self._url, "dead-lettering a reply"):
            self.client.xadd(self.keys.dead, {"role": "coordinator", "stream": self.reply_key, "entry": eid,
                                              "run": self.run, "reason": reason[:2000], "payload": payload},
                             maxlen=10_000, approximate=True)

    def close(self) -> None:
        self._lane.close()


def _inline(scenario: Scenario, base_dir: str | Path | None) -> Scenario:
    if isinstance(scenario.scene, str):
        return scenario.model_copy(update={"scene": resolve_scene(scenario, base_dir)})
    return scenario


def run_episode(client: Any, keys: Keys, run: str, scenario: Scenario, method: MethodLike, *, seed: int = 0,
                base_dir: str | Path | None = None, timeout_s: float = 120.0, ttl_s: int = 3600,
                url: str = "", perception: str | None = None, settings: ConeqsaConfig | None = None,
                log: Callable[[str], None] | None = None) -> EpisodeResult:
    """One episode in lockstep over the services of ``keys.prefix``; its keys are deleted afterwards.
    ``method``: a name, a method file or a spec (its whole spec travels to the services); ``perception``
    the run's profile for a method that does not fix its own; ``settings`` (a parsed ``coneqsa.toml``)
    puts reasoning roles on models in the services; ``log`` hears of reply entries skipped as unusable."""
    t0 = time.perf_counter()
    resolved = resolve(method)  # an unknown name or a bad parameter fails here, before anything is sent
    if perception is not None:
        AnnotatorConfig.profile(perception)  # an unknown profile fails here, listing the known ones
        resolved = resolved.with_perception(perception)
    if resolved.separate_robots:
        raise MethodError(f"{resolved.name} on the services", [Problem(
            f"method {resolved.name}", "allocation.use", "independent robots share nothing, so they run embedded "
            "(`coneqsa bench` without --runtime redis); a team that shares memory runs on the services")])
    config = EpisodeConfig.of(resolved, _inline(scenario, base_dir), seed, settings)
    episode = episode_id(scenario.id, resolved.name)
    roles = run_roles(resolved.robots)
    run_keys = [keys.episode(run, episode), keys.reply(run, episode), keys.calls(run, episode),
                *(keys.log(run, episode, r) for r in roles)]
    ensure_groups(client, keys, url, roles)
    with translate(url, "writing the episode config"):
        client.set(keys.episode(run, episode), config.model_dump_json(), ex=ttl_s)
    transport = RedisTransport(client, keys, run, episode, timeout_s=timeout_s, url=url, log=log)
    try:
        events = Kernel(episode, subscriptions(resolved.robots), transport).run(
            EpisodeStart(scenario=scenario.id, max_steps=scenario.max_steps))
        with translate(url, "reading the model calls"):
            calls = {k.decode(): int(v) for k, v in client.hgetall(keys.calls(run, episode)).items()}
    finally:
        transport.close()
        with translate(url, "cleaning up the episode"):
            client.delete(*run_keys)
    steps = sum(1 for e in events if e.type == "step_taken")
    return EpisodeResult(scenario.id, resolved.name, tuple(events), steps, time.perf_counter() - t0,
                         dict(sorted(calls.items())))
