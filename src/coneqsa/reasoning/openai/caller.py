"""One model-backed role's calls: cache look-up, request, validation, retries, and the call's record.

``RoleCaller.call`` returns the validated value, or None when the call must fall back to the symbolic
reasoner (the caller does that). Every call leaves one ``ModelCall`` record in the sink, with the
faults met on the way and the fallback reason; the runtime moves the records into the episode log.
A request is retried (up to ``max_retries`` times) on a retryable transport fault, after ``backoff_s``
(or a 503's Retry-After) through the injected ``sleep``, and at once on a reply that fails validation
(the server answered: waiting would not mend the reply). A 429 with Retry-After is rate limiting, not a
fault of the server: it is waited out without spending a retry (the first wait as asked, later ones at
least the backoff) while the call's waits stay within the endpoint's ``max_retry_after_s`` in all; one
that would go past it ends the call (fallback ``429``). The client's circuit breaker (``breaker.py``)
may answer a call without a request (``circuit-open``); each call that tried tells it whether it ended
with a usable reply, and whether a rate limit it could not wait out refused it (the circuit opens at once).
A combined request (several roles in one reply) validates to ``Parts``: a part that breaks its role's
rules falls back alone, without a retry, and the record's ``fallback`` names it (``urgency:off-schema``).
"""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from coneqsa.reasoning.openai.breaker import CIRCUIT_OPEN
from coneqsa.reasoning.openai.cache import CacheEntry, ReplyCache, request_key
from coneqsa.reasoning.openai.client import ChatClient, backoff_s
from coneqsa.reasoning.openai.errors import ModelReplyError, ModelTransportError
from coneqsa.reasoning.openai.render import Rendered
from coneqsa.reasoning.openai.schemas import ROLE_SCHEMAS, load_prompt

__all__ = ["CallSink", "Parts", "RoleCaller"]

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Parts:
    """A combined reply role by role: the value of each part that validated, the fault of each that did not."""

    values: dict[str, Any]
    faults: dict[str, str] = field(default_factory=dict)


@dataclass(slots=True)
class CallSink:
    """The ``ModelCall`` payloads (no time yet) of one module's calls; requests sent, cache hits and
    fallbacks are counted into ``counter`` (anything with ``add(key, n)``, e.g. the episode's
    ``CallCounter``), else into ``counts``."""

    counter: Any = None
    records: list[dict[str, Any]] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def count(self, key: str, n: int = 1) -> None:
        with self.lock:
            if self.counter is not None:
                self.counter.add(key, n)
            else:
                self.counts[key] = self.counts.get(key, 0) + n

    def child(self) -> CallSink:
        """A sink for one of several concurrent calls: same counter, its own records (see ``adopt``)."""
        return CallSink(counter=self if self.counter is None else self.counter)

    def add(self, key: str, n: int = 1) -> None:
        self.count(key, n)

    def adopt(self, children: list[CallSink]) -> None:
        """Take the children's records in the order given, so concurrent calls log deterministically."""
        with self.lock:
            for c in children:
                self.records.extend(c.drain())

    def drain(self) -> list[dict[str, Any]]:
        with self.lock:
            out, self.records = self.records, []
        return out


@dataclass(slots=True)
class _Tries:
    """What one call has left of its retries and of its wait for Retry-After; each method gives the wait
    before the next request, or None when the call must stop (``refused`` once a rate limit stopped it)."""

    retries: int
    wait_left: float
    rng: random.Random
    spent: int = 0
    rate_waits: int = 0
    refused: bool = False

    def after_rate_limit(self, retry_after_s: float) -> float | None:
        self.rate_waits += 1  # from the second wait on, at least the backoff: a Retry-After of 0 cannot hammer
        floor = backoff_s(self.rate_waits - 1, self.rng) if self.rate_waits > 1 else 0.0
        wait = max(retry_after_s, floor)
        if self.wait_left <= 0 or wait > self.wait_left:  # (a probe, with nothing to wait, sends one request)
            self.refused = True
            return None
        self.wait_left -= wait
        return wait

    def after_fault(self, retry_after_s: float | None = None) -> float | None:
        if self.spent >= self.retries:
            return None
        self.spent += 1
        if retry_after_s is not None and retry_after_s <= self.wait_left:
            self.wait_left -= retry_after_s
            return retry_after_s
        return backoff_s(self.spent, self.rng)

    def after_unusable_reply(self) -> float | None:
        """A reply arrived but failed validation: ask again at once (waiting does not mend a reply)."""
        if self.spent >= self.retries:
            return None
        self.spent += 1
        return 0.0


