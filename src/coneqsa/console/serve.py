"""Serving the console: the app on uvicorn, on a loopback port unless told otherwise, until Ctrl-C, SIGTERM or
``duration_s``; the agent (``EmbeddedAgent``) or the reader of a deployment (``RedisAgent``) starts and stops
with it. ``ConsoleServer`` also runs in a thread of its own, for tests and benchmarks (no signal handlers
there: uvicorn installs them only on the main thread).
"""

from __future__ import annotations

import ipaddress
import socket
import threading
import time
from collections.abc import Callable

import uvicorn

from coneqsa.console.access import Access
from coneqsa.console.app import console_app
from coneqsa.console.source import Source
from coneqsa.errors import ConEQsAError

__all__ = ["ConsoleServer", "is_loopback", "link"]


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def link(host: str, port: int, access: Access) -> str:
    """The page's address with the token after ``#`` (a browser never sends what follows ``#``)."""
    shown = f"[{host}]" if ":" in host else host
    return f"http://{shown}:{port}/#token={access.token}"


def _listen(host: str, port: int) -> socket.socket:
    """A socket bound to ``host:port`` (an error naming both when it cannot be: in use, no such address)."""
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
    except (OSError, OverflowError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ConEQsAError(f"cannot listen on {host}:{port}: {reason} (--host, --port)") from None
    return sock


class _Server(uvicorn.Server):
    """uvicorn's server that ends the console's event streams first when it is told to stop (a signal), so that
    it need not wait them out."""

    def __init__(self, config: uvicorn.Config, on_exit: Callable[[], None]) -> None:
        super().__init__(config)
        self._on_exit = on_exit

    def handle_exit(self, sig: int, frame: object) -> None:
        self._on_exit()
        super().handle_exit(sig, frame)  # type: ignore[arg-type]


class ConsoleServer:
    """``source`` behind the console app on ``host:port`` (port 0: a free one, known once ``started``)."""

    def __init__(self, source: Source, access: Access, *, host: str = "127.0.0.1", port: int = 8765) -> None:
        hosts = ("127.0.0.1", "localhost") if is_loopback(host) else ("*",)
        self.source, self.access, self.host = source, access, host
        self.app = console_app(source, access, hosts=hosts)
        config = uvicorn.Config(self.app, host=host, port=port, log_level="warning", access_log=False,
                                lifespan="on", timeout_graceful_shutdown=3, ws="none")
        self.server = _Server(config, source.feed.close)
        self._socket = _listen(host, port)
        self.port: int = int(self._socket.getsockname()[1])
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        shown = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{shown}:{self.port}"

    def run(self, duration_s: float | None = None, on_start: Callable[[ConsoleServer], None] | None = None) -> None:
        """Serve in this thread until a signal (on the main thread) or ``duration_s``."""
        if duration_s is not None or on_start is not None:
            threading.Thread(target=self._watch, args=(duration_s, on_start), daemon=True).start()
        self.server.run(sockets=[self._socket])

    def _watch(self, duration_s: float | None, on_start: Callable[[ConsoleServer], None] | None) -> None:
        while not self.server.started and not self.server.should_exit:
            time.sleep(0.02)
        if on_start is not None and self.server.started:
            on_start(self)
        if duration_s is not None:
            end = time.monotonic() + duration_s
            while time.monotonic() < end and not self.server.should_exit:
                time.sleep(0.05)
            self.shutdown()

    def shutdown(self) -> None:
        """Stop serving: the event streams end at once, then the server."""
        self.source.feed.close()
        self.server.should_exit = True

    # ------------------------------------------------------------------------------- in a thread (tests)
    def start(self, timeout_s: float = 30.0) -> ConsoleServer:
        """Serve from a thread of its own; return once it listens."""
        self._thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self._socket]},
                                        name="console-server", daemon=True)
        self._thread.start()
        end = time.monotonic() + timeout_s
        while not self.server.started:
            if time.monotonic() > end or not self._thread.is_alive():
                raise RuntimeError(f"the console did not start on {self.host}:{self.server.config.port}")
            time.sleep(0.02)
        return self

    def stop(self, timeout_s: float = 10.0) -> None:
        self.shutdown()
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)
