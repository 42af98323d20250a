"""A circuit breaker per model server, so that a dead server costs a few requests, not a run's worth.

After ``failures`` consecutive calls that ended without a usable reply (after their retries: every
request failed on the way, with HTTP 429/5xx, a timeout or a lost connection, or its replies were not
JSON, broke the schema or named no valid option), the server's circuit opens: for ``cooldown_s``
seconds every call to it goes straight to the symbolic fallback (fault ``circuit-open``) without a
request. Then one call is let through as a probe, with a single request and no retries (half-open): a
usable reply closes the circuit, a failure opens it for another cool-down. A server that answers only
garbage is as useless as a dead one, and as slow to ask, so it counts the same. A rate limit the caller
waited out (Retry-After within its bound) ended in a usable reply and counts as none; one it could not
wait out opens the circuit at once, since the server has asked not to be called for now. The clock is
injected.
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
    """Thread-safe: ``permit()`` before a call, then ``record(permit, ok=...)`` after it."""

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

    def record(self, permit: Permit, *, ok: bool, rate_limited: bool = False) -> None:
        """The outcome of a permitted call: ``ok`` when it got a usable reply (one that validated);
        ``rate_limited`` when a 429 it could not wait out ended it (the circuit opens at once)."""
        if not self.enabled or permit == "refuse":
            return
        with self._lock:
            s = self._s
            if permit == "probe":
                s.probing = False
            if ok:
                s.consecutive, s.open_until = 0, None
                return
            s.consecutive += 1
            if permit == "probe" or rate_limited or s.consecutive >= self.failures:
                s.open_until = self._clock() + self.cooldown_s
