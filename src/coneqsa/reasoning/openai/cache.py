"""The on-disk cache of model replies, keyed by what determines a reply (docs/design.md §6).

The key is the SHA-256 of (model, role, prompt version, temperature, schema, request text, image
hashes): never the URL or the key. An entry keeps the outcome of one call: the reply text, or the
faults that made it fall back, with the tokens, attempts and latency of the original requests, so a
replayed run writes the same episode log as the recorded one. ``record`` reads entries and writes
new ones; ``replay`` only reads (a missing entry is a miss: the call falls back, no request is sent);
``off`` does neither. Entries are written atomically (temporary file, then rename).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

from coneqsa.errors import writing

__all__ = ["CacheEntry", "ReplyCache", "request_key"]

Mode = Literal["off", "record", "replay"]


@dataclass(frozen=True, slots=True)
class CacheEntry:
    reply: str | None
    faults: tuple[str, ...]
    attempts: int
    prompt_tokens: int
    completion_tokens: int
    latency_s: float


def request_key(model: str, role: str, prompt_version: int, temperature: float, schema: dict, text: str,
                image_hashes: tuple[str, ...]) -> str:
    """The cache key of one request (hex SHA-256 of its canonical JSON)."""
    blob = json.dumps([model, role, prompt_version, temperature, schema, text, list(image_hashes)],
                      sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(blob.encode()).hexdigest()


class ReplyCache:
    """Entries as ``<dir>/<key[:2]>/<key>.json``."""

    def __init__(self, directory: str | Path, mode: Mode = "off") -> None:
        self.dir = Path(directory)
        self.mode: Mode = mode

    def _path(self, key: str) -> Path:
        return self.dir / key[:2] / f"{key}.json"

    def get(self, key: str) -> CacheEntry | None:
        if self.mode == "off":
            return None
        path = self._path(key)
        if not path.is_file():
            return None
        d = json.loads(path.read_text())
        return CacheEntry(d["reply"], tuple(d["faults"]), int(d["attempts"]), int(d["prompt_tokens"]),
                          int(d["completion_tokens"]), float(d["latency_s"]))

    def put(self, key: str, entry: CacheEntry) -> None:
        if self.mode != "record":
            return
        path = self._path(key)
        with writing(path):
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
            try:
                with os.fdopen(fd, "w") as fh:
                    json.dump({**asdict(entry), "faults": list(entry.faults)}, fh, sort_keys=True)
                os.replace(tmp, path)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
