"""``coneqsa-world-priors``: coneqsa reasoning with the world's catalog room priors is a bound (it reads
the world's tables), reported apart; no method reads those tables, and Group Memory's label merging and
the explorer's look-alikes are the agent's own."""

from __future__ import annotations

import pytest

from coneqsa.catalog import CATEGORIES
from coneqsa.dataset.generator import generate_dataset
from coneqsa.memory.group_memory import GroupMemory
from coneqsa.methods import BOUNDS, METHODS, MethodError, MethodSpec, resolve
from coneqsa.reasoning.commonsense import shipped_similar_labels
from coneqsa.runtime.embedded import Toolkit, build_modules, episode
from coneqsa.runtime.world_priors import world_table


def test_world_priors_make_a_bound_and_only_that_method_uses_them():
    assert "coneqsa-world-priors" in BOUNDS
    assert resolve("coneqsa-world-priors").bound and not resolve("coneqsa").bound
    world = [n for n, m in METHODS.items() if m.agent.commonsense == "world"]
    assert world == ["coneqsa-world-priors"]
    spec = METHODS["coneqsa-world-priors"]
    assert spec.model_dump(exclude={"name", "description", "agent"}) == \
        METHODS["coneqsa"].model_dump(exclude={"name", "description", "agent"})


def test_a_method_file_naming_world_priors_is_a_bound_and_other_words_are_refused():
    text = 'name = "mine"\n[agent]\ncommonsense = "world"\n'
    assert resolve(MethodSpec.from_toml(text, "mine.toml")).bound
    with pytest.raises(MethodError, match=r"mine\.toml.*agent\.commonsense"):
        MethodSpec.from_toml('name = "mine"\n[agent]\ncommonsense = "catalog"\n', "mine.toml")


def _reasoner_table(kit: Toolkit, name: str):
    sc = generate_dataset("test", 1, 0).scenarios[0]
    mods = {m.name: m for m in build_modules(episode(sc, name, kit))}
    return mods["stopping"].reasoner.inner.commonsense


def test_the_bound_reasons_with_the_worlds_priors_and_coneqsa_with_its_own():
    kit = Toolkit()
    own, world = _reasoner_table(kit, "coneqsa"), _reasoner_table(kit, "coneqsa-world-priors")
    assert own is kit.commonsense and world is not own
    table = world_table()
    for name, cat in CATEGORIES.items():
        for room, p in cat.rooms.items():
            assert world.room_prior(name, room) == pytest.approx(max(p, *(v for r, v in table[name].items()
                                                                          if room in r)))
    assert own.room_prior("sofa", "living room") != world.room_prior("sofa", "living room")


def _world_similar_labels() -> dict[str, frozenset[str]]:
    """The world catalog's confusable labels, made symmetric (what the simulated annotator confuses)."""
    out: dict[str, set[str]] = {}
    for cat in CATEGORIES.values():
        for other in cat.similar:
            out.setdefault(cat.name, set()).add(other)
            out.setdefault(other, set()).add(cat.name)
    return {k: frozenset(v) for k, v in out.items()}


def test_group_memory_merges_labels_by_the_agents_own_lookalikes():
    merged = GroupMemory().objects._similar
    assert merged == dict(shipped_similar_labels())
    assert merged != _world_similar_labels()
