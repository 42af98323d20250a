"""The console's update feed: every change to the picture, numbered, kept, and handed to each page's stream.

A source (the agent in this process, or the events stream of a live agent on Redis) ``publish``es events
from its own thread; the feed folds each into the ``Board`` and keeps the change under the next sequence
number (1, 2, ...). A page's stream asks for the changes after the last number it holds, so a page that
reconnects (SSE ``Last-Event-ID``) gets exactly what it missed, in order, none twice; a page that holds
nothing, or a number from before what the feed still keeps or from another console process (``epoch``),
gets the whole picture first (a snapshot numbered with the last change it includes). A new agent on the
deployment (``reset``) is a change too: the whole new picture, under the next number.
"""

from __future__ import annotations

import asyncio
import os
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

from coneqsa.console.state import Board, Robot
from coneqsa.runtime.live_events import LiveEvent

__all__ = ["Feed", "House", "Resume", "Update", "parse_event_id"]


@dataclass(frozen=True, slots=True)
class House:
    """What the console shows the agent exploring: the built-in house's seed, its scenario, the clock
    (``speed`` simulated seconds per wall second from ``started_unix``), the method; ``None`` fields while
    no agent has said."""

    seed: int | None
    scenario: str = ""
    speed: float = 10.0
    started_unix: float = 0.0
    method: str = ""
    max_steps: int = 0
    source: str = ""  # in words: "this process", "the live agent on prefix 'coneqsa'"

    def view(self) -> dict[str, Any]:
        return {"seed": self.seed, "scenario": self.scenario, "speed": self.speed, "started_unix": self.started_unix,
                "method": self.method, "max_steps": self.max_steps, "source": self.source}


@dataclass(frozen=True, slots=True)
class Update:
    """One numbered change (``kind`` ``"update"``) or the whole picture (``"snapshot"``, ``"reset"``)."""

    seq: int
    kind: str
    data: dict[str, Any]


@dataclass(frozen=True, slots=True)
class Resume:
    """Where a stream starts: the snapshot to send first (or None), then the changes after ``after``."""

    snapshot: Update | None
    after: int


def parse_event_id(raw: str | None, epoch: str) -> int | None:
    """The sequence number of an event id ``<epoch>-<seq>`` of this console, or None (absent, malformed, or
    another console process's: its numbers mean nothing here)."""
    if not raw:
        return None
    head, _, tail = raw.strip().rpartition("-")
    if head != epoch or not tail.isdigit() or len(tail) > 12:
        return None
    return int(tail)


class Feed:
    """The board and its numbered changes; thread-safe to publish into, awaited by async streams."""

    def __init__(self, house: House, robot: Robot, *, keep: int = 100_000) -> None:
        self.epoch = f"{os.getpid():x}{time.time_ns() & 0xFFFFFFFF:08x}"  # tells two console processes apart
        self._lock = threading.Lock()
        self._house = house
        self._board = Board(robot)
        self._updates: deque[Update] = deque(maxlen=keep)
        self._seq = 0
        self._waiters: set[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = set()
        self.notice: str = ""
        self.closed = False

    # -------------------------------------------------------------------------------- writers (any thread)
    def publish(self, ev: LiveEvent) -> int:
        """Fold ``ev`` into the board; the number of the change."""
        with self._lock:
            change = self._board.apply(ev)
            seq = self._push("update", change)
        self._wake()
        return seq

    def reset(self, house: House, robot: Robot) -> int:
        """A new agent (a new house, or the same house afresh): the whole new picture as the next change."""
        with self._lock:
            self._house, self._board = house, Board(robot)
            seq = self._push("reset", self._picture())
        self._wake()
        return seq

    def say(self, notice: str) -> int:
        """A line for every page (the agent stopped, the broker is unreachable); '' clears it."""
        with self._lock:
            self.notice = notice
            seq = self._push("update", {"notice": notice})
        self._wake()
        return seq

    def close(self) -> None:
        """The console is stopping: every stream waiting on the feed ends now, instead of at its next ping."""
        self.closed = True
        self._wake()

    def _push(self, kind: str, data: dict[str, Any]) -> int:
        self._seq += 1
        self._updates.append(Update(self._seq, kind, data))
        return self._seq

    def _picture(self) -> dict[str, Any]:
        return {"house": self._house.view(), "notice": self.notice, "server_unix": time.time(), **self._board.view()}

    def _wake(self) -> None:
        with self._lock:
            waiters = list(self._waiters)
        for loop, event in waiters:
            try:
                loop.call_soon_threadsafe(event.set)
            except RuntimeError:  # that loop is closed: its stream is gone
                with self._lock:
                    self._waiters.discard((loop, event))

    # ------------------------------------------------------------------------------------------- readers
    @property
    def house(self) -> House:
        return self._house

    @property
    def seq(self) -> int:
        return self._seq

    def snapshot(self) -> Update:
        """The whole picture, numbered with the last change it includes."""
        with self._lock:
            return Update(self._seq, "snapshot", self._picture())

    def resume(self, last: int | None) -> Resume:
        """Where a stream holding change ``last`` (None: nothing) starts: nothing to send first when the feed
        still keeps every change after it, else the snapshot."""
        with self._lock:
            first = self._updates[0].seq if self._updates else self._seq + 1
            if last is not None and first - 1 <= last <= self._seq:
                return Resume(None, last)
            return Resume(Update(self._seq, "snapshot", self._picture()), self._seq)

    def after(self, seq: int, limit: int = 500) -> list[Update]:
        """The changes numbered above ``seq``, oldest first, at most ``limit``."""
        with self._lock:
            if seq >= self._seq:
                return []
            start = max(0, len(self._updates) - (self._seq - seq))
            return [self._updates[i] for i in range(start, min(len(self._updates), start + limit))]

    async def wait_after(self, seq: int, timeout_s: float) -> list[Update]:
        """The changes above ``seq``, waiting up to ``timeout_s`` for one (empty after the wait)."""
        loop = asyncio.get_running_loop()
        event = asyncio.Event()
        waiter = (loop, event)
        with self._lock:
            self._waiters.add(waiter)
        try:
            got = self.after(seq)
            if got or self.closed:
                return got
            try:
                await asyncio.wait_for(event.wait(), timeout_s)
            except TimeoutError:
                return []
            return self.after(seq)
        finally:
            with self._lock:
                self._waiters.discard(waiter)

