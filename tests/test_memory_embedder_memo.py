"""HashingEmbedder remembers rows by text: a remembered row is the row computed afresh, alone or in a
batch, bit for bit; the old bag-of-words formula gives the same bits."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from coneqsa.memory import retriever
from coneqsa.memory.retriever import HashingEmbedder
from coneqsa.text import content_words

TEXTS = ["Kitchen. a red mug on the counter. counter, mug", "living room. sofa, tv", "", "the of a",
         "bedroom. two beds and a lamp. bed, lamp", "Kitchen. a red mug on the counter. counter, mug"]


def _formula(e: HashingEmbedder, texts: list[str]) -> np.ndarray:
    """The embedding as the module docstring states it, term by term, normalised as one batch."""
    out = np.zeros((len(texts), e.dim), dtype=np.float32)
    for r, text in enumerate(texts):
        words = content_words(text)
        for w in words:
            out[r, e._bucket(w)] += 1.0
        for a, b in itertools.pairwise(words):
            out[r, e._bucket(f"{a} {b}")] += e.bigram_weight
    norms = np.linalg.norm(out, axis=1, keepdims=True)
    np.divide(out, norms, out=out, where=norms > 0)
    return out


@pytest.mark.parametrize(("dim", "weight"), [(256, 0.5), (64, 0.25), (32, 0.3)])
def test_rows_alone_in_a_batch_and_remembered_are_the_same_bits(dim: int, weight: float) -> None:
    fresh = HashingEmbedder(dim, weight)
    batch = fresh.embed(TEXTS)
    assert batch.tobytes() == _formula(fresh, TEXTS).tobytes()
    for i, text in enumerate(TEXTS):
        alone = HashingEmbedder(dim, weight).embed([text])
        assert alone.tobytes() == batch[i:i + 1].tobytes()
        assert fresh.embed([text]).tobytes() == alone.tobytes()  # a hit: the same as computed afresh
    assert not batch[2].any()  # an empty text is the zero vector


def test_remembered_rows_are_read_only_and_returned_arrays_are_the_callers() -> None:
    e = HashingEmbedder()
    row = e.row("sofa")
    assert e.row("sofa") is row and not row.flags.writeable
    assert e.row("a sofa bed") is not row  # another text is a miss
    out = e.embed(["sofa"])
    out[0, :] = 7.0  # the caller's copy
    assert e.row("sofa").tobytes() == HashingEmbedder().row("sofa").tobytes()
    with pytest.raises(AttributeError):
        e.dim = 8  # type: ignore[misc]  # the memo depends on it


def test_memo_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(retriever, "_ROWS_KEPT", 3)
    e = HashingEmbedder()
    for i in range(10):
        e.row(f"chair {i}")
        assert len(e._rows) <= 3
    assert e.row("chair 9").tobytes() == HashingEmbedder().row("chair 9").tobytes()
