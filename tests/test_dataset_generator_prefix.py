"""Scene k of a generated dataset depends on (split, seed, k) only: n scenes are the first n of any more."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable
from functools import lru_cache

import pytest

from coneqsa.dataset import generator as gen
from coneqsa.dataset.schema import Dataset
from coneqsa.dataset.slots import slot_table
from coneqsa.dataset.templates import level_of
from coneqsa.sim.spec import SceneSpec


@pytest.fixture
def memo_houses(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each house built once per test (a house is a pure function of its seed): the generator is then
    called many times at the cost of one; the houses' own determinism is tested in test_sim_scenegen."""
    build: Callable[..., SceneSpec] = lru_cache(maxsize=None)(gen.generate_scene)
    monkeypatch.setattr(gen, "generate_scene", build)


def _scenes(ds: Dataset) -> list[str]:
    return [json.dumps(sc.model_dump(mode="json"), sort_keys=True) for sc in ds.scenarios]


@pytest.mark.usefixtures("memo_houses", "fresh_blocks")
@pytest.mark.parametrize(("split", "seed"), [("test", 0), ("val", 3), ("train", 1)])
def test_fewer_scenes_are_the_first_of_the_full_block(split: str, seed: int):
    full = _scenes(gen.generate_dataset(split, gen.BLOCK_SCENES, seed))
    for n in (1, 5, 7):
        assert _scenes(gen.generate_dataset(split, n, seed)) == full[:n], n


@pytest.mark.usefixtures("memo_houses", "fresh_blocks")
def test_every_block_is_made_whole_so_later_blocks_are_prefixes_too(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(gen, "BLOCK_SCENES", 3)  # small blocks: the same code, four blocks for little
    full = _scenes(gen.generate_dataset("val", 12, 5))
    assert [json.loads(s)["id"] for s in full] == [f"val-{i:03d}" for i in range(12)]
    for n in (1, 3, 4, 7, 11):
        assert _scenes(gen.generate_dataset("val", n, 5)) == full[:n], n
    assert _scenes(gen.generate_dataset("val", 7, 5, workers=2)) == full[:7]
    questions = [[q["text"] for q in json.loads(s)["questions"]] for s in full]
    assert len({json.dumps(q) for q in questions}) == 12  # blocks draw from streams of their own


@pytest.mark.usefixtures("memo_houses", "fresh_blocks")
def test_every_whole_block_has_the_scaled_paper_counts(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(gen, "BLOCK_SCENES", 3)
    ds = gen.generate_dataset("test", 6, 5)
    for block in (ds.scenarios[:3], ds.scenarios[3:]):
        cells = Counter((q.category, level_of(q.urgency)) for sc in block for q in sc.questions)
        assert cells == slot_table(15)
