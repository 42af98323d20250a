"""The embedded runtime: one scenario, one method, every module in-process on the kernel, deterministic.

The clock is the environment's (docs/design.md §2): a step costs ``step_seconds``; model calls cost
nothing; when nothing is due the clock jumps to the next arrival. The modules are the paper's boxes
(``modules/``) plus the body (environment and annotator); the kernel (``runtime/kernel.py``) orders
their messages. The order of one moment is fixed by the phases: the step's observation (memory, map,
stop check), the Finishing Module's re-check of every waiting question, the questions heard during
the step, new arrivals, then the Planner's choice. The re-check goes a little past the paper, which
runs the Finishing Module only at arrival.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from coneqsa.config.models import ConeqsaConfig
from coneqsa.dataset.io import resolve_scene
from coneqsa.dataset.schema import HabitatScene, Scenario
from coneqsa.errors import DatasetError, Problem
from coneqsa.memo import BoundedMemo
from coneqsa.memory.agent_map import FrontierSet, ViewCells
from coneqsa.memory.retriever import HashingEmbedder
from coneqsa.methods import MethodLike, ResolvedMethod, resolve
from coneqsa.perception.base import Annotator
from coneqsa.perception.simulated import PerceptionMemo
from coneqsa.protocol.blobs import ArrayDigests, BlobStore, MemoryBlobStore
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import EpisodeStart
from coneqsa.reasoning.commonsense import Commonsense
from coneqsa.reasoning.parsing import Parser
from coneqsa.reasoning.urgency import UrgencyClassifier
from coneqsa.runtime.assembly import Episode, build_modules
from coneqsa.runtime.calls import CallCounter
from coneqsa.runtime.kernel import Kernel
from coneqsa.runtime.stack import DEFAULT_PROFILE, Stack
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.spec import SceneSpec

__all__ = ["EpisodeResult", "Toolkit", "build_modules", "episode", "episode_seed", "run_scenario"]

AnnotatorFactory = Callable[[SceneSpec, int], Annotator]

#: Map views kept per process (a few thousand cells each): the views of a scenario's methods.
_MAP_VIEWS_KEPT = 4096
_MAP_FRONTIERS_KEPT = 1024  # a scenario's maps across its methods (each entry a few tens of KB)


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    scenario: str
    method: str
    events: tuple[Message, ...]
    steps: int
    wall_s: float
    model_calls: dict[str, int] = field(default_factory=dict)


class Toolkit:
    """Things worth building once per process and sharing across episodes (env caches, classifier, and
    what a ``coneqsa.toml`` names: the model clients of its roles, its embedder, annotator weights and
    environment; see ``runtime.stack``)."""

    def __init__(self, config: ConeqsaConfig | None = None, *, models: Any = None) -> None:
        """``models``: ready ``ModelBackends`` (e.g. with a test's sleep), instead of building them from
        ``config``."""
        self.stack = Stack.build(config)
        self.env = self.stack.environment()
        self.digests = ArrayDigests()  # the environment's views hashed before (``protocol.blobs``)
        self.urgency = UrgencyClassifier.from_examples()
        self.parser = Parser(self.urgency)
        if models is None and config is not None:
            from coneqsa.reasoning.openai.backends import ModelBackends

            models = ModelBackends(config)
        self.captions = models if models is not None and models.uses_model("captions") else None
        self.models = models if models is not None and models.active else None
        # Pure per-view work shared by the episodes of this process (the methods of a scenario see
        # many of the same views): the Planner's map cells, and the simulated annotator's objects.
        self.map_views: BoundedMemo[ViewCells] = BoundedMemo(_MAP_VIEWS_KEPT)
        self.map_frontiers: BoundedMemo[FrontierSet] = BoundedMemo(_MAP_FRONTIERS_KEPT)
        self.perception = PerceptionMemo()
        self.hashing = HashingEmbedder()  # the default embedder; it remembers rows by text (pure)
        self.commonsense = Commonsense.default()  # the reasoners' table, parsed once (its memo is pure)

    def annotator(self, method: ResolvedMethod, perception: str = DEFAULT_PROFILE) -> AnnotatorFactory:
        """The annotator factory of ``method`` on a run of profile ``perception`` (``runtime.stack``)."""
        return self.stack.annotator(method, perception, memo=self.perception)

    def scene_of(self, scenario: Scenario, base_dir: str | Path | None = None) -> Any:
        """The scene the environment loads: a built-in spec, or (Habitat) the scenario's HM3D reference."""
        if isinstance(self.env, HouseholdEnv):
            return resolve_scene(scenario, base_dir)
        if not isinstance(scenario.scene, HabitatScene):
            raise DatasetError(f"scenario {scenario.id} has no HM3D scene", [Problem(
                f"scenario {scenario.id}", "scene", "environment 'habitat' runs HM3D references "
                "(`coneqsa import-caeqs`); this one is a built-in scene: use environment 'builtin'")])
        return scenario.scene


def episode_seed(scene: SceneSpec | HabitatScene, seed: int) -> int:
    """The seed of an episode's world noise, from the scene's content and the run's seed alone: every
    method sees the same noise, and renaming a scenario or its scene changes no result (issue 11)."""
    content = json.dumps(scene.model_dump(mode="json", exclude={"id"}), sort_keys=True, separators=(",", ":"))
    digest = int.from_bytes(hashlib.sha256(content.encode("utf-8")).digest()[:4], "big")
    return (digest ^ (seed * 0x9E3779B1)) & 0x7FFFFFFF


def episode(scenario: Scenario, method: MethodLike, toolkit: Toolkit, *, seed: int = 0,
            annotator_factory: AnnotatorFactory | None = None, base_dir: str | Path | None = None,
            perception: str = DEFAULT_PROFILE, blobs: BlobStore | None = None,
            calls: CallCounter | None = None) -> Episode:
    """What building the modules of ``scenario`` under ``method`` needs (``runtime.assembly``): the
    scene, the episode's noise seed, a fresh blob store and call counter, and the annotator the method's
    perception profile makes on a run of ``perception`` (or ``annotator_factory``'s)."""
    resolved = resolve(method)
    scene = toolkit.scene_of(scenario, base_dir)
    ep_seed = episode_seed(scene, seed)
    factory = annotator_factory or toolkit.annotator(resolved, perception)
    return Episode(scenario, resolved, toolkit, scene, ep_seed, blobs if blobs is not None else MemoryBlobStore(),
                   calls if calls is not None else CallCounter(), lambda: factory(scene, ep_seed))


def run_scenario(
    scenario: Scenario,
    method: MethodLike,
    *,
    seed: int = 0,
    toolkit: Toolkit | None = None,
    annotator_factory: AnnotatorFactory | None = None,
    base_dir: str | Path | None = None,
    perception: str = DEFAULT_PROFILE,
) -> EpisodeResult:
    """Run one scenario with one method (a name, a method file, a ``MethodSpec`` or a resolved one) and
    return its episode log (deterministic for a given seed). ``perception``: the run's profile, for a
    method that does not fix its own."""
    t0 = time.perf_counter()
    kit = toolkit or Toolkit()
    ep = episode(scenario, method, kit, seed=seed, annotator_factory=annotator_factory, base_dir=base_dir,
                 perception=perception)
    name = ep.method.name
    log = Kernel.in_process(f"{scenario.id}/{name}", build_modules(ep)).run(
        EpisodeStart(scenario=scenario.id, max_steps=scenario.max_steps))
    steps = sum(1 for e in log if e.type == "step_taken")
    return EpisodeResult(scenario.id, name, tuple(log), steps, time.perf_counter() - t0, ep.calls.counts())
