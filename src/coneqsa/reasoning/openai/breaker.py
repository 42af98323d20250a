"""A circuit breaker per model server, so that a dead server costs a few requests, not a run's worth.

After ``failures`` consecutive calls whose every request failed on the way (HTTP 429/5xx, timeouts,
lost connections, after the retries), the server's circuit opens: for ``cooldown_s`` seconds every
call to it goes straight to the symbolic fallback (fault ``circuit-open``) without a request. Then
one call is let through as a probe, with a single request and no retries (half-open): a usable reply
closes the circuit, a failure opens it for another cool-down. A reply that arrives but fails
validation shows the server alive, so it does not count as a failure. The clock is injected.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

__all__ = ["CIRCUIT_OPEN", "CircuitBreaker", "Permit"]

#: The fault (and fallback reason) of a call the open circuit answered without a request.
CIRCUIT_OPEN = "circuit-open"

Permit = Literal["call", "probe", "refuse"]


@dataclass(slots=True)
class _State:
    consecutive: int = 0
    open_until: float | None = None
    probing: bool = False


class CircuitBreaker:
    """Thread-safe: ``permit()`` before a call, then ``record(permit, server_alive)`` after it."""

    def __init__(self, failures: int = 3, cooldown_s: float = 30.0, *, enabled: bool = True,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if failures < 1 or cooldown_s <= 0:
            raise ValueError("failures must be >= 1 and cooldown_s > 0")
        self.failures, self.cooldown_s, self.enabled = failures, cooldown_s, enabled
        self._clock = clock
        self._s = _State()
        self._lock = threading.Lock()

    @property
    def is_open(self) -> bool:
        with self._lock:
            return self._s.open_until is not None

    def permit(self) -> Permit:
        """``call`` (closed), ``probe`` (the one call let through after the cool-down) or ``refuse``."""
        if not self.enabled:
            return "call"
        with self._lock:
            s = self._s
            if s.open_until is None:
                return "call"
            if s.probing or self._clock() < s.open_until:
                return "refuse"
            s.probing = True
            return "probe"

    def record(self, permit: Permit, *, alive: bool) -> None:
        """The outcome of a permitted call: ``alive`` when some request got a reply from the server."""
        if not self.enabled or permit == "refuse":
            return
        with self._lock:
            s = self._s
            if permit == "probe":
                s.probing = False
            if alive:
                s.consecutive, s.open_until = 0, None
                return
            s.consecutive += 1
            if permit == "probe" or s.consecutive >= self.failures:
                s.open_until = self._clock() + self.cooldown_s
