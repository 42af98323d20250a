"""Lockstep mode: the kernel stays the coordinator and delivers each message over Redis to the services.

``RedisTransport.deliver(role, msg)`` XADDs the message once to its type's stream (every subscribing
role's consumer group receives it, so the subscribers work in parallel; a message with a ``to`` goes
to that role's stream of the type only) and waits for that role's reply on the episode's reply
stream, correlated by message id. Replies read are deleted in batches (``XDEL`` of up to 64 ids, in
the pipeline of a later exchange), so the reply stream holds only what is in flight and a few more.
The kernel orders outboxes exactly as the embedded runtime does, hence the same logs byte for byte.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from coneqsa.config.models import ConeqsaConfig
from coneqsa.dataset.io import resolve_scene
from coneqsa.dataset.schema import Scenario
from coneqsa.methods import method as get_method
from coneqsa.perception.config import AnnotatorConfig
from coneqsa.protocol.codec import decode, encode
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import EpisodeStart
from coneqsa.runtime.embedded import EpisodeResult
from coneqsa.runtime.kernel import Kernel
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._episodes import ROLES, EpisodeConfig, episode_id, subscriptions
from coneqsa.runtime.redis._errors import BrokerUnreachableError, DeliveryError
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis.service import ensure_groups

__all__ = ["RedisTransport", "new_run", "run_episode"]


def new_run(client: Any, keys: Keys, url: str = "") -> str:
    """A fresh run id (``r<n>`` from a counter: unique in the deployment, never random)."""
    with translate(url, "opening a run"):
        return f"r{int(client.incr(keys.runs))}"


class RedisTransport:
    """The kernel's ``Transport`` over Redis for one episode of one run (see the module docstring)."""

    def __init__(self, client: Any, keys: Keys, run: str, episode: str, *, timeout_s: float = 120.0,
                 maxlen: int = 100_000, url: str = "") -> None:
        self.client, self.keys, self.run, self.episode = client, keys, run, episode
        self.timeout_s, self.maxlen, self._url = timeout_s, maxlen, url
        self.reply_key = keys.reply(run, episode)
        self._published: str | None = None
        self._replies: dict[tuple[str, str], dict[bytes, bytes]] = {}
        self._done: set[tuple[str, str]] = set()
        self._cursor = b"0-0"
        self._read_ids: list[bytes] = []
        self.sent = 0

    def deliver(self, module: str, msg: Message) -> list[Message]:
        to = getattr(msg, "to", None)
        if to is not None and to != module:
            return []  # addressed to another module: ``Module.handle`` would return [] and change nothing
        deadline = time.monotonic() + self.timeout_s
        send = None
        if msg.id != self._published:
            send = (self.keys.stream(msg.type, to), {"m": encode(msg), "run": self.run})
        return self._await(msg, module, deadline, send)

    def _await(self, msg: Message, role: str, deadline: float,
               send: tuple[str, dict] | None = None) -> list[Message]:
        """Send ``msg`` (when ``send``) and read replies until ``role``'s; each round trip also deletes
        the replies already read and, the first time, adds the message: one pipeline, one round trip."""
        key = (msg.id, role)
        while key not in self._replies:
            left = deadline - time.monotonic()
            if left <= 0:
                raise DeliveryError(f"no reply from the {role} service to {msg.type} {msg.id} in {self.timeout_s:g} s "
                                    "(is `coneqsa serve all` running on this Redis and prefix?)")
            try:
                with translate(self._url, f"delivering {msg.type} to {role}"):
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
        self._done.add(key)
        fields = self._replies.pop(key)
        if fields.get(b"status") != b"ok":
            err = fields.get(b"error", b"").decode(errors="replace")
            raise DeliveryError(f"the {role} service dead-lettered {msg.type} {msg.id}: {err}")
        return [decode(o, where=f"reply of {role}") for o in json.loads(fields[b"outbox"])]

    def _exchange(self, send: tuple[str, dict] | None, block_ms: int) -> None:
        pipe = self.client.pipeline(transaction=False)
        if len(self._read_ids) >= 64:
            pipe.xdel(self.reply_key, *self._read_ids)
            self._read_ids = []
        if send is not None:
            pipe.xadd(send[0], send[1], maxlen=self.maxlen, approximate=True)
        pipe.xread({self.reply_key: self._cursor}, count=256, block=block_ms)
        got = pipe.execute()[-1]
        for _stream, entries in got or ():
            for eid, fields in entries:
                self._cursor = eid
                self._read_ids.append(eid)
                k = (fields[b"id"].decode(), fields[b"role"].decode())
                if k not in self._done and k not in self._replies:  # a duplicate's reply is dropped
                    self._replies[k] = fields


def _inline(scenario: Scenario, base_dir: str | Path | None) -> Scenario:
    if isinstance(scenario.scene, str):
        return scenario.model_copy(update={"scene": resolve_scene(scenario, base_dir)})
    return scenario


def run_episode(client: Any, keys: Keys, run: str, scenario: Scenario, method: str, *, seed: int = 0,
                base_dir: str | Path | None = None, timeout_s: float = 120.0, ttl_s: int = 3600,
                url: str = "", perception: str | None = None, settings: ConeqsaConfig | None = None) -> EpisodeResult:
    """One episode in lockstep over the services of ``keys.prefix``; its keys are deleted afterwards.
    ``perception`` overrides the method's profile; ``settings`` (a parsed ``coneqsa.toml``) puts reasoning
    roles on models in the services."""
    t0 = time.perf_counter()
    get_method(method)  # an unknown name fails here, listing the known ones
    if perception is not None:
        AnnotatorConfig.profile(perception)  # an unknown profile fails here, listing the known ones
    config = EpisodeConfig(method=method, seed=seed, scenario=_inline(scenario, base_dir), perception=perception,
                           settings=settings)
    episode = episode_id(scenario.id, method)
    run_keys = [keys.episode(run, episode), keys.reply(run, episode), keys.calls(run, episode),
                *(keys.log(run, episode, r) for r in ROLES)]
    ensure_groups(client, keys, url)
    with translate(url, "writing the episode config"):
        client.set(keys.episode(run, episode), config.model_dump_json(), ex=ttl_s)
    transport = RedisTransport(client, keys, run, episode, timeout_s=timeout_s, url=url)
    try:
        log = Kernel(episode, subscriptions(), transport).run(
            EpisodeStart(scenario=scenario.id, max_steps=scenario.max_steps))
        with translate(url, "reading the model calls"):
            calls = {k.decode(): int(v) for k, v in client.hgetall(keys.calls(run, episode)).items()}
    finally:
        with translate(url, "cleaning up the episode"):
            client.delete(*run_keys)
    steps = sum(1 for e in log if e.type == "step_taken")
    return EpisodeResult(scenario.id, method, tuple(log), steps, time.perf_counter() - t0, dict(sorted(calls.items())))
