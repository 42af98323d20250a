"""``coneqsa serve``: run module roles as services on Redis (registered by ``coneqsa.cli`` in one line).

``serve ROLE`` runs one consumer of one role in this process; ``serve all`` supervises one child
process per role and restarts a child that dies. The Redis URL comes from ``--redis`` or the
``CONEQSA_REDIS`` environment variable and is passed to children through the environment, so
credentials never appear on a command line or in the output.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from coneqsa.logline import log_line

__all__ = ["ask", "live", "serve", "watch", "worker"]

_ENV = "CONEQSA_REDIS"


# Help text is rich markup: square brackets would be read as tags, so the URL's optional parts are in words.
_Redis = Annotated[str, typer.Option("--redis", envvar=_ENV, show_default=False,
                   help="Redis URL: redis://host:port/db (optionally user:password@ before the host), rediss:// "
                   "for TLS, unix:///path.sock; printed with the password as ***.")]
_Prefix = Annotated[str, typer.Option(help="Key prefix of the deployment.")]


def serve(
    role: Annotated[str, typer.Argument(help="A module role (memory, generator, body, parser, finishing, pool, "
                                        "planner, stopping, answering; body1, body2, ... for a team's other "
                                        "robots) or 'all' (one process each).")],
    redis: _Redis,
    prefix: Annotated[str, typer.Option(help="Key prefix of the deployment (coordinators must use the same).")]
    = "coneqsa",
    claim_idle_ms: Annotated[int, typer.Option(min=100, help="Reclaim a dead consumer's entries after this idle "
                                               "time.")] = 5000,
    max_failures: Annotated[int, typer.Option(min=1, help="Dead-letter a message whose handler failed this "
                                              "often.")] = 3,
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log every replay and failure.")] = False,
    robots: Annotated[int, typer.Option("--robots", min=1, max=8, help="With 'all': the largest team the services "
                                        "serve (a body service per robot: body, body1, ...).")] = 1,
) -> None:
    """Run module roles as services over Redis Streams (lockstep coordinators: `coneqsa bench --runtime redis`)."""
    from coneqsa.runtime.redis._client import connect, redact
    from coneqsa.runtime.redis._episodes import ALL_ROLES, run_roles
    from coneqsa.runtime.redis._errors import BrokerError
    from coneqsa.runtime.redis._keys import Keys

    if role != "all" and role not in ALL_ROLES:
        raise BrokerError(f"unknown role {role!r}; known: all, {', '.join(run_roles())}, and body1 to "
                          f"body{len(ALL_ROLES) - len(run_roles())} for a team's other robots")
    keys = Keys(prefix)
    client = connect(redis)
    extra = ["--claim-idle-ms", str(claim_idle_ms), "--max-failures", str(max_failures), "--prefix", prefix]
    if role == "all":
        _supervise(list(run_roles(robots)), redis, [*extra, *(["--verbose"] if verbose else [])])
        return
    from coneqsa.runtime.redis.service import Service, ServiceConfig

    config = ServiceConfig(claim_idle_ms=claim_idle_ms, max_failures=max_failures)
    service = Service(role, client, keys, config=config, url=redis,
                      log=log_line if verbose else (lambda line: log_line(line) if "dead-lettered" in line else None))
    signal.signal(signal.SIGTERM, lambda *_: service.stop())
    log_line(f"{role}: serving on {redact(redis)} prefix {prefix!r} as {service.consumer}")
    with contextlib.suppress(KeyboardInterrupt):
        service.serve()
    log_line(f"{role}: stopped after {service.handled} message(s), {service.dead_lettered} dead-lettered")


def _supervise(roles: list[str], url: str, extra: list[str]) -> None:
    """One child per role; a child that exits while we are not stopping is restarted after a second."""
    env = {**os.environ, _ENV: url}
    stopping = False

    def start(role: str) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "serve", role, *extra], env=env)

    def stop(*_: object) -> None:
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    children = {r: start(r) for r in roles}
    log_line(f"all: {len(children)} services started: " + ", ".join(f"{r}={p.pid}" for r, p in children.items()))
    while not stopping:
        time.sleep(0.2)
        for r, p in list(children.items()):
            if p.poll() is not None and not stopping:
                log_line(f"all: {r} (pid {p.pid}) exited with {p.returncode}; restarting")
                time.sleep(1.0)
                children[r] = start(r)
    for p in children.values():
        if p.poll() is None:
            p.terminate()
    for p in children.values():
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()


def live(
    redis: _Redis,
    scene: Annotated[int, typer.Option(help="Seed of the built-in house to explore.")] = 0,
    speed: Annotated[float, typer.Option(min=0.1, help="Simulated seconds per wall second (a step is 10 s).")]
    = 10.0,
    duration: Annotated[float | None, typer.Option(min=0.0, help="Stop after this many wall seconds.")] = None,
    prefix: _Prefix = "coneqsa",
    services: Annotated[bool, typer.Option("--services", help="Run the modules on `coneqsa serve all` (same "
                                           "prefix) instead of in this process.")] = False,
    config: Annotated[Path | None, typer.Option("--config", help="coneqsa.toml: which reasoning roles run on "
                                                "models.")] = None,
    method: Annotated[str, typer.Option("--method", "-m", help="The method the agent runs: a name (see `coneqsa "
                                        "methods`) or a method file (*.toml).")] = "coneqsa",
    robots: Annotated[int, typer.Option("--robots", min=1, max=8, help="Robots exploring the house as a team "
                                        "(with --services: `coneqsa serve all --robots N` at least).")] = 1,
) -> None:
    """Explore a built-in house on the wall clock, answering questions sent with `coneqsa ask` (one agent per
    prefix; questions it took in and did not answer are answered by the next one)."""
    from coneqsa.methods import resolve
    from coneqsa.runtime.redis._client import connect
    from coneqsa.runtime.redis._keys import Keys
    from coneqsa.runtime.redis.live import run_live

    chosen = resolve(method).with_robots(robots)  # before connecting: a bad method or team is one line
    cfg = None
    if config is not None:  # checked before connecting: a bad file is one line, and no Redis is touched
        from coneqsa.reasoning.openai.backends import read_config

        cfg = read_config(config)
    client = connect(redis)
    stopping = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stopping.update(now=True))
    signal.signal(signal.SIGINT, lambda *_: stopping.update(now=True))
    log = run_live(client, Keys(prefix), seed=scene, speed=speed, duration_s=duration, url=redis, say=log_line,
                   stop=lambda: stopping["now"], services=services, config=cfg, method=chosen)
    answered = sum(1 for e in log if e.type == "answered")
    log_line(f"live: stopped; {answered} question(s) answered")


def ask(
    text: Annotated[str, typer.Argument(help="The question, e.g. 'Is the stove on?'.")],
    redis: _Redis,
    choices: Annotated[str, typer.Option(help="2 to 4 comma-separated choices.")] = "Yes,No",
    user: Annotated[str | None, typer.Option(help="Who asks (letters, digits, '_', '.', '-').")] = None,
    timeout: Annotated[float, typer.Option(min=0.1, help="Seconds to wait for the answer.")] = 120.0,
    prefix: _Prefix = "coneqsa",
) -> None:
    """Ask the live agent a question; print the answer, its confidence, how it came, and what the agent did
    not understand of the question."""
    from coneqsa.runtime.redis._client import connect
    from coneqsa.runtime.redis._keys import Keys
    from coneqsa.runtime.redis.live_clients import ask as ask_question
    from coneqsa.runtime.redis.live_clients import reply_lines
    from coneqsa.runtime.redis.live_entry import check_question

    opts = [c.strip() for c in choices.split(",")]
    check_question(text, opts, user)  # before connecting: a bad question is refused at once
    reply = ask_question(connect(redis), Keys(prefix), text, opts, user=user, timeout_s=timeout, url=redis,
                         report=log_line)
    for line in reply_lines(reply):
        print(line, flush=True)


def watch(
    redis: _Redis,
    prefix: _Prefix = "coneqsa",
    timeout: Annotated[float | None, typer.Option(min=0.1, help="Stop after this many seconds.")] = None,
    steps: Annotated[bool, typer.Option("--steps", help="Also print every exploration step.")] = False,
) -> None:
    """Print arrivals, priorities, selections, preemptions and answers of the live agent as they happen."""
    from coneqsa.runtime.redis._client import connect
    from coneqsa.runtime.redis._keys import Keys
    from coneqsa.runtime.redis.live_clients import watch as watch_events

    with contextlib.suppress(KeyboardInterrupt):
        watch_events(connect(redis), Keys(prefix), say=lambda line: print(line, flush=True), timeout_s=timeout,
                     url=redis, steps=steps, report=log_line)


def worker(
    redis: _Redis,
    prefix: _Prefix = "coneqsa",
    claim_idle_ms: Annotated[int, typer.Option(min=200, help="Rerun a dead worker's episode after this idle "
                                               "time.")] = 10_000,
) -> None:
    """Run whole episodes from the jobs stream for `coneqsa bench --executor workers`."""
    from coneqsa.runtime.redis._client import connect, redact
    from coneqsa.runtime.redis._keys import Keys
    from coneqsa.runtime.redis.workers import Worker

    w = Worker(connect(redis), Keys(prefix), claim_idle_ms=claim_idle_ms, url=redis, log=log_line)
    signal.signal(signal.SIGTERM, lambda *_: setattr(w, "stopped", True))
    log_line(f"worker: serving on {redact(redis)} prefix {prefix!r} as {w.name}")
    with contextlib.suppress(KeyboardInterrupt):
        w.serve()
    log_line(f"worker: stopped after {w.done} episode(s)")
