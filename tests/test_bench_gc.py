"""A bench worker runs with the collector off and collects between episodes (``runner._collect``): an
episode's cycles are freed after it, and a cycle that reached an older generation is freed within
``full_every`` episodes, so nothing is kept for good."""

from __future__ import annotations

import gc
import weakref

import pytest

from coneqsa.bench import runner


class _Node:
    def __init__(self) -> None:
        self.me = self  # a cycle: only the collector frees it


@pytest.fixture
def collector_off(monkeypatch):
    monkeypatch.setitem(runner._WORKER, "jobs", 0)
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def test_an_episodes_cycles_are_freed_after_it(collector_off) -> None:
    ref = weakref.ref(_Node())
    assert ref() is not None  # the collector is off: the cycle outlives its last reference
    runner._collect()
    assert ref() is None


def test_a_cycle_in_an_old_generation_is_freed_by_the_periodic_full_collection(collector_off) -> None:
    node = _Node()
    ref = weakref.ref(node)
    gc.collect(0)
    gc.collect(1)  # node now lives in the oldest generation, which young collections do not walk
    del node
    for _ in range(7):
        runner._collect(full_every=8)
    assert ref() is not None
    runner._collect(full_every=8)
    assert ref() is None


def _collector_on() -> bool:
    return gc.isenabled()


def test_only_pool_workers_turn_the_collector_off() -> None:
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    args = (None, {}, None, 0)
    with ctx.Pool(1, initializer=runner._init_pool_worker, initargs=args) as pool:
        assert pool.apply(_collector_on) is False
    # The same set-up where episodes run one after the other without ``_collect`` (``workers=1``, even in
    # a child process of someone else's) keeps the collector on.
    with ctx.Pool(1, initializer=runner._init_worker, initargs=args) as pool:
        assert pool.apply(_collector_on) is True
