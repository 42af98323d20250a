"""A ``BlobStore`` in Redis: content-addressed arrays with a time-to-live, shared by every service."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._keys import Keys

__all__ = ["RedisBlobStore"]


class RedisBlobStore:
    """``put`` stores (or refreshes the TTL of) a blob; ``get`` raises ``KeyError`` when it is gone.

    The TTL must outlive an episode: a restarted service replays its inputs and reads their blobs again.
    With ``deferred``, ``put`` only queues the blob and ``take_pending()`` hands the queue to the caller's
    next write (a service's commit: the blobs reach Redis in the same round trip as the outbox that refers
    to them, before anyone can read that outbox). Blobs are immutable, so the last ``cache`` ones are
    kept in the process too.
    """

    def __init__(self, client: Any, keys: Keys, *, ttl_s: int = 3600, url: str = "", deferred: bool = False,
                 cache: int = 64) -> None:
        self.client, self.keys, self.ttl_s, self._url = client, keys, int(ttl_s), url
        self.deferred, self._cache_size = deferred, cache
        self._pending: dict[str, bytes] = {}
        self._cache: OrderedDict[str, bytes] = OrderedDict()

    def put(self, key: str, data: bytes) -> None:
        self._remember(key, data)
        if self.deferred:
            self._pending[key] = data
            return
        with translate(self._url, "storing a blob"):
            self.client.set(self.keys.blob(key), data, ex=self.ttl_s)

    def take_pending(self) -> list[tuple]:
        """The deferred puts as SET commands (with the TTL) for the caller's next write; the queue empties."""
        cmds = [("SET", self.keys.blob(key), data, "EX", self.ttl_s) for key, data in self._pending.items()]
        self._pending.clear()
        return cmds

    def get(self, key: str) -> bytes:
        data = self._cache.get(key)
        if data is not None:
            self._cache.move_to_end(key)
            return data
        with translate(self._url, "reading a blob"):
            data = self.client.get(self.keys.blob(key))
        if data is None:
            raise KeyError(key)
        self._remember(key, bytes(data))
        return bytes(data)

    def _remember(self, key: str, data: bytes) -> None:
        self._cache[key] = data
        self._cache.move_to_end(key)
        while len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
