"""``coneqsa console``: the web console, on a built-in house in this process or on a live agent over Redis."""

from __future__ import annotations

import contextlib
from typing import Annotated

import typer

from coneqsa.errors import ConEQsAError
from coneqsa.logline import log_line

__all__ = ["console"]


def console(
    house: Annotated[int | None, typer.Option("--house", min=0, help="Seed of the built-in house the agent in this "
                                              "process explores (the default, 0, with no --redis).")] = None,
    redis: Annotated[str | None, typer.Option("--redis", envvar="CONEQSA_REDIS", show_default=False,
                     help="Watch the live agent of a deployment (`coneqsa live`) instead: its Redis URL (also "
                     "from CONEQSA_REDIS; the password is never shown).")] = None,
    prefix: Annotated[str, typer.Option(help="Key prefix of the deployment (with --redis).")] = "coneqsa",
    host: Annotated[str, typer.Option(help="Address to listen on; anything but loopback shows the console to "
                                      "the network.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(min=0, max=65535, help="Port (0: any free one).")] = 8765,
    speed: Annotated[float, typer.Option(min=0.1, max=1000.0, help="Simulated seconds per wall second of the agent "
                                         "in this process (a step is 10 s).")] = 10.0,
    method: Annotated[str, typer.Option("--method", "-m", help="The method the agent in this process runs.")]
    = "coneqsa",
    private: Annotated[bool, typer.Option("--private", help="Watching needs the token too (asking always does).")]
    = False,
    duration: Annotated[float | None, typer.Option(min=0.0, help="Stop after this many wall seconds.")] = None,
) -> None:
    """Serve a web page that shows the robot exploring and takes questions (token: CONEQSA_CONSOLE_TOKEN, or one
    printed at start)."""
    import coneqsa.console

    coneqsa.console.require()  # before anything heavy: without the extra, one line naming it
    if redis is not None and house is not None:
        raise ConEQsAError("--house runs an agent in this process; with --redis (or CONEQSA_REDIS) the house is the "
                           "live agent's: give one of them")
    from coneqsa.console.access import Access

    access = Access.from_env(private)
    from coneqsa.console.serve import ConsoleServer, is_loopback, link
    from coneqsa.console.source import Source
    from coneqsa.methods import resolve

    source: Source
    if redis is not None:
        from coneqsa.console.redis_source import RedisAgent

        agent = RedisAgent(redis, prefix=prefix, report=log_line)
        where = f"the live agent on {agent.where}"
        source = agent
    else:
        from coneqsa.console.embedded import EmbeddedAgent

        chosen = resolve(method)
        source = EmbeddedAgent(0 if house is None else house, speed=speed, method=chosen)
        where = f"built-in house {0 if house is None else house} explored by {chosen.name} in this process"
    server = ConsoleServer(source, access, host=host, port=port)
    if not is_loopback(host):
        log_line(f"console: warning: listening on {host}, not loopback: anyone who can reach it can watch"
             + ("" if private else " (use --private to need the token for that too)"))

    def started(s: ConsoleServer) -> None:
        log_line(f"console: {where}")
        log_line(f"console: open {link(host, s.port, access)}  (asking needs the token after #token=)")

    with contextlib.suppress(KeyboardInterrupt):
        server.run(duration, on_start=started)
    log_line("console: stopped")
