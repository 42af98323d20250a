"""Memory's vectorised paths (search with targets, the hashing embedder) against their rules written plainly."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from coneqsa.memory.group_memory import GroupMemory
from coneqsa.memory.retriever import HashingEmbedder
from coneqsa.text import content_words
from coneqsa.types import Box, Detection, Pose, SemanticRecord

_LABELS = ("sofa", "tv", "bed", "coffee table", "stove", "chair", "lamp", "plant")
_ROOMS = ("kitchen", "living room", "bedroom", "")


def _record(rng: np.random.Generator, step: int) -> SemanticRecord:
    labels = rng.choice(_LABELS, size=int(rng.integers(0, 3)), replace=False)
    dets = tuple(Detection(str(lab), 0.8, (float(step), 0.0, 0.5), Box(0, 0, 2, 2)) for lab in labels)
    return SemanticRecord(step, Pose(float(step), 0.0, 0.0), str(rng.choice(_ROOMS)), "a view.", dets)


def _plain(mem: GroupMemory, query: str, k: int, targets: list[str]) -> list[tuple[int, float]]:
    """Every item's rounded cosine score, plus the bonus when it saw a target; best first, ties by id."""
    scored = [(round(s, 6) + (mem.target_bonus if mem.saw_target(i, targets) else 0.0), i)
              for i, s in mem.retriever.search(query, len(mem.retriever))]
    scored.sort(key=lambda s: (-s[0], s[1]))
    return [(i, s) for s, i in scored[:k]]


def test_search_with_targets_follows_the_rule_as_memory_grows_and_after_reset() -> None:
    rng = np.random.default_rng(7)
    mem = GroupMemory()
    queries = [("is the stove on", ["stove"]), ("where is the sofa", ["sofa", "living room"]),
               ("a view", ["tables"]), ("nothing here", ["piano"])]
    for step in range(40):
        if step == 25:
            mem.reset()
        mem.add(_record(rng, step))
        for query, targets in queries:
            for k in (1, 5, 100):
                got = [(it.item_id, s) for it, s in mem.search(query, k, targets)]
                assert got == _plain(mem, query, k, targets)
    # Many items score the same ("a view." in every caption): ties must go to the lower item id.
    ties = [s for _, s in mem.search("a view", 100, ["tables"])]
    assert len(ties) > len(set(ties))


def test_search_with_targets_on_an_empty_memory_or_no_room_for_results() -> None:
    mem = GroupMemory()
    assert mem.search("stove", 3, ["stove"]) == []
    mem.add(SemanticRecord(0, Pose(0.0, 0.0, 0.0), "kitchen", "a stove.", ()))
    assert mem.search("stove", 0, ["stove"]) == []
    [(item, score)] = mem.search("stove", 3, ["kitchen"])
    assert item.item_id == 0 and score > 1.0


def _embed_one_by_one(e: HashingEmbedder, text: str) -> np.ndarray:
    """The embedding rule: +1 per content word, +bigram_weight per word bigram, into a float32 row, then L2."""
    out = np.zeros((1, e.dim), dtype=np.float32)
    words = content_words(text)
    for w in words:
        out[0, e._bucket(w)] += 1.0
    for a, b in itertools.pairwise(words):
        out[0, e._bucket(f"{a} {b}")] += e.bigram_weight
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    np.divide(out, norm, out=out, where=norm > 0)
    return out[0]


@pytest.mark.parametrize("weight", [0.5, 0.3, 1.0, 2.75])
def test_hashing_embedder_rows_equal_the_float32_sum_term_by_term(weight: float) -> None:
    rng = np.random.default_rng(3)
    vocab = [f"w{i}" for i in range(30)]
    texts = [" ".join(rng.choice(vocab, int(rng.integers(0, 80)))) for _ in range(300)] + ["", "the of a"]
    e = HashingEmbedder(dim=8, bigram_weight=weight)  # few buckets: many terms land in each
    got = e.embed(texts)
    for row, text in zip(got, texts, strict=True):
        assert np.array_equal(row, _embed_one_by_one(e, text))
