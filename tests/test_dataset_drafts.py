"""Draft enumeration split in two: the items of a house (no rng, built where the house is) and the draws
that decide them (the generator's shared rng, in enumeration order); and the index of dependent drafts."""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from coneqsa.dataset import generator as gen
from coneqsa.dataset.drafts import (
    Choice,
    Dependents,
    Facts,
    draft_items,
    enumerate_drafts,
    is_prerequisite,
    needs_answer_of,
    resolve_drafts,
)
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


def test_each_choice_is_one_draw_in_enumeration_order(houses: list[Facts]):
    coins = others = 0
    for k, facts in enumerate(houses):
        items = draft_items(facts, _CELLS)
        rng, replay = np.random.default_rng([k, 1]), np.random.default_rng([k, 1])
        drafts = resolve_drafts(items, rng)
        for cell, ds in items.items():
            for item, got in zip(ds, drafts[cell], strict=True):
                if not isinstance(item, Choice):
                    assert got is item
                    continue
                if item.coin:
                    coins += 1
                    assert len(item.options) == 2
                    a, b = item.options
                    assert a.subject == b.subject and a.template is b.template and a.slots != b.slots
                    assert got is (a if replay.random() < 0.5 else b)
                else:
                    others += 1
                    assert got is item.options[int(replay.integers(len(item.options)))]
        assert rng.bit_generator.state == replay.bit_generator.state  # no draw more, none fewer
    assert coins and others


def test_enumerating_with_an_rng_is_resolving_the_items(houses: list[Facts]):
    for facts in houses:
        a, b = np.random.default_rng(5), np.random.default_rng(5)
        assert enumerate_drafts(facts, _CELLS, a) == resolve_drafts(draft_items(facts, _CELLS), b)
        assert a.bit_generator.state == b.bit_generator.state


def test_a_house_built_in_a_forked_process_equals_one_built_here():
    if "fork" not in mp.get_all_start_methods():
        pytest.skip("no fork here")
    ids = [f"h{i}" for i in range(len(_SEEDS))]
    with ProcessPoolExecutor(2, mp_context=mp.get_context("fork")) as pool:
        far = list(pool.map(gen._house, _SEEDS, ids, [_CELLS] * len(_SEEDS)))
    for seed, sid, there in zip(_SEEDS, ids, far, strict=True):
        here = gen._build_house(generate_scene(seed, scene_id=sid), _CELLS)
        assert there.spec == here.spec and there.items == here.items and there.max_steps == here.max_steps
        assert all(np.array_equal(x, y) for x, y in zip(there.starts, here.starts, strict=True))
        assert len(here.starts[0]) > 0


@pytest.mark.parametrize("workers", [1, 2])
def test_meanwhile_runs_once_and_leaves_the_dataset_alone(workers: int):
    calls: list[int] = []
    ds = gen.generate_dataset("val", 3, 2, workers=workers, meanwhile=lambda: calls.append(1))
    assert calls == [1]
    assert ds == gen.generate_dataset("val", 3, 2)
