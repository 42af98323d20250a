"""The console on a deployment: the live agent of a prefix (``coneqsa live``), watched over Redis.

A thread reads ``P:live:house`` (which house the agent explores, and where its events begin on the events
stream) and then the events stream from there, as ``watch`` does (``live_clients.read_events``: an entry it
cannot read is reported and skipped), folding each event into the feed. A new agent on the prefix (another
``started_unix`` in the house key) resets the picture. Questions go on the ask stream exactly as ``coneqsa ask``
puts them (``live_clients.submit``), so any number of consoles and ``ask`` clients share one agent, and all
of them see every update. The URL's password is never shown: what reaches a page or a log is ``redact``'s.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from coneqsa.console.events import Feed, House
from coneqsa.console.state import Robot
from coneqsa.runtime.live import live_scenario
from coneqsa.runtime.redis._client import connect, redact, translate
from coneqsa.runtime.redis._errors import BrokerError
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis.live_clients import read_events, submit

__all__ = ["RedisAgent"]


def _house(raw: bytes | None, prefix: str) -> tuple[House, bytes] | None:
    """The house key's content and the events stream id its agent's events follow, or None when there is
    none or it cannot be read."""
    if not raw:
        return None
    try:
        d = json.loads(raw)
        if not 0 <= int(d["seed"]) < 2**32:
            return None
        house = House(int(d["seed"]), str(d["scenario"]), float(d["speed"]), float(d["started_unix"]),
                      str(d.get("method", "")), int(d.get("max_steps", 0)), f"the live agent on prefix {prefix!r}")
        return house, str(d.get("events_from", "0-0")).encode()
    except (ValueError, KeyError, TypeError):
        return None


def _start_robot(seed: int | None) -> Robot:
    if seed is None:
        return Robot(0.0, 0.0, 0.0)
    pose = live_scenario(seed).init_pose
    return Robot(pose.x, pose.y, pose.yaw)


class RedisAgent:
    """The live agent on ``prefix`` of the Redis at ``url``."""

    def __init__(self, url: str, *, prefix: str = "coneqsa", report: Callable[[str], None] = lambda _l: None,
                 client: Any = None) -> None:
        self._url, self._keys, self._report = url, Keys(prefix), report
        self._client = client if client is not None else connect(url)
        self.feed = Feed(House(None, source=f"waiting for `coneqsa live` on prefix {prefix!r}"), _start_robot(None))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def where(self) -> str:
        return f"{redact(self._url)} prefix {self._keys.prefix!r}"

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="console-events", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)

    def ask(self, text: str, choices: Sequence[str], user: str | None) -> str:
        return submit(self._client, self._keys, text, choices, user=user, url=self._url)

    # ---------------------------------------------------------------------------------- the reading thread
    def _read_house(self) -> tuple[House, bytes] | None:
        with translate(self._url, "reading the live house"):
            return _house(self._client.get(self._keys.live("house")), self._keys.prefix)

    def _say_whether_live(self, house: House | None) -> None:
        """A line on every page while no agent holds the prefix's lease (the picture is then the last one's)."""
        with translate(self._url, "reading the live agent's lease"):
            alive = bool(self._client.exists(self._keys.live("agent")))
        notice = "" if alive or house is None else (
            f"no `coneqsa live` holds prefix {self._keys.prefix!r} now: this is what the last agent did")
        if notice != self.feed.notice and not self.feed.notice.startswith("the broker"):
            self.feed.say(notice)

    def _run(self) -> None:
        house: House | None = None
        cursor = b"0-0"
        checked = 0.0
        down = False
        while not self._stop.is_set():
            try:
                if house is None or time.monotonic() - checked > 1.0:
                    checked = time.monotonic()
                    now = self._read_house()
                    if now is not None and (house is None or now[0].started_unix != house.started_unix):
                        house, cursor = now
                        self.feed.reset(house, _start_robot(house.seed))
                    self._say_whether_live(house)
                    if house is None:
                        self._stop.wait(0.5)
                        continue
                with translate(self._url, "reading the events stream"):
                    cursor, events = read_events(self._client, self._keys.live("events"), cursor, self._report,
                                                 block_ms=250)
                for ev in events:
                    self.feed.publish(ev)
                if down:
                    down = False
                    self.feed.say("")
            except BrokerError as exc:
                if not down:
                    down = True
                    self.feed.say(f"the broker cannot be reached ({str(exc).splitlines()[0][:200]}); retrying")
                self._stop.wait(1.0)