class RoleCaller:
    """Calls one role's model through ``client`` with its prompt and schema (see the module docstring)."""

    def __init__(self, role: str, client: ChatClient, cache: ReplyCache, *,
                 sleep: Callable[[float], None] = time.sleep, seed: int = 0) -> None:
        self.role = role
        self.client = client
        self.cache = cache
        self.prompt = load_prompt(role)
        self.schema_name, self.schema, self.reply_model = ROLE_SCHEMAS[role]
        self._sleep = sleep
        self._rng = random.Random(seed)

    @property
    def model(self) -> str:
        return self.client.endpoint.model

    def call(self, message: Rendered, items: int, validate: Callable[[str], T], sink: CallSink) -> T | None:
        ep = self.client.endpoint
        key = request_key(ep.model, self.role, self.prompt.version, ep.temperature, self.schema, message.text,
                          message.image_hashes)
        entry = self.cache.get(key)
        value: T | None = None
        if entry is not None:
            sink.count("model_cache_hits")
            if entry.reply is not None:
                value = self._validated(entry.reply, validate, [])
        elif self.cache.mode == "replay":
            entry = CacheEntry(None, ("cache-miss",), 0, 0, 0, 0.0)
        else:
            permit = self.client.breaker.permit()
            if permit == "refuse":
                sink.count("model_circuit_open")
                entry = CacheEntry(None, (CIRCUIT_OPEN,), 0, 0, 0, 0.0)
            else:
                probe = permit == "probe"  # one request: no retry, no wait
                tries = _Tries(0 if probe else ep.max_retries, 0.0 if probe else ep.max_retry_after_s, self._rng)
                value, entry = self._request(message, validate, sink, tries)
                self.client.breaker.record(permit, ok=value is not None, rate_limited=tries.refused)
            self.cache.put(key, entry)  # a failure is an outcome too: a replay must log it the same
        fallback = None if value is not None else (entry.faults[-1] if entry.faults else "no-reply")
        faults = entry.faults
        if isinstance(value, Parts) and value.faults:  # some roles of a combined reply fall back alone
            part_faults = tuple(f"{r}:{f}" for r, f in value.faults.items())
            faults, fallback = faults + part_faults, ",".join(part_faults)
        if fallback is not None:
            sink.count("model_fallbacks")
        record = dict(role=self.role, model=ep.model, prompt_version=self.prompt.version, key=key[:16], items=items,
                      attempts=entry.attempts, prompt_tokens=entry.prompt_tokens,
                      completion_tokens=entry.completion_tokens, latency_s=round(entry.latency_s, 6),
                      faults=faults, fallback=fallback)
        with sink.lock:
            sink.records.append(record)
        return value

    @staticmethod
    def _validated(text: str, validate: Callable[[str], T], faults: list[str]) -> T | None:
        try:
            return validate(text)
        except ModelReplyError as exc:
            faults.append(exc.fault)
            return None

    def _request(self, message: Rendered, validate: Callable[[str], T], sink: CallSink,
                 tries: _Tries) -> tuple[T | None, CacheEntry]:
        """The call's value (None: fall back) and its cache entry."""
        messages = [{"role": "system", "content": self.prompt.system}, {"role": "user", "content": message.content()}]
        faults: list[str] = []
        attempts = p_tok = c_tok = 0
        latency = 0.0
        reply: str | None = None
        value: T | None = None
        wait: float | None = None
        while True:
            if wait:
                self._sleep(wait)
            attempts += 1
            sink.count("model_requests")
            t0 = time.perf_counter()
            try:
                raw = self.client.send(messages, self.schema_name, self.schema)
            except ModelTransportError as exc:
                latency += time.perf_counter() - t0
                faults.append(exc.fault)
                if exc.rate_limited:
                    wait = tries.after_rate_limit(exc.retry_after_s or 0.0)
                else:
                    wait = tries.after_fault(exc.retry_after_s) if exc.retryable else None
            except ModelReplyError as exc:
                latency += time.perf_counter() - t0
                faults.append(exc.fault)
                wait = tries.after_unusable_reply()
            else:
                latency += raw.latency_s
                p_tok += raw.prompt_tokens
                c_tok += raw.completion_tokens
                value = self._validated(raw.text, validate, faults)
                if value is not None:
                    reply = raw.text
                    break
                wait = tries.after_unusable_reply()
            if wait is None:
                break
        return value, CacheEntry(reply, tuple(faults), attempts, p_tok, c_tok, latency)
