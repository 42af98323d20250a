"""Live mode: the same modules on a wall clock, exploring a built-in house, taking questions from people.

``LiveKernel`` is the event kernel with a real-time clock (SimPy's ``rt`` idea): it waits for the
wall-clock moment of the next message, and while it waits it takes questions from the ask stream,
each posted at the current simulated time (a step of ``step_seconds`` lasts ``step_seconds/speed``
wall seconds). Every message of interest goes to the events stream, which ``ask`` (for its own
answer) and ``watch`` (for people) read (``live_clients``); a parsed question carries the agent's
notes on what it did not understand, an answer the steps explored for it. The ask stream's side,
with what it promises (one agent per prefix, no question taken in lost or answered twice), is
``live_intake``; what an ask entry must hold, ``live_entry``.
"""

from __future__ import annotations

import json
import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from coneqsa.dataset.schema import DUMMY_CHOICE, InitPose, Question, Scenario
from coneqsa.methods import MethodLike, ResolvedMethod, resolve
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import (
    Answered,
    EpisodeDrained,
    EpisodeStart,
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
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._episodes import EpisodeConfig, run_roles, subscriptions
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis.live_clients import EVENT_TYPES
from coneqsa.runtime.redis.live_intake import AskIntake
from coneqsa.runtime.redis.lockstep import RedisTransport, new_run
from coneqsa.runtime.redis.service import ensure_groups
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.scenegen import generate_scene

__all__ = ["LiveKernel", "WallClock", "live_scenario", "run_live"]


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


def _in_process(sc: Scenario, method: ResolvedMethod, seed: int,
                config: Any = None) -> tuple[Transport, list[tuple[str, tuple]]]:
    """The episode's modules in this process (the generator aside: people ask the questions)."""
    ep = episode(sc, method, Toolkit(config), seed=seed)
    modules = [build_module(role, ep) for role in module_roles(method.robots) if role != "generator"]
    return InProcessTransport({x.name: x for x in modules}), [(x.name, x.subscribes) for x in modules]


def _on_services(client: Any, keys: Keys, sc: Scenario, method: ResolvedMethod, seed: int, url: str,
                 ttl_s: int, config: Any = None) -> tuple[RedisTransport, list[tuple[str, tuple]], list[str]]:
    """The episode on the services of ``keys.prefix`` (`coneqsa serve all`), as a lockstep run of its own:
    its config in Redis, the kernel's transport over the streams; and the run's keys, to delete at the end."""
    run = new_run(client, keys, url)
    episode = EpisodeConfig.of(method, sc, seed, config)
    roles = run_roles(method.robots)
    ensure_groups(client, keys, url, roles)
    with translate(url, "writing the live episode config"):
        client.set(keys.episode(run, episode.episode), episode.model_dump_json(), ex=ttl_s)
    run_keys = [keys.episode(run, episode.episode), keys.reply(run, episode.episode),
                keys.calls(run, episode.episode), *(keys.log(run, episode.episode, r) for r in roles)]
    subs = [(r, kinds) for r, kinds in subscriptions(method.robots) if r != "generator"]
    return RedisTransport(client, keys, run, episode.episode, url=url), subs, run_keys


def run_live(client: Any, keys: Keys, *, seed: int = 0, speed: float = 10.0, method: MethodLike = "coneqsa",
             duration_s: float | None = None, url: str = "", say: Callable[[str], None] = print,
             stop: Callable[[], bool] = lambda: False, services: bool = False,
             ttl_s: int = 24 * 3600, config: Any = None, lease_s: float = 5.0,
             robots: int | None = None) -> list[Message]:
    """Explore scene ``seed`` until ``duration_s`` (wall) or ``stop()``, answering asked questions; the
    modules run in this process, or with ``services`` on `coneqsa serve all` (same prefix). ``config`` (a
    ``ConeqsaConfig``) puts reasoning roles on models, as in ``run`` and ``bench``. ``method``: a name, a
    method file or a spec (resolved first: a bad one fails before anything starts). Questions a previous
    agent of the prefix took in and did not answer are taken in first; those still open when this one
    stops stay for the next (``live_intake``). ``robots``: the team exploring the house (None: the method's;
    a team's events say which robot took which question)."""
    resolved = resolve(method)
    if robots is not None:
        resolved = resolved.with_robots(robots)
    intake = AskIntake(client, keys, url=url, say=say, lease_s=lease_s)
    intake.start()  # before the (slow) modules: a second agent on the prefix is refused at once
    try:
        return _explore(client, keys, intake, seed=seed, speed=speed, method=resolved, duration_s=duration_s,
                        url=url, say=say, stop=stop, services=services, ttl_s=ttl_s, config=config)
    finally:
        if intake.open:
            say(f"live: {len(intake.open)} question(s) taken in and not answered yet, kept for the next "
                f"`coneqsa live` on prefix {keys.prefix!r}: " + ", ".join(intake.open[:10]))
        intake.close()


def _explore(client: Any, keys: Keys, intake: AskIntake, *, seed: int, speed: float, method: ResolvedMethod,
             duration_s: float | None, url: str, say: Callable[[str], None], stop: Callable[[], bool],
             services: bool, ttl_s: int, config: Any) -> list[Message]:
    sc = live_scenario(seed)
    run_keys: list[str] = []
    if services:
        transport, subs, run_keys = _on_services(client, keys, sc, method, seed, url, ttl_s, config)
    else:
        transport, subs = _in_process(sc, method, seed, config)
    understanding = Understanding()
    steps: Counter[str] = Counter()
    explorers: dict[str, set[int]] = {}
    team = method.robots > 1

    def publish(msg: Message) -> None:
        """An event, with what people need beside the message: notes, steps, a question taken over, and a
        team's robot (who took the question, who stepped, who explored for an answered one)."""
        if msg.type not in EVENT_TYPES:
            return
        extra: dict[str, str] = {}
        if team and isinstance(msg, Selected | Preempted | StepTaken):
            extra["robot"] = str(msg.robot)
        if isinstance(msg, QuestionParsed) and (notes := understanding.notes(msg)):
            extra["notes"] = json.dumps(list(notes))
        elif isinstance(msg, StepTaken):
            steps[msg.qid] += 1
            explorers.setdefault(msg.qid, set()).add(msg.robot)
        elif isinstance(msg, Answered):
            extra["steps"] = str(steps.pop(msg.qid, 0))
            if team:
                extra["robots"] = ",".join(map(str, sorted(explorers.pop(msg.qid, set()))))
        elif isinstance(msg, QuestionAsked) and msg.qid in intake.recovered:
            extra["recovered"] = "1"
        intake.publish(msg, extra)

    kernel = LiveKernel(f"{sc.id}/{method.name}", subs, transport, on_message=publish)
    t_end = None if duration_s is None else time.monotonic() + duration_s
    where = f"on the services of prefix {keys.prefix!r}" if services else "in this process"
    say(f"live: exploring scene {seed} ({sc.id}) {where}, {speed:g} simulated s per wall s; waiting for questions")
    try:
        return kernel.run_live(EpisodeStart(scenario=sc.id, max_steps=sc.max_steps), intake.take, WallClock(speed),
                               stop=lambda: stop() or (t_end is not None and time.monotonic() > t_end))
    finally:
        if isinstance(transport, RedisTransport):
            transport.close()
        if run_keys:
            with translate(url, "cleaning up the live episode"):
                client.delete(*run_keys)
