"""A module role as a service: read its streams with XREADGROUP, handle, commit outbox + ack atomically.

A service keeps one module per (run, episode), built from the episode config the coordinator wrote.
Every input it handles is appended, in the same atomic script as the reply and the XACK, to the
(episode, role) input log; a service that did not see the earlier inputs (restarted, or another
consumer of the same role) catches up by replaying that log through the same deterministic,
idempotent handlers. The script commits only if the log still ends where the module's state does, so
two consumers racing on one episode cannot both commit.

Delivery is at least once. An entry a crashed consumer left pending is reclaimed with XAUTOCLAIM after
``claim_idle_ms``; one delivered more than ``max_deliveries`` times, one whose handler raised
``max_failures`` times, and one that is oversize or malformed go to the dead-letter stream with the
reason (never executed, in the last two cases), and the service goes on.
"""

from __future__ import annotations

import hashlib
import os
import socket
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from coneqsa.config.models import ConeqsaConfig
from coneqsa.errors import ConEQsAError, MessageError
from coneqsa.methods import ImplementationError
from coneqsa.modules.base import Module
from coneqsa.protocol.codec import decode
from coneqsa.runtime.calls import CallCounter
from coneqsa.runtime.embedded import Toolkit
from coneqsa.runtime.redis._client import redact, translate
from coneqsa.runtime.redis._episodes import ALL_ROLES, ROLES, EpisodeConfig, build_role
from coneqsa.runtime.redis._errors import PLUGIN_FAILED, BrokerError
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis._wire import Lane, entries, outbox_json
from coneqsa.runtime.redis.blobs import RedisBlobStore

__all__ = ["Service", "ServiceConfig", "dead_letters", "ensure_groups"]


@dataclass(frozen=True, slots=True)
class ServiceConfig:
    """Limits and timings of a service (defaults suit a benchmark run on one machine).

    ``maxlen``: approximate bound of each stream written; ``ttl_s``: life of a run's keys and blobs.
    """

    block_ms: int = 1000
    batch: int = 16
    claim_idle_ms: int = 5000
    max_deliveries: int = 5
    max_failures: int = 3
    max_message_bytes: int = 1 << 20
    max_episodes: int = 64
    maxlen: int = 100_000
    ttl_s: int = 3600


@dataclass(slots=True)
class _Instance:
    module: Module
    calls: CallCounter
    cursor: bytes | None = None  # the id of the last input-log entry folded into ``module``


#: The commit, atomic in Redis: if the (episode, role) log still ends at the module's cursor, append the
#: input to it, add the outbox to the reply stream, count the model calls, XACK the input; else change
#: nothing and say where the log ends. KEYS: log, reply, calls, input stream. ARGV: cursor ('' for an
#: empty log), input, message id, role (the group), outbox, maxlen, ttl, entry id, then (kind, delta)...
_COMMIT = """
local tip = redis.call('XREVRANGE', KEYS[1], '+', '-', 'COUNT', 1)
local at = ''
if #tip > 0 then at = tip[1][1] end
if at ~= ARGV[1] then return {0, at} end
local id = redis.call('XADD', KEYS[1], '*', 'm', ARGV[2])
redis.call('XADD', KEYS[2], 'MAXLEN', '~', ARGV[6], '*', 'id', ARGV[3], 'role', ARGV[4], 'status', 'ok',
           'outbox', ARGV[5])
for i = 9, #ARGV, 2 do redis.call('HINCRBY', KEYS[3], ARGV[i], ARGV[i + 1]) end
for i = 1, 3 do redis.call('EXPIRE', KEYS[i], ARGV[7]) end
redis.call('XACK', KEYS[4], ARGV[4], ARGV[8])
return {1, id}
"""
_COMMIT_SHA = hashlib.sha1(_COMMIT.encode()).hexdigest()


class _Dead(Exception):
    """The entry must go to the dead-letter stream, with this reason (and its message, once decoded, so
    that a waiting coordinator is told)."""

    def __init__(self, reason: str, msg: Any = None) -> None:
        super().__init__(reason)
        self.msg = msg


class _Conflict(Exception):
    """Another consumer of the role committed an input of the episode meanwhile (the script refused)."""


def ensure_groups(client: Any, keys: Keys, url: str = "", roles: tuple[str, ...] = tuple(ROLES)) -> None:
    """Create each role's consumer group on each stream it reads (from the stream's end), if missing."""
    with translate(url, "creating consumer groups"):
        for role in roles:
            for kind in ALL_ROLES[role].subscribes:
                try:
                    client.xgroup_create(keys.role_stream(kind, role), role, id="$", mkstream=True)
                except Exception as exc:  # BUSYGROUP: it exists already
                    if "BUSYGROUP" not in str(exc):
                        raise


