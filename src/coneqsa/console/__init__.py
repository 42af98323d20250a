"""The web console (``coneqsa console``): watch a live agent explore a house and ask it questions from a browser.

One page, served from this package's ``static/`` folder (nothing from the internet), shows the floor plan with
the robot, its path and its frontier, every question with its asker, urgency, priority score, status and
answer with its evidence, the step counter and the clock, updated as they happen (server-sent events,
resumable: ``events``); a form asks a question with the checks of ``coneqsa ask`` (``forms``). Two runtimes
behind one seam (``source``): the agent in this process on a built-in house (``embedded``) or the live agent
of a Redis deployment (``redis_source``). Asking needs a token (``access``).

Needs the ``console`` extra (Starlette, uvicorn, sse-starlette); ``require()`` says so in one line. Nothing
here is imported by the rest of the package.
"""

from __future__ import annotations

import importlib.util

from coneqsa.errors import BackendUnavailableError

__all__ = ["require"]

_NEEDS = ("starlette", "uvicorn", "sse_starlette")


def require() -> None:
    """Raise ``BackendUnavailableError`` naming the ``console`` extra when a package of it is missing."""
    missing = [m for m in _NEEDS if importlib.util.find_spec(m) is None]
    if missing:
        raise BackendUnavailableError("web console", "console", f"{', '.join(missing)} not installed")
