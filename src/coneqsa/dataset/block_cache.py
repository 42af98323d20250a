"""Generated blocks kept on disk between processes, when the user asks for it (``CONEQSA_CACHE_DIR``).

A block of generated scenarios is a pure function of (split, seed, block, vocabulary) and of the code
that generates it, and building one costs seconds (40 houses), which every process (a bench, a test
worker, a ``coneqsa`` subprocess) would otherwise pay again. A cached block is stored in the dataset's
own JSON format under a name that carries a digest of this package's code and data, so any change to
the generator, the scene builder or the vocabulary files misses the cache instead of reading a stale
block. A file that cannot be read back (truncated, foreign, from an interrupted write on another
filesystem) is treated as a miss and rebuilt; a cache folder that cannot be written is skipped silently,
because the cache only saves time and the dataset never depends on it.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from coneqsa.catalog import Vocabulary
from coneqsa.dataset.schema import Dataset, Scenario

__all__ = ["CACHE_ENV", "BlockCache", "BlockKey", "code_digest"]

#: The environment variable naming the folder; unset or empty, nothing is kept on disk.
CACHE_ENV = "CONEQSA_CACHE_DIR"

_PACKAGE = Path(__file__).resolve().parents[1]


@cache
def code_digest() -> str:
    """A digest of every source and data file of the installed package (a pure function of the files,
    computed once per process): the part of a cached block's key that says which code made it."""
    h = hashlib.sha256()
    for path in sorted(p for p in _PACKAGE.rglob("*") if p.is_file() and p.suffix not in (".pyc", ".pyo")):
        h.update(path.relative_to(_PACKAGE).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


@dataclass(frozen=True)
class BlockKey:
    """What a generated block is a pure function of (besides the code): its split, seed, index, size and
    vocabulary."""

    split: str
    seed: int
    block: int
    size: int
    vocab: Vocabulary

    def memo_key(self) -> tuple[str, int, int, int, str]:
        return (self.split, self.seed, self.block, self.size, self.vocab.digest)

    def file_name(self) -> str:
        words = self.vocab.digest.rpartition(":")[2][:16]  # no ':' in a file name
        return f"block-{self.split}-seed{self.seed}-{self.block}x{self.size}-{words}-{code_digest()[:16]}.json"


class BlockCache:
    """Blocks by key in one folder; a ``None`` folder is a cache that keeps nothing."""

    def __init__(self, folder: str | Path | None) -> None:
        self.folder = Path(folder) if folder else None

    @classmethod
    def from_environment(cls) -> BlockCache:
        return cls(os.environ.get(CACHE_ENV) or None)

    def get(self, key: BlockKey) -> tuple[Scenario, ...] | None:
        """The cached block, or None when absent or unreadable (then it is simply built again)."""
        from coneqsa.dataset.io import load_dataset  # io imports the generator's modules

        if self.folder is None or not (path := self.folder / key.file_name()).is_file():
            return None
        try:
            made = load_dataset(path, check_scenes=False, vocabulary=key.vocab).scenarios
        except Exception:  # any unreadable file is a miss, never an error: the cache only saves time
            return None
        return made if len(made) == key.size else None

    def put(self, key: BlockKey, scenarios: tuple[Scenario, ...]) -> None:
        """Writes the block atomically (a reader sees the whole file or none); a failure is ignored."""
        from coneqsa.dataset.io import dump_dataset

        if self.folder is None:
            return
        path = self.folder / key.file_name()
        ds = Dataset(name=path.stem, split=key.split, scenarios=scenarios)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".block-", suffix=".tmp")
        except OSError:
            return
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(dump_dataset(ds))
            os.replace(tmp, path)
        except OSError:
            Path(tmp).unlink(missing_ok=True)