class Service:
    """One consumer of one role. ``run_once`` handles what is due; ``serve`` loops until ``stop``."""

    def __init__(self, role: str, client: Any, keys: Keys, *, config: ServiceConfig = ServiceConfig(),
                 toolkit: Toolkit | None = None, consumer: str | None = None, url: str = "",
                 log: Callable[[str], None] | None = None) -> None:
        if role not in ALL_ROLES:
            raise BrokerError(f"unknown role {role!r}; known: {', '.join(ROLES)}, and body1 to "
                              f"body{len(ALL_ROLES) - len(ROLES)} for a team's other robots")
        self.role, self.client, self.keys, self.config, self._url = role, client, keys, config, url
        self.consumer = consumer or f"{role}-{socket.gethostname()}-{os.getpid()}"
        self.toolkit = toolkit or Toolkit()
        self.blobs = RedisBlobStore(client, keys, ttl_s=config.ttl_s, url=url, deferred=True)
        self._inbox: deque[tuple[str, bytes, dict]] = deque()
        self._toolkits: dict[str, Toolkit] = {}
        self._block = config.block_ms
        self.streams = [keys.role_stream(k, role) for k in ALL_ROLES[role].subscribes]
        self._lane = Lane(client)
        self._episodes: OrderedDict[tuple[str, str], _Instance] = OrderedDict()
        self._log = log or (lambda _line: None)
        self._last_claim = -1e18
        self.handled = 0
        self.dead_lettered = 0
        self.stopped = False
        ensure_groups(client, keys, url, (role,))

    # ------------------------------------------------------------------------------------ loop
    def serve(self) -> None:
        """Loop until ``stop()``; a Redis outage is logged and retried, never fatal."""
        while not self.stopped:
            try:
                self.run_once()
            except BrokerError as exc:
                self._log(f"{self.role}: {exc}; retrying in 1 s")
                time.sleep(1.0)

    def stop(self) -> None:
        self.stopped = True

    def run_once(self, block_ms: int | None = None) -> int:
        """Reclaim stale entries when due, then handle one batch (read now, or by the last commit's
        pipeline); the number of entries taken."""
        n = 0
        now = time.monotonic()
        self._block = self.config.block_ms if block_ms is None else block_ms
        if (now - self._last_claim) * 1000 >= self.config.claim_idle_ms / 2:
            self._last_claim = now
            n += self._reclaim()
            self.forget_finished()
        if not self._inbox:
            with translate(self._url, f"reading the {self.role} streams"):
                got = self._lane.call(self._read_command())[0]
                if isinstance(got, Exception):
                    raise got
                self._take(got)
        while self._inbox:
            stream, eid, fields = self._inbox.popleft()
            self._process(stream, eid, fields, deliveries=1)
            n += 1
        return n

    def _read_command(self) -> tuple:
        """XREADGROUP of new entries on every stream of the role, blocking ``self._block`` ms."""
        return ("XREADGROUP", "GROUP", self.role, self.consumer, "COUNT", self.config.batch, "BLOCK", self._block,
                "STREAMS", *self.streams, *(">" for _ in self.streams))

    def _take(self, got: Any) -> None:
        """Queue the entries of a raw XREADGROUP reply."""
        self._inbox.extend((_s(stream), eid, fields) for stream, eid, fields in entries(got))

    def forget_finished(self) -> None:
        """Drop the modules of episodes whose config is gone (the coordinator deletes it at the end)."""
        if not self._episodes:
            return
        held = list(self._episodes)
        with translate(self._url, "checking finished episodes"):
            pipe = self.client.pipeline(transaction=False)
            for run, episode in held:
                pipe.exists(self.keys.episode(run, episode))
            alive = pipe.execute()
        for key, present in zip(held, alive, strict=True):
            if not present:
                self._episodes.pop(key, None)

    def _reclaim(self) -> int:
        """XAUTOCLAIM entries idle longer than ``claim_idle_ms`` (a dead consumer's) and handle them."""
        n = 0
        for stream in self.streams:
            with translate(self._url, "reclaiming pending entries"):
                _next, entries, *_ = self.client.xautoclaim(stream, self.role, self.consumer,
                                                            self.config.claim_idle_ms, "0-0",
                                                            count=self.config.batch)
            for eid, fields in entries:
                if not fields:  # trimmed away meanwhile
                    self.client.xack(stream, self.role, eid)
                    continue
                with translate(self._url, "reading a delivery count"):
                    info = self.client.xpending_range(stream, self.role, eid, eid, 1)
                times = int(info[0]["times_delivered"]) if info else 1
                self._log(f"{self.role}: reclaimed {_s(eid)} from {stream} (delivery {times})")
                self._process(stream, eid, fields, deliveries=times)
                n += 1
        return n

    # ------------------------------------------------------------------------------- one entry
    def _process(self, stream: str, eid: bytes, fields: dict, deliveries: int) -> None:
        run = _s(fields.get(b"run", b""))
        try:
            msg, raw = self._admit(stream, fields, run, deliveries)
        except _Dead as why:
            self._dead(stream, eid, fields, run, why.msg, str(why))
            return
        failures, conflicts, last = 0, 0, ""
        while failures < self.config.max_failures and conflicts < 100:
            try:
                self._handle(stream, eid, run, msg, raw)
                self.handled += 1
                return
            except _Conflict:
                conflicts += 1
                self._episodes.pop((run, msg.episode), None)
            except _Dead as why:
                self._dead(stream, eid, fields, run, msg, str(why))
                return
            except BrokerError:
                # Redis itself failed: the commit may not have happened, so the module may be ahead of
                # its log. Drop it (rebuilt from the log on the next input); the entry stays pending.
                self._episodes.pop((run, msg.episode), None)
                raise
            except ImplementationError as exc:  # a plugin raised: the same input raises again, so no retry
                self._episodes.pop((run, msg.episode), None)
                self._dead(stream, eid, fields, run, msg, f"{PLUGIN_FAILED}{exc}")
                return
            except Exception as exc:
                failures += 1
                last = f"{type(exc).__name__}: {exc}"
                self._episodes.pop((run, msg.episode), None)  # its state may be half-updated
                self._log(f"{self.role}: handling {msg.type} {msg.id} failed ({failures}): {last}")
        self._dead(stream, eid, fields, run, msg, f"handler failed {failures} times; last: {last}"
                   if failures else "too many concurrent commits on this episode")

    def _admit(self, stream: str, fields: dict, run: str, deliveries: int):
        """Checks before anything runs: size, shape, run, type; the decoded message and its bytes."""
        raw = fields.get(b"m")
        if raw is None:
            raise _Dead("entry has no 'm' field")
        if len(raw) > self.config.max_message_bytes:
            raise _Dead(f"oversize: {len(raw)} bytes > {self.config.max_message_bytes}")
        if not Keys.valid_run(run):
            raise _Dead(f"bad run field {run[:64]!r}")
        try:
            msg = decode(raw, where=stream)
        except MessageError as exc:
            raise _Dead(f"malformed: {exc}") from None
        kind, to = self.keys.kind_of(stream)
        if msg.type != kind or getattr(msg, "to", None) != to:
            raise _Dead(f"a {msg.type!r} message to {getattr(msg, 'to', None)!r} on the {stream!r} stream")
        if not msg.episode or not msg.id.startswith(f"{msg.episode}#"):
            raise _Dead("message without an episode or with an id outside it")
        if deliveries > self.config.max_deliveries:
            raise _Dead(f"delivered {deliveries} times without completing (a handler that crashes its service?)",
                        msg)
        return msg, bytes(raw)

    def _handle(self, stream: str, eid: bytes, run: str, msg: Any, raw: bytes) -> None:
        """Handle ``msg`` on the episode's module, then commit with the ``_COMMIT`` script (one round
        trip, shared with the deferred blobs and, when nothing else is queued, the next XREADGROUP).
        The script refuses when the log moved past the module's cursor (another consumer handled an
        input of the episode): the module is then rebuilt from the log and the input handled again."""
        key = (run, msg.episode)
        with translate(self._url, f"committing a {self.role} outbox"):
            inst = self._episodes.get(key)
            if inst is None:
                inst = self._build(run, msg.episode)
                self._catch_up(inst, self.keys.log(run, msg.episode, self.role))
            before = dict(inst.calls.calls)  # after the replay: only this input's model calls count
            outbox = inst.module.handle(msg)
            deltas = [x for k, v in inst.calls.calls.items() if v != before.get(k, 0)
                      for x in (k, v - before.get(k, 0))]
            keys = [self.keys.log(run, msg.episode, self.role), self.keys.reply(run, msg.episode),
                    self.keys.calls(run, msg.episode), stream]
            args = [inst.cursor or b"", raw, msg.id, self.role, outbox_json(outbox),
                    self.config.maxlen, self.config.ttl_s, eid, *deltas]
            ok, cursor = self._commit(keys, args, read_next=not self._inbox)
        if not ok:
            raise _Conflict
        inst.cursor = cursor
        self._episodes[key] = inst
        self._episodes.move_to_end(key)
        while len(self._episodes) > self.config.max_episodes:
            self._episodes.popitem(last=False)  # safe: an evicted episode is rebuilt from its log

    def _commit(self, keys: list, args: list, *, read_next: bool) -> tuple[bool, bytes]:
        """Run the commit script (loading it once per Redis: a restarted server forgets scripts)."""
        for _attempt in range(2):
            cmds = [*self.blobs.take_pending(), ("EVALSHA", _COMMIT_SHA, len(keys), *keys, *args)]
            if read_next:
                cmds.append(self._read_command())
            res = self._lane.call(*cmds)
            if read_next:
                if isinstance(res[-1], Exception):
                    raise res[-1]
                self._take(res.pop())
            for r in res:
                if isinstance(r, Exception) and type(r).__name__ != "NoScriptError":
                    raise r
            if type(res[-1]).__name__ == "NoScriptError":
                self.client.script_load(_COMMIT)
                read_next = False
                continue
            return bool(res[-1][0]), bytes(res[-1][1])
        raise BrokerError(f"Redis at {redact(self._url)} kept forgetting the commit script")

    def _build(self, run: str, episode: str) -> _Instance:
        raw = self.client.get(self.keys.episode(run, episode))
        if raw is None:
            raise _Dead(f"no episode config for run {run!r}, episode {episode!r} (finished or never started)")
        try:
            config = EpisodeConfig.model_validate_json(raw)
        except ValueError as exc:
            raise _Dead(f"bad episode config: {str(exc)[:300]}") from None
        if config.episode != episode:
            raise _Dead(f"episode config names {config.episode!r}, not {episode!r}")
        try:
            kit = self.toolkit if config.settings is None else self._toolkit(config.settings)
            module, calls = build_role(self.role, config, kit, self.blobs)
        except ConEQsAError as exc:
            raise _Dead(f"cannot build the {self.role} module: {exc}") from None
        return _Instance(module, calls)

    def _toolkit(self, settings: ConeqsaConfig) -> Toolkit:
        """The toolkit of a run's ``coneqsa.toml`` (its model clients), built once per process."""
        key = settings.model_dump_json()
        if key not in self._toolkits:
            self._toolkits[key] = Toolkit(settings)
        return self._toolkits[key]

    def _catch_up(self, inst: _Instance, log_key: str) -> None:
        """Replay the episode's input log into a freshly built module (inputs another process handled)."""
        entries = self.client.xrange(log_key)
        for eid, fields in entries:
            inst.module.handle(decode(fields[b"m"]))
            inst.cursor = eid
        if entries:
            self._log(f"{self.role}: replayed {len(entries)} input(s) of {log_key}")

    def _dead(self, stream: str, eid: bytes, fields: dict, run: str, msg: Any, reason: str) -> None:
        """Dead-letter the entry with its reason, ack it, and tell a waiting coordinator (one MULTI)."""
        self.dead_lettered += 1
        raw = bytes(fields.get(b"m", b""))
        entry = {"role": self.role, "stream": stream, "entry": eid, "run": run[:64], "reason": reason[:2000],
                 "payload": raw[:1024]}
        self._log(f"{self.role}: dead-lettered {_s(eid)} from {stream}: {reason[:300]}")
        with translate(self._url, "dead-lettering"), self.client.pipeline(transaction=True) as p:
            p.xadd(self.keys.dead, entry, maxlen=10_000, approximate=True)
            if msg is not None and Keys.valid_run(run):
                reply_key = self.keys.reply(run, msg.episode)
                p.xadd(reply_key, {"id": msg.id, "role": self.role, "status": "dead", "error": reason[:2000]},
                       maxlen=self.config.maxlen, approximate=True)
                p.expire(reply_key, self.config.ttl_s)
            p.xack(stream, self.role, eid)
            p.execute()

    def fingerprint(self, run: str, episode: str) -> str | None:
        """The fingerprint of the episode's module in this process (None when it holds none)."""
        inst = self._episodes.get((run, episode))
        return None if inst is None else inst.module.fingerprint()


def _s(b: bytes | str) -> str:
    return b.decode(errors="replace") if isinstance(b, bytes) else b


def dead_letters(client: Any, keys: Keys, count: int = 100) -> list[dict[str, str]]:
    """The latest dead-lettered entries (newest last), decoded for people."""
    rows = client.xrevrange(keys.dead, count=count)
    return [{_s(k): _s(v) for k, v in fields.items()} for _id, fields in reversed(rows)]
