"""The event kernel: a heap of messages ordered by (time, phase, sequence), in the manner of SimPy.

The kernel delivers each message to every module that subscribes to it (in the order the modules
were given; a message addressed ``to`` one module, to that one only), then queues their outboxes.
Ordering is total and deterministic: by time, then phase (``Phase``), then sequence. A consequence
emitted at the same time and phase as its cause takes the cause's sequence extended by its own index,
so one message's consequences are all handled before the next message of the moment: each decision
runs to completion, depth first. How a message reaches a module is the transport's business
(in-process here; Redis in ``runtime/redis``); how time passes is the clock's (simulated here; wall
clock in live mode).
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

from coneqsa.modules.base import Module
from coneqsa.protocol.envelope import Message, Phase
from coneqsa.protocol.messages import EpisodeDrained

__all__ = ["Clock", "FanOutTransport", "InProcessTransport", "Kernel", "SimulatedClock", "Transport"]


class Clock(Protocol):
    """How time passes between messages: the simulated clock jumps, a real-time clock waits."""

    def advance_to(self, t: float) -> None: ...


@dataclass(slots=True)
class SimulatedClock:
    now: float = 0.0

    def advance_to(self, t: float) -> None:
        self.now = max(self.now, t)


class Transport(Protocol):
    """Delivers one message to one module (by name) and returns the module's outbox."""

    def deliver(self, module: str, msg: Message) -> list[Message]: ...


class FanOutTransport(Transport, Protocol):
    """A transport that hands one message to all its subscribers at once (services working in parallel)
    and returns their outboxes in the order of ``modules``: the kernel queues them exactly as it queues
    ``deliver``'s, one subscriber after the other, so the order of everything stays the same."""

    def deliver_all(self, modules: Sequence[str], msg: Message) -> list[list[Message]]: ...


@dataclass(slots=True)
class InProcessTransport:
    modules: dict[str, Module]

    def deliver(self, module: str, msg: Message) -> list[Message]:
        return self.modules[module].handle(msg)


def _copy_with(msg: Message, update: dict[str, object]) -> Message:
    """``msg.model_copy(update=update)`` in one step (the kernel stamps every message: this is hot).

    The same object pydantic's shallow copy makes: the field dict copied and updated, the fields-set
    grown by the updated names; a message with private attributes takes pydantic's own path."""
    if getattr(msg, "__pydantic_private__", None) is not None or msg.__pydantic_extra__ is not None:
        return msg.model_copy(update=update)
    cls = type(msg)
    out = cls.__new__(cls)
    fields = msg.__dict__.copy()
    fields.update(update)
    object.__setattr__(out, "__dict__", fields)
    object.__setattr__(out, "__pydantic_extra__", None)
    object.__setattr__(out, "__pydantic_fields_set__", msg.__pydantic_fields_set__ | update.keys())
    object.__setattr__(out, "__pydantic_private__", None)
    return out


class _Entry(NamedTuple):
    """A queued message; the heap compares entries as tuples, in C. ``seq`` is unique, so the comparison
    never reaches ``msg``."""

    t: float
    phase: int
    seq: tuple[int, ...]
    msg: Message


class Kernel:
    """Runs one episode: ``run(first)`` until nothing is due, then ``EpisodeDrained``; returns the log.
    ``post`` and ``step`` are the two moves ``run`` is made of, for a driver of its own (live mode)."""

    def __init__(self, episode: str, subscriptions: Sequence[tuple[str, tuple[type[Message], ...]]],
                 transport: Transport, *, clock: Clock | None = None,
                 on_message: Callable[[Message], None] | None = None) -> None:
        self.episode = episode
        self.transport = transport
        self.clock = clock or SimulatedClock()
        self._subs: dict[str, list[str]] = {}
        for name, kinds in subscriptions:
            for k in kinds:
                self._subs.setdefault(k.model_fields["type"].default, []).append(name)
        self._heap: list[_Entry] = []
        self._count = 0
        self.log: list[Message] = []
        self.delivered = 0
        self._on_message = on_message
        # A fan-out transport takes all subscribers in one call; any other, one call per subscriber.
        self._outboxes: Callable[[Sequence[str], Message], list[list[Message]]] = getattr(
            transport, "deliver_all", self._one_by_one)

    @classmethod
    def in_process(cls, episode: str, modules: Sequence[Module], **kw) -> Kernel:
        transport = InProcessTransport({m.name: m for m in modules})
        return cls(episode, [(m.name, m.subscribes) for m in modules], transport, **kw)

    def post(self, msg: Message, cause: _Entry | None = None, index: int = 0) -> None:
        """Stamp ``msg`` (id, episode, cause) and queue it; see the module docstring for its place."""
        phase = msg.PHASE if msg.PHASE is not None else (cause.phase if cause is not None else Phase.START)
        seq = self._count
        self._count += 1
        update: dict[str, object] = {}
        if msg.t < (cause.t if cause is not None else 0.0):
            update["t"] = cause.t  # type: ignore[union-attr]
        update.update(id=f"{self.episode}#{seq}", episode=self.episode,
                      cause=None if cause is None else cause.msg.id)
        stamped = _copy_with(msg, update)
        same_moment = cause is not None and stamped.t == cause.t and phase == cause.phase
        key = (*cause.seq, index) if same_moment else (seq,)  # type: ignore[union-attr]
        heapq.heappush(self._heap, _Entry(stamped.t, int(phase), key, stamped))

    def run(self, first: Message) -> list[Message]:
        """Post ``first`` and deliver until nothing is due; then ``EpisodeDrained``, and what it causes."""
        self.post(first)
        drained = False
        while True:
            if self.step():
                continue
            if drained:
                break
            drained = True
            self.post(EpisodeDrained(t=self.clock_now()))
        return self.log

    def step(self) -> bool:
        """Deliver the next message (the clock advanced to its time) and queue what it causes; False when
        nothing is queued. ``run`` is a loop over it; live mode drives it on a wall clock."""
        if not self._heap:
            return False
        entry = heapq.heappop(self._heap)
        self.clock.advance_to(entry.t)
        self._now = entry.t
        self._deliver(entry)
        return True

    def next_due(self) -> float | None:
        """The time of the next queued message, or None when nothing is queued."""
        return self._heap[0].t if self._heap else None

    def clock_now(self) -> float:
        return getattr(self, "_now", 0.0)

    def _recipients(self, msg: Message) -> Sequence[str]:
        """The subscribers of ``msg``'s type; of an addressed message (``to``), the addressee alone (the
        others would ignore it: ``Module.handle``)."""
        subs = self._subs.get(msg.type, ())
        to = msg.__dict__.get("to")  # a field, when the type has one
        if to is None:
            return subs
        return (to,) if to in subs else ()

    def _one_by_one(self, modules: Sequence[str], msg: Message) -> list[list[Message]]:
        return [self.transport.deliver(name, msg) for name in modules]

    def _deliver(self, entry: _Entry) -> None:
        """Log ``entry``'s message, hand it to its recipients and queue their outboxes, subscriber by
        subscriber (posting touches only the heap, so when each outbox is queued changes nothing)."""
        msg = entry.msg
        if msg.LOGGED:
            self.log.append(msg)
        if self._on_message is not None:
            self._on_message(msg)
        subs = self._recipients(msg)
        if subs:
            index = 0
            for outbox in self._outboxes(subs, msg):
                for out in outbox:
                    self.post(out, entry, index)
                    index += 1
        self.delivered += 1
