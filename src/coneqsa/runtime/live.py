"""Live mode without a broker: the kernel on a wall clock, the built-in house it explores, and what people
see of each event beside its message.

``LiveKernel`` is the event kernel with a real-time clock (SimPy's ``rt`` idea): it waits for the
wall-clock moment of the next message, and while it waits it takes questions from an intake, each posted at
the current simulated time (a step of ``step_seconds`` lasts ``step_seconds/speed`` wall seconds). The
modules are the embedded runtime's, built by ``runtime.assembly`` (``in_process``). ``coneqsa live`` drives
it with Redis carrying the questions and events (``runtime.redis.live``); ``coneqsa console --house N``
drives it in one process (``coneqsa.console``). ``EventNotes`` adds what a person needs beside an event:
the notes on what the agent did not understand of a question, the steps explored for an answer and the
evidence the answer was read from. It only watches messages; nothing it computes reaches a module.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from coneqsa.dataset.schema import DUMMY_CHOICE, InitPose, Question, Scenario
from coneqsa.methods import ResolvedMethod
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.evidence import EvidenceSnapshot
from coneqsa.protocol.messages import (
    Answered,
    EpisodeDrained,
    EvidenceProvided,
    Preempted,
    QuestionAsked,
    QuestionParsed,
    Selected,
    StepTaken,
)
from coneqsa.reasoning.understanding import Understanding
from coneqsa.runtime.assembly import build_module, module_roles
from coneqsa.runtime.embedded import Toolkit, episode
from coneqsa.runtime.kernel import InProcessTransport, Kernel, Transport
from coneqsa.runtime.live_events import EVENT_TYPES, LiveEvent
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.scenegen import generate_scene

__all__ = ["EVENT_TYPES", "EventNotes", "Intake", "LiveEvent", "LiveKernel", "WallClock", "evidence_lines",
           "in_process", "live_scenario"]

@dataclass(slots=True)
class WallClock:
    """Simulated seconds from the wall clock: ``speed`` simulated seconds pass per wall second."""

    speed: float = 10.0
    start: float = 0.0

    def __post_init__(self) -> None:
        self.start = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self.start) * self.speed

    def advance_to(self, t: float) -> None:
        """The kernel's ``Clock``: live mode waits in ``LiveKernel`` instead, so this never sleeps."""

    def wall_until(self, t: float) -> float:
        return max(0.0, t / self.speed - (time.monotonic() - self.start))


Intake = Callable[[float], list[QuestionAsked]]


class LiveKernel(Kernel):
    """The kernel driven on a wall clock (``Kernel.step`` when a message is due), with questions arriving
    from outside while it waits."""

    def run_live(self, first: Message, intake: Intake, clock: WallClock, *, stop: Callable[[], bool]) -> list[Message]:
        self.post(first)
        closing, polled = False, -1.0
        while True:
            due = self.next_due()
            wait = min(clock.wall_until(due) if due is not None else 0.5, 0.5)
            asked: list[QuestionAsked] = []
            if not closing and (wait > 0 or time.monotonic() - polled > 0.02):
                asked, polled = intake(wait), time.monotonic()
            now = max(clock.now(), self.clock_now())
            for q in asked:
                self.post(q.model_copy(update={"t": now}))
            if asked:
                continue
            if not closing and stop():
                closing = True
                self.post(EpisodeDrained(t=now))
                continue
            if due is None:
                if closing:
                    return self.log
                continue
            if clock.now() + 1e-9 < due and not closing:
                continue
            self.step()


def live_scenario(seed: int) -> Scenario:
    """A built-in house with the agent in the hallway; the one placeholder question is never asked."""
    spec = generate_scene(seed)
    grid = NavGrid.from_scene(spec)
    hall = next((r for r in spec.rooms if r.type == "hallway"), spec.rooms[0])
    x0, y0, x1, y1 = hall.rect
    fx, fy = grid.nearest_free((x0 + x1) / 2, (y0 + y1) / 2)
    placeholder = Question(id="placeholder", text="Is there a chair?", choices=("Yes", "No", DUMMY_CHOICE,
                           DUMMY_CHOICE), answer="A", urgency=0.1, arrival_s=0.0, category="existence")
    return Scenario(id=f"live-{seed}", scene=spec, max_steps=int(3 * math.sqrt(grid.navigable_area_m2)),
                    init_pose=InitPose(x=fx, y=fy, yaw=0.0), questions=(placeholder,))


