"""Modules as folds over their inputs: idempotent on redelivery, rebuilt exactly by replaying their inputs."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import resolve as method
from coneqsa.modules.base import Module
from coneqsa.perception.simulated import AnnotatorConfig, SimulatedAnnotator
from coneqsa.protocol import EpisodeStart, MemoryBlobStore, Message, Observed
from coneqsa.runtime.embedded import Toolkit, build_modules, episode
from coneqsa.runtime.kernel import InProcessTransport, Kernel

CASES = (("coneqsa", 8), ("explore-eqa", 1), ("oracle", 2))


@dataclass
class Recording(InProcessTransport):
    inputs: dict[str, list[Message]] = field(default_factory=dict)
    outputs: dict[str, list[list[Message]]] = field(default_factory=dict)

    def deliver(self, module: str, msg: Message) -> list[Message]:
        out = super().deliver(module, msg)
        self.inputs.setdefault(module, []).append(msg)
        self.outputs.setdefault(module, []).append(out)
        return out


@dataclass
class Episode:
    modules: dict[str, Module]
    rec: Recording
    fresh: object  # () -> dict[str, Module], modules built the same way, sharing the blob store


@pytest.fixture(scope="module")
def episodes() -> dict[tuple[str, int], Episode]:
    kit = Toolkit()
    scenarios = generate_dataset("test", 12, 0).scenarios
    out = {}
    for name, i in CASES:
        sc, m = scenarios[i], method(name)
        blobs = MemoryBlobStore()
        cfg = AnnotatorConfig.perfect() if m.agent.perception == "perfect" else AnnotatorConfig()

        def build(sc=sc, m=m, blobs=blobs, cfg=cfg):
            ep = episode(sc, m, kit, annotator_factory=lambda s, sd: SimulatedAnnotator(s, cfg, seed=sd), blobs=blobs)
            return {x.name: x for x in build_modules(ep)}

        mods = build()
        rec = Recording(mods)
        Kernel(f"{sc.id}/{name}", [(x.name, x.subscribes) for x in mods.values()], rec).run(
            EpisodeStart(scenario=sc.id, max_steps=sc.max_steps))
        out[(name, i)] = Episode(mods, rec, build)
    return out


REPLAYABLE = ("memory", "generator", "parser", "finishing", "pool", "planner", "stopping", "answering")


@pytest.mark.parametrize("case", CASES, ids=[f"{n}-{i}" for n, i in CASES])
def test_a_module_rebuilt_by_replaying_its_inputs_equals_the_original(episodes, case):
    ep = episodes[case]
    fresh = ep.fresh()
    for name in REPLAYABLE:
        outs = [fresh[name].handle(msg) for msg in ep.rec.inputs.get(name, [])]
        assert outs == ep.rec.outputs.get(name, []), name
        assert fresh[name].fingerprint() == ep.modules[name].fingerprint(), name


@settings(max_examples=24, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_delivering_any_message_twice_changes_nothing_twice(episodes, data):
    case = data.draw(st.sampled_from(CASES))
    name = data.draw(st.sampled_from(REPLAYABLE))
    ep = episodes[case]
    inputs = ep.rec.inputs.get(name, [])
    if not inputs:
        return
    i = data.draw(st.integers(0, min(len(inputs) - 1, 400)))
    module = ep.fresh()[name]
    for msg in inputs[:i + 1]:
        module.handle(msg)
    before = module.fingerprint()
    assert module.handle(inputs[i]) == []
    assert module.fingerprint() == before


def test_group_memory_ignores_an_observation_it_has_already_applied(episodes):
    """Even re-sent under a new id (a restarted body), a step's observation is written once."""
    ep = episodes[("coneqsa", 8)]
    memory = ep.fresh()["memory"]
    observed = [m for m in ep.rec.inputs["memory"] if isinstance(m, Observed)]
    for msg in ep.rec.inputs["memory"]:
        memory.handle(msg)
    tracks = memory.memory.track_views()
    for msg in observed[-5:]:
        assert memory.handle(msg.model_copy(update={"id": msg.id + "-again"})) == []
    assert memory.memory.track_views() == tracks
