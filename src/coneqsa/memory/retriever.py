"""Text retrieval over memory items: a pluggable embedder and an exact FAISS inner-product index.

The default embedder is a deterministic hashed bag of words and word bigrams, so retrieval runs offline
and gives the same ranking on every machine and every run (stable hashes, never Python's salted
``hash``). A CLIP or MiniLM embedder plugs in through the ``TextEmbedder`` protocol.
"""

from __future__ import annotations

import itertools
import math
import re
import zlib
from typing import Protocol, runtime_checkable

import faiss
import numpy as np

from coneqsa.errors import Problem, ValidationError
from coneqsa.memory.growing_array import GrowingArray
from coneqsa.text import content_words, singular

__all__ = ["FaissRetriever", "HashingEmbedder", "TextEmbedder", "normalize_label", "singular"]

_WORD = re.compile(r"[a-z0-9]+")
#: Decimals kept when comparing scores, so that float noise cannot reorder equal scores.
_SCORE_DECIMALS = 6
#: Texts whose embedding a HashingEmbedder keeps (1 KiB each at the default dim).
_ROWS_KEPT = 8192


def normalize_label(text: str) -> str:
    """A canonical form for comparing labels and room names: "Living Rooms" -> "living room"."""
    return " ".join(singular(w) for w in _WORD.findall(text.lower()))


@runtime_checkable
class TextEmbedder(Protocol):
    """Maps texts to L2-normalised float32 vectors of a fixed dimension ``dim``."""

    dim: int

    def embed(self, texts: list[str]) -> np.ndarray: ...


class HashingEmbedder:
    """Bag of words plus word bigrams, hashed into ``dim`` buckets with crc32, then L2-normalised.

    Bigrams weigh ``bigram_weight`` relative to words, so "living room" prefers items that say exactly
    that over items that say "living" and "room" apart. An empty text embeds to the zero vector.
    """

    def __init__(self, dim: int = 256, bigram_weight: float = 0.5) -> None:
        if dim < 1:
            raise ValidationError("invalid HashingEmbedder", [Problem("HashingEmbedder", "dim",
                                                                       f"must be >= 1, got {dim}")])
        self._dim = int(dim)
        self._weight = float(bigram_weight)
        self._buckets: dict[str, int] = {}  # feature -> bucket: a pure function of the feature and dim
        self._rows: dict[str, np.ndarray] = {}  # text -> its row (see ``row``)

    @property
    def dim(self) -> int:
        """Fixed at construction: the memos below depend on it."""
        return self._dim

    @property
    def bigram_weight(self) -> float:
        return self._weight

    def _bucket(self, feature: str) -> int:
        b = self._buckets.get(feature)
        if b is None:
            if len(self._buckets) > 65536:
                self._buckets.clear()
            b = self._buckets[feature] = zlib.crc32(feature.encode("utf-8")) % self.dim
        return b

    def _exact(self, n_terms: int) -> bool:
        """Whether summing ``n_terms`` terms of 1.0 and the bigram weight is exact in float32 in any
        order (each sum a multiple of the weight's power-of-two denominator below 2**24), so a float64
        ``bincount`` gives the float32 row that adding the terms one by one gives."""
        w = self.bigram_weight
        if not math.isfinite(w):
            return False
        _, den = w.as_integer_ratio()
        return den.bit_count() == 1 and n_terms * max(1.0, abs(w)) * den < 2**24

    def embed(self, texts: list[str]) -> np.ndarray:
        """One row per text; each row is normalised on its own, so a text embeds to the same bits alone
        or in any batch (what lets rows be remembered by text)."""
        out = np.empty((len(texts), self.dim), dtype=np.float32)
        for r, text in enumerate(texts):
            out[r] = self.row(text)
        return out

    def row(self, text: str) -> np.ndarray:
        """The read-only embedding of one text, remembered by text (a pure function of the text, ``dim``
        and ``bigram_weight``: queries and captions recur within and across episodes)."""
        row = self._rows.get(text)
        if row is None:
            if len(self._rows) >= _ROWS_KEPT:
                self._rows.clear()
            row = self._rows[text] = self._compute(text)
        return row

    def _compute(self, text: str) -> np.ndarray:
        vec = np.zeros((1, self.dim), dtype=np.float32)
        words = content_words(text)
        pairs = [f"{a} {b}" for a, b in itertools.pairwise(words)]
        if self._exact(len(words) + len(pairs)):
            # Every partial sum is exact, so summing per bucket in any order gives the float32 values.
            counts: dict[int, float] = {}
            for f in words:
                b = self._bucket(f)
                counts[b] = counts.get(b, 0.0) + 1.0
            for f in pairs:
                b = self._bucket(f)
                counts[b] = counts.get(b, 0.0) + self.bigram_weight
            if counts:
                vec[0, list(counts)] = list(counts.values())
        else:
            for w in words:
                vec[0, self._bucket(w)] += 1.0
            for f in pairs:
                vec[0, self._bucket(f)] += self.bigram_weight
        # np.linalg.norm(vec, axis=1, keepdims=True) for a real array, as numpy computes it (the square,
        # the reduction, the root), without its dispatch.
        norms = np.sqrt(np.add.reduce(vec * vec, axis=1, keepdims=True))
        np.divide(vec, norms, out=vec, where=norms > 0)
        row = vec[0]
        row.flags.writeable = False
        return row


