"""The seam between the console and an agent: what the console needs of either runtime."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from coneqsa.console.events import Feed

__all__ = ["Source"]


class Source(Protocol):
    """A live agent the console watches and asks: the agent in this process (``embedded``) or one on Redis
    (``redis_source``). ``start`` publishes its events into the feed from a thread of its own until ``stop``."""

    feed: Feed

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def ask(self, text: str, choices: Sequence[str], user: str | None) -> str:
        """Put a question to the agent; its id. A question that breaks the rules of ``coneqsa ask`` raises a
        ``ValidationError`` naming each field; a broker that cannot be reached, a ``BrokerError``."""
        ...
