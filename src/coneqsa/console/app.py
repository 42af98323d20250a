"""The console's web app (Starlette): one page, its assets, and a small HTTP API over a ``Source``.

- ``GET /``: the page (``static/index.html``; its script and style are files beside it, nothing from the
  internet);
- ``GET /api/info``: whether watching needs the token (always open: it holds nothing else);
- ``GET /api/state``: the whole picture now (JSON), numbered with the last change it includes;
- ``GET /api/events``: server-sent events: ``snapshot`` first unless ``Last-Event-ID`` names a change this
  console still keeps, then every change (``update``, ``reset``) with its id ``<epoch>-<seq>``;
- ``GET /api/plan.svg``: the house's floor plan (``plan``), spanning the view its ``X-Plan-View`` names;
- ``POST /api/ask``: a question (``forms``), the token needed: 202 with its id, or a 4xx naming each problem.

Every response says ``nosniff`` and, but for the plan, a content security policy of this origin only; a
request whose ``Host`` is not the console's own is refused (a page elsewhere cannot reach a loopback
console through DNS rebinding). A bad request is answered with its reasons; it never stops the agent.
"""

from __future__ import annotations

import json
import threading
from collections.abc import AsyncIterator, Sequence
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from sse_starlette import EventSourceResponse, ServerSentEvent
from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from coneqsa.console.access import Access
from coneqsa.console.events import Update, parse_event_id
from coneqsa.console.forms import MAX_BODY, AskForm, Refusal, read_form, too_large
from coneqsa.console.plan import Plans
from coneqsa.console.source import Source
from coneqsa.errors import ConEQsAError, Problem, ValidationError

__all__ = ["STATIC", "console_app"]

STATIC = Path(__file__).with_name("static")
_CSP = ("default-src 'self'; img-src 'self' data: blob:; style-src 'self'; script-src 'self'; connect-src 'self'; "
        "frame-ancestors 'none'; base-uri 'none'; form-action 'none'")
_PING_S = 15.0


class _Headers:
    """``nosniff`` on everything, the content security policy on all but the plan (an SVG image)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        plan = scope.get("path", "") == "/api/plan.svg"

        async def send_with(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                headers.append((b"x-content-type-options", b"nosniff"))
                headers.append((b"referrer-policy", b"no-referrer"))
                if not plan:
                    headers.append((b"content-security-policy", _CSP.encode()))
                message["headers"] = headers
            await send(message)

        await self.app(scope, receive, send_with)


def _refused(status: int, problems: Sequence[Problem], error: str = "question refused") -> JSONResponse:
    return JSONResponse({"error": error, "problems": [{"field": p.field, "reason": p.reason} for p in problems]},
                        status_code=status)


async def _body(request: Request) -> bytes | Refusal:
    """The request body, read no further than one byte past ``MAX_BODY``."""
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared) > MAX_BODY:
        return Refusal(413, (Problem("question", "(body)", too_large(int(declared))),))
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_BODY:
            return Refusal(413, (Problem("question", "(body)", too_large(None)),))
        chunks.append(chunk)
    return b"".join(chunks)


def _event(u: Update, epoch: str) -> ServerSentEvent:
    return ServerSentEvent(json.dumps(u.data, separators=(",", ":")), event=u.kind, id=f"{epoch}-{u.seq}")


def console_app(source: Source, access: Access, *, hosts: Sequence[str] = ("127.0.0.1", "localhost"),
                manage: bool = True) -> Starlette:
    """The app over ``source`` (started and stopped with the app when ``manage``), guarded by ``access``;
    ``hosts``: the names a request's ``Host`` may carry (``("*",)``: any)."""
    feed = source.feed
    plans = Plans()

    def watch_denied(request: Request) -> Response | None:
        if access.may_watch(access.shown(request.headers, request.query_params)):
            return None
        return _refused(401, [Problem("request", "token", "this console is private: open the link it printed, "
                                      "or give the token")], error="watching needs the token")

    async def page(_request: Request) -> Response:
        return FileResponse(STATIC / "index.html", headers={"cache-control": "no-store"})

    async def info(_request: Request) -> Response:
        return JSONResponse({"private": access.private, "max_body": MAX_BODY})

    async def state(request: Request) -> Response:
        if (denied := watch_denied(request)) is not None:
            return denied
        snap = feed.snapshot()
        return JSONResponse({"id": f"{feed.epoch}-{snap.seq}", **snap.data}, headers={"cache-control": "no-store"})

    async def plan(request: Request) -> Response:
        if (denied := watch_denied(request)) is not None:
            return denied
        seed = feed.house.seed
        if seed is None:
            return _refused(404, [Problem("request", "house", "no live agent has said which house it explores yet")],
                            error="no house yet")
        drawn = await run_in_threadpool(plans.of, seed)  # drawing takes a while: not on the event loop
        return Response(drawn.svg, media_type="image/svg+xml",
                        headers={"x-plan-view": ",".join(f"{v:g}" for v in drawn.view), "cache-control": "no-store"})

    async def events(request: Request) -> Response:
        if (denied := watch_denied(request)) is not None:
            return denied
        start = feed.resume(parse_event_id(request.headers.get("last-event-id"), feed.epoch))

        async def stream() -> AsyncIterator[ServerSentEvent]:
            seq = start.after
            if start.snapshot is not None:
                yield _event(start.snapshot, feed.epoch)
            while not feed.closed:
                for u in await feed.wait_after(seq, _PING_S):
                    yield _event(u, feed.epoch)
                    seq = u.seq

        return EventSourceResponse(stream(), ping=int(_PING_S), headers={"cache-control": "no-store"})

    async def ask(request: Request) -> Response:
        if not access.allows(access.shown(request.headers, {})):
            return _refused(401, [Problem("request", "token", "a valid token is needed to ask (the one the console "
                                          "printed when it started)")], error="token refused")
        body = await _body(request)
        form = read_form(body) if isinstance(body, bytes) else body
        if isinstance(form, Refusal):
            return JSONResponse(form.view(), status_code=form.status)
        return _put(form)

    def _put(form: AskForm) -> Response:
        try:
            qid = source.ask(form.text, form.choices, form.user)
        except ValidationError as exc:
            return _refused(422, exc.problems or [Problem("question", "(agent)", str(exc))])
        except ConEQsAError as exc:  # the broker: its message names the URL with the password as ***
            return _refused(503, [Problem("agent", "(broker)", str(exc).splitlines()[0][:300])],
                            error="the agent cannot be reached")
        return JSONResponse({"qid": qid}, status_code=202)

    @asynccontextmanager
    async def lifespan(_app: Starlette) -> AsyncIterator[dict[str, Any]]:
        if manage:
            source.start()
        drawing = None
        if feed.house.seed is not None:  # drawn while the first page loads
            drawing = threading.Thread(target=plans.of, args=(feed.house.seed,), name="console-plan", daemon=True)
            drawing.start()
        try:
            yield {}
        finally:
            if manage:
                source.stop()
            if drawing is not None:  # a process that left while this thread still drew aborted (SIGABRT, rc -6)
                drawing.join(timeout=30)

    routes = [
        Route("/", page), Route("/api/info", info), Route("/api/state", state), Route("/api/events", events),
        Route("/api/plan.svg", plan), Route("/api/ask", ask, methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    middleware = [Middleware(TrustedHostMiddleware, allowed_hosts=list(hosts)), Middleware(_Headers)]
    return Starlette(routes=routes, middleware=middleware, lifespan=lifespan)