class FaissRetriever:
    """Exact top-k cosine search (``faiss.IndexFlatIP`` on normalised vectors) keyed by item id.

    Ranking is by score descending, then item id ascending, so ties never depend on insertion order or
    on FAISS internals.
    """

    def __init__(self, embedder: TextEmbedder | None = None) -> None:
        self.embedder: TextEmbedder = embedder if embedder is not None else HashingEmbedder()
        self._index = faiss.IndexFlatIP(self.embedder.dim)
        self._ids = GrowingArray(np.int64)  # item id of each index row
        self._known: set[int] = set()
        self._queries: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self._ids)

    def reset(self) -> None:
        self._index.reset()
        self._ids.clear()
        self._known.clear()

    def add(self, item_id: int, text: str) -> None:
        if item_id in self._known:
            raise ValidationError("duplicate retrieval item", [Problem("FaissRetriever.add", "item_id",
                                                                        f"{item_id} was already added")])
        vec = np.ascontiguousarray(self.embedder.embed([text]), dtype=np.float32)
        self._index.add(vec)
        self._ids.append(int(item_id))
        self._known.add(int(item_id))

    def _query(self, query: str) -> np.ndarray:
        vec = self._queries.get(query)
        if vec is None:
            if len(self._queries) > 256:
                self._queries.clear()
            vec = self._queries[query] = np.ascontiguousarray(self.embedder.embed([query]), dtype=np.float32)
        return vec

    def scores(self, query: str) -> tuple[np.ndarray, np.ndarray]:
        """Every item's id and cosine score for ``query``, rounded as ``search`` rounds them, in no
        particular order.

        ``np.round`` to 6 decimals equals Python's ``round`` here: a float32 score times 1e6 is exact
        in float64 (24 + 20 bits), both round that exact value half to even, and both return the
        double nearest the rounded decimal."""
        n = len(self._ids)
        if n == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.float64)
        scores, rows = self._index.search(self._query(query), n)
        ok = rows[0] >= 0
        ids = self._ids.filled[rows[0][ok]]
        return ids, np.round(scores[0][ok].astype(np.float64), _SCORE_DECIMALS)

    def search(self, query: str, k: int) -> list[tuple[int, float]]:
        """The ``k`` best (item_id, cosine score) pairs for ``query``."""
        n = len(self._ids)
        if k <= 0 or n == 0:
            return []
        vec, ids = self._query(query), self._ids.filled
        fetch = min(n, 2 * k + 16)
        while True:
            scores, rows = self._index.search(vec, fetch)
            hits = [(int(ids[r]), round(float(s), _SCORE_DECIMALS))
                    for s, r in zip(scores[0], rows[0], strict=True) if r >= 0]
            hits.sort(key=lambda h: (-h[1], h[0]))
            # Items beyond ``fetch`` could tie with the k-th score: fetch everything in that case.
            if fetch >= n or len(hits) <= k or hits[k - 1][1] > hits[-1][1]:
                return hits[:k]
            fetch = n
