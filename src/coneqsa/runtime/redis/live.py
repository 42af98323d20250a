"""Live mode on Redis: the wall-clock kernel (``runtime.live``) exploring a built-in house, taking questions
from people over the ask stream and publishing what it does on the events stream.

Every message of interest goes to the events stream, which ``ask`` (for its own answer), ``watch`` and the
web console (for people) read (``live_clients``, ``coneqsa.console``); a parsed question carries the agent's
notes on what it did not understand, an answer the steps explored for it and the evidence it was read from.
``P:live:house`` says which house the agent explores and where its events begin. The ask stream's side,
with what it promises (one agent per prefix, no question taken in lost or answered twice), is
``live_intake``; what an ask entry must hold, ``live_entry``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import Any

from coneqsa.dataset.schema import Scenario
from coneqsa.methods import MethodLike, ResolvedMethod, resolve
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import EpisodeStart, QuestionAsked
from coneqsa.runtime.live import EventNotes, LiveKernel, WallClock, in_process, live_scenario
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._episodes import EpisodeConfig, run_roles, subscriptions
from coneqsa.runtime.redis._keys import Keys
from coneqsa.runtime.redis.live_intake import AskIntake
from coneqsa.runtime.redis.lockstep import RedisTransport, new_run
from coneqsa.runtime.redis.service import ensure_groups

__all__ = ["LiveKernel", "WallClock", "live_scenario", "run_live"]


def announce_house(client: Any, keys: Keys, sc: Scenario, *, seed: int, speed: float, method: str,
                   url: str = "") -> None:
    """``P:live:house``: which built-in house the agent explores, on what clock, and the events stream's last
    entry before its own first event, so a web console can draw the house and read this agent's events
    from their start (``coneqsa.console``). Nothing in it is a secret."""
    with translate(url, "announcing the live house"):
        last = client.xrevrange(keys.live("events"), count=1)
        house = {"seed": seed, "scenario": sc.id, "max_steps": sc.max_steps, "speed": speed, "method": method,
                 "started_unix": time.time(), "events_from": last[0][0].decode() if last else "0-0"}
        client.set(keys.live("house"), json.dumps(house))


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
        transport, subs = in_process(sc, method, seed, config)
    extras = EventNotes(team=method.robots > 1)

    def publish(msg: Message) -> None:
        """An event, with what people need beside the message: notes, steps, evidence, a question taken over,
        and a team's robots (who took the question, who stepped, who explored for an answered one)."""
        got = extras.observe(msg)
        if got is None:
            return
        fields: dict[str, str] = {}
        if "notes" in got:
            fields["notes"] = json.dumps(list(got["notes"]))
        if "steps" in got:
            fields["steps"] = str(got["steps"])
        if got.get("evidence"):
            fields["evidence"] = json.dumps(list(got["evidence"]))
        if "robot" in got:
            fields["robot"] = str(got["robot"])
        if "robots" in got:
            fields["robots"] = ",".join(map(str, got["robots"]))
        if isinstance(msg, QuestionAsked) and msg.qid in intake.recovered:
            fields["recovered"] = "1"
        intake.publish(msg, fields)

    kernel = LiveKernel(f"{sc.id}/{method.name}", subs, transport, on_message=publish)
    announce_house(client, keys, sc, seed=seed, speed=speed, method=method.name, url=url)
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
