"""The console's agent in this process, with no broker: the wall-clock kernel of ``coneqsa live`` on a
built-in house, stepping on its own clock in a thread of its own, with the embedded runtime's modules.

Questions from the page go through the live agent's own admission (``live_entry.admit``: the checks of
``coneqsa ask`` and of the ask stream) into the kernel's intake; every event the agent emits, with its notes,
steps and evidence (``runtime.live.EventNotes``), goes into the feed. An agent that fails says so on every
page; the server goes on.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections.abc import Sequence
from dataclasses import replace

from coneqsa.console.events import Feed, House
from coneqsa.console.state import Robot
from coneqsa.errors import Problem, ValidationError
from coneqsa.methods import MethodLike, resolve
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import EpisodeStart, QuestionAsked
from coneqsa.runtime.live import EventNotes, LiveEvent, LiveKernel, WallClock, in_process, live_scenario
from coneqsa.runtime.redis.live_entry import admit, check_question

__all__ = ["EmbeddedAgent"]


class EmbeddedAgent:
    """Built-in house ``seed`` explored by ``method`` at ``speed`` simulated seconds per wall second."""

    def __init__(self, seed: int, *, speed: float = 10.0, method: MethodLike = "coneqsa",
                 config: object = None) -> None:
        resolved = resolve(method)
        self._scenario = live_scenario(seed)
        transport, subs = in_process(self._scenario, resolved, seed, config)
        self._kernel = LiveKernel(f"{self._scenario.id}/{resolved.name}", subs, transport, on_message=self._on)
        self._speed = speed
        self.feed = Feed(House(seed, self._scenario.id, speed, 0.0, resolved.name, self._scenario.max_steps,
                               "the agent in this process"), self._start_pose())
        self._notes = EventNotes()
        self._asked: queue.Queue[QuestionAsked] = queue.Queue()
        self._lock = threading.Lock()
        self._qids = 0
        self._seen: set[str] = set()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def start(self) -> None:
        """The agent's clock starts now (the pages' clock with it), in a thread of its own."""
        clock = WallClock(self._speed)
        self.feed.reset(replace(self.feed.house, started_unix=time.time()), self._start_pose())
        self._thread = threading.Thread(target=self._run, args=(clock,), name="console-agent", daemon=True)
        self._thread.start()

    def _start_pose(self) -> Robot:
        pose = self._scenario.init_pose
        return Robot(pose.x, pose.y, pose.yaw)

    def stop(self, timeout_s: float = 10.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)

    def ask(self, text: str, choices: Sequence[str], user: str | None) -> str:
        check_question(text, choices, user)
        with self._lock:
            self._qids += 1
            qid = f"{user or 'q'}-{self._qids}"
            fields = {b"qid": qid.encode(), b"text": text.encode(), b"choices": json.dumps(list(choices)).encode()}
            if user is not None:
                fields[b"user"] = user.encode()
            got = admit(fields, self._seen)
            if isinstance(got, list):  # the checks above passed, so only the id can be wrong here
                raise ValidationError("question refused", [Problem("question", p.field, p.reason) for p in got])
            self._seen.add(qid)
        if self._stop.is_set() or self.error is not None:
            raise ValidationError("question refused", [Problem("question", "(agent)", "the agent has stopped")])
        self._asked.put(got)
        return qid

    # ----------------------------------------------------------------------------------- the agent's thread
    def _intake(self, wait_s: float) -> list[QuestionAsked]:
        out: list[QuestionAsked] = []
        try:
            out.append(self._asked.get(timeout=max(wait_s, 0.001)))
        except queue.Empty:
            return out
        while True:
            try:
                out.append(self._asked.get_nowait())
            except queue.Empty:
                return out

    def _on(self, msg: Message) -> None:
        extra = self._notes.observe(msg)
        if extra is not None:
            self.feed.publish(LiveEvent(msg.id, msg, notes=extra.get("notes", ()), steps=extra.get("steps"),
                                        evidence=extra.get("evidence", ())))

    def _run(self, clock: WallClock) -> None:
        sc = self._scenario
        try:
            self._kernel.run_live(EpisodeStart(scenario=sc.id, max_steps=sc.max_steps), self._intake, clock,
                                  stop=self._stop.is_set)
        except Exception as exc:  # the agent is gone; the pages say so and the server stays up
            self.error = exc
            self.feed.say(f"the agent stopped: {type(exc).__name__}: {str(exc).splitlines()[0][:200]}")
