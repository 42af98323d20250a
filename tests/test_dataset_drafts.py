"""The index of dependent drafts (the generator's dependent pairs) and the generator's ``meanwhile`` hook."""

from __future__ import annotations

import numpy as np
import pytest

from coneqsa.dataset import generator as gen
from coneqsa.dataset.drafts import Dependents, Facts, enumerate_drafts, is_prerequisite, needs_answer_of
from coneqsa.dataset.slots import slot_table
from coneqsa.sim.scenegen import generate_scene

_CELLS = list(slot_table(5 * 40))
_SEEDS = [gen.scene_seed("val", 3, i) for i in range(6)]


@pytest.fixture(scope="module")
def houses() -> list[Facts]:
    return [Facts(generate_scene(s, scene_id=f"s{s}")) for s in _SEEDS]


def test_dependents_index_finds_what_a_scan_finds(houses: list[Facts]):
    found = 0
    for facts in houses:
        drafts = enumerate_drafts(facts, _CELLS, np.random.default_rng(0))
        prereqs = [d for ds in drafts.values() for d in ds if is_prerequisite(d)]
        for ds in drafts.values():
            index = Dependents(ds)
            for p in prereqs:
                want = [d for d in ds if needs_answer_of(d, p)]
                assert index.of(p) == want
                found += len(want)
    assert found > 0  # some dependents exist, so the comparison is not of empty lists only


@pytest.mark.parametrize("workers", [1, 2])
def test_meanwhile_runs_once_and_leaves_the_dataset_alone(workers: int):
    calls: list[int] = []
    ds = gen.generate_dataset("val", 3, 2, workers=workers, meanwhile=lambda: calls.append(1))
    assert calls == [1]
    assert ds == gen.generate_dataset("val", 3, 2)
