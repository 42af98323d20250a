"""A Toolkit's episodes share its default embedder and its commonsense table (both remember only pure
results), and a method without commonsense still gets the flat table."""

from __future__ import annotations

from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method, method_names
from coneqsa.runtime.embedded import Toolkit, build_modules, episode


def _modules(kit: Toolkit, name: str) -> dict:
    sc = generate_dataset("test", 1, 0).scenarios[0]
    return {m.name: m for m in build_modules(episode(sc, name, kit))}


def test_episodes_share_the_toolkit_embedder_and_table() -> None:
    kit = Toolkit()
    first, second = _modules(kit, "coneqsa"), _modules(kit, "coneqsa")
    assert first["memory"].memory is not second["memory"].memory
    assert first["memory"].memory.retriever.embedder is kit.hashing
    assert second["memory"].memory.retriever.embedder is kit.hashing
    for mods in (first, second):
        assert mods["stopping"].reasoner.inner.commonsense is kit.commonsense
    flat = [n for n in method_names() if not method(n).agent.commonsense]
    if flat:
        table = _modules(kit, flat[0])["stopping"].reasoner.inner.commonsense
        assert table is not kit.commonsense and not table.table