def in_process(sc: Scenario, method: ResolvedMethod, seed: int,
               config: Any = None) -> tuple[Transport, list[tuple[str, tuple]]]:
    """The episode's modules in this process (the generator aside: people ask the questions)."""
    ep = episode(sc, method, Toolkit(config), seed=seed)
    modules = [build_module(role, ep) for role in module_roles(method.robots) if role != "generator"]
    return InProcessTransport({x.name: x for x in modules}), [(x.name, x.subscribes) for x in modules]


def _track_line(label: str, room: str | None, conf: float, views: int, attributes: dict[str, tuple[str, float]]) -> str:
    where = f" in the {room}" if room else ""
    attrs = "".join(f", {k} {v} ({share:.0%})" for k, (v, share) in sorted(attributes.items()))
    return f"saw a {label}{where}: confidence {conf:.2f} over {views} view{'s' if views != 1 else ''}{attrs}"


def evidence_lines(parsed: QuestionParsed | None, snap: EvidenceSnapshot, limit: int = 3) -> tuple[str, ...]:
    """What an answer was read from, in a few lines for people: the remembered objects the question is about
    (best first), or that none was seen and which rooms were looked at, and the best-matching view."""
    wanted = set(parsed.targets) | {x for x in (parsed.object, parsed.landmark) if x} if parsed is not None else set()
    tracks = sorted((t for t in snap.tracks if t.label in wanted), key=lambda t: (-t.confidence, t.track_id))
    lines = [_track_line(t.label, t.room, t.confidence, t.n_views, dict(t.attributes)) for t in tracks[:limit]]
    if not lines and wanted:
        rooms = sorted(snap.views_per_room.items(), key=lambda kv: (-kv[1], kv[0]))[:4]
        looked = ", ".join(f"{r} ({n} view{'s' if n != 1 else ''})" for r, n in rooms) or "nowhere yet"
        lines.append(f"no {' or '.join(sorted(wanted))} in memory; looked at: {looked}")
    if snap.items:
        best = snap.items[0]
        lines.append(f"best view: step {best.step} in the {best.room}: {best.caption}"[:200])
    return tuple(lines)


class EventNotes:
    """What people see beside a live event, from the messages the kernel delivers (``observe`` each one):
    ``notes`` on a parsed question, ``steps`` and ``evidence`` on an answer, as strings (the events stream's
    fields), and a team's ``robot`` (on a selection, preemption or step) and ``robots`` (on an answer: who
    explored for it). A pure function of the messages seen; it never reaches a module."""

    def __init__(self, understanding: Understanding | None = None, *, team: bool = False) -> None:
        self._understanding = understanding or Understanding()
        self._team = team
        self._explorers: dict[str, set[int]] = {}
        self._steps: Counter[str] = Counter()
        self._parsed: dict[str, QuestionParsed] = {}
        self._evidence: dict[str, tuple[str, ...]] = {}

    def observe(self, msg: Message) -> dict[str, Any] | None:
        """The extras of ``msg`` when it is an event people see (``EVENT_TYPES``; maybe empty), else None:
        ``notes`` (a tuple of lines), ``steps`` (an int), ``evidence`` (a tuple of lines)."""
        if isinstance(msg, EvidenceProvided):
            if msg.to == "answering" and msg.purpose.startswith("answer:") and msg.snapshots:
                qid = msg.purpose.removeprefix("answer:")
                self._evidence[qid] = evidence_lines(self._parsed.get(qid), msg.snapshots[0])
            return None
        if msg.type not in EVENT_TYPES:
            return None
        extra: dict[str, Any] = {}
        if self._team and isinstance(msg, Selected | Preempted | StepTaken):
            extra["robot"] = msg.robot
        if isinstance(msg, QuestionParsed):
            self._parsed[msg.qid] = msg
            if notes := self._understanding.notes(msg):
                extra["notes"] = tuple(notes)
        elif isinstance(msg, StepTaken):
            self._steps[msg.qid] += 1
            self._explorers.setdefault(msg.qid, set()).add(msg.robot)
        elif isinstance(msg, Answered):
            extra["steps"] = self._steps.pop(msg.qid, 0)
            explorers = self._explorers.pop(msg.qid, set())
            if self._team:
                extra["robots"] = tuple(sorted(explorers))
            extra["evidence"] = self._evidence.pop(msg.qid, ())
            self._parsed.pop(msg.qid, None)
        return extra
