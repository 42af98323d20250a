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
from coneqsa.dataset.io import resolve_scene, scenario_digest
from coneqsa.dataset.schema import HabitatScene, Scenario
from coneqsa.errors import DatasetError, Problem
from coneqsa.memo import BoundedMemo
from coneqsa.memory.agent_map import FrontierSet, ViewCells
from coneqsa.memory.group_memory import GroupMemory
from coneqsa.memory.retriever import HashingEmbedder
from coneqsa.methods import MethodConfig
from coneqsa.modules.answering import AnsweringModule
from coneqsa.modules.base import Module
from coneqsa.modules.body import Body, BodyConfig
from coneqsa.modules.finishing import FinishingModule
from coneqsa.modules.generator import Generator
from coneqsa.modules.group_memory import GroupMemoryModule
from coneqsa.modules.parser import ParserModule, RuleDependencies
from coneqsa.modules.planner import Planner
from coneqsa.modules.question_pool import QuestionPoolModule
from coneqsa.modules.stopping import StoppingModule
from coneqsa.perception.base import Annotator
from coneqsa.perception.simulated import PerceptionMemo
from coneqsa.protocol.blobs import ArrayDigests, BlobStore, MemoryBlobStore
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import EpisodeStart
from coneqsa.reasoning.commonsense import Commonsense
from coneqsa.reasoning.parsing import Parser
from coneqsa.reasoning.port import Reasoner
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.reasoning.urgency import UrgencyClassifier
from coneqsa.runtime.calls import CallCounter, CountingReasoner
from coneqsa.runtime.kernel import Kernel
from coneqsa.runtime.oracle import OracleScheduler
from coneqsa.runtime.stack import DEFAULT_PROFILE, Stack
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.spec import SceneSpec
from coneqsa.types import Pose

__all__ = ["EpisodeResult", "Toolkit", "build_modules", "episode_seed", "run_scenario"]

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

    def annotator(self, method: MethodConfig, perception: str = DEFAULT_PROFILE) -> AnnotatorFactory:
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


def build_modules(scenario: Scenario, method: MethodConfig, toolkit: Toolkit, annotator: Annotator,
                  scene: SceneSpec, seed: int, blobs: BlobStore, calls: CallCounter) -> list[Module]:
    """The modules of one episode, in delivery order (Group Memory first: it is written before anyone
    reads it). Each reasoning module has its own reasoner; none shares state with another."""
    cfg = method.agent
    scorer = urgency = None
    if method.oracle:
        if not hasattr(toolkit.env, "navgrid_for"):
            raise DatasetError(f"method {method.name} needs the built-in scene", [Problem(
                f"method {method.name}", "environment", "the oracle reads the built-in scene's free space; "
                "run it with environment 'builtin'")])
        scorer = OracleScheduler(scenario, scene, toolkit.env.navgrid_for(scene), cfg.body.max_step_m)
        urgency = {q.id: q.urgency for q in scenario.questions}

    commonsense = toolkit.commonsense if method.commonsense else Commonsense.flat()

    def reasoned(make: Callable[[Reasoner], Module], role: str, name: str) -> Module:
        """The module ``make`` builds around its role's reasoner: symbolic, or (config) a model's."""
        symbolic = SymbolicReasoner(commonsense=commonsense)
        models = toolkit.models
        if models is None or not models.uses_model(role):
            return make(CountingReasoner(symbolic, calls, name))
        return models.logged(lambda sink: make(CountingReasoner(models.reasoner(role, sink, blobs, symbolic),
                                                                calls, name)), calls)

    init = Pose(scenario.init_pose.x, scenario.init_pose.y, scenario.init_pose.yaw)
    embedder = toolkit.stack.episode_embedder(calls)
    return [
        GroupMemoryModule(cfg.memory, GroupMemory(embedder if embedder is not None else toolkit.hashing)),
        Generator(scenario, method=method.name, step_seconds=cfg.body.step_seconds,
                  digest=scenario_digest(scenario, scene)),
        _body(toolkit, annotator, blobs, scene, init, seed, cfg.body, calls),
        _parser_module(toolkit, calls),
        reasoned(lambda r: FinishingModule(r, method.finishing_config()), "finishing", "finishing"),
        QuestionPoolModule(method.pool(), scorer=scorer, urgency=urgency),
        reasoned(lambda r: _planner(r, blobs, method, toolkit), "frontier_relevance", "relevance"),
        reasoned(lambda r: StoppingModule(r, cfg.stopping, recheck_waiting=method.finishing), "stopping", "stopping"),
        reasoned(AnsweringModule, "answering", "answering"),
    ]


def _planner(reasoner: Reasoner, blobs: BlobStore, method: MethodConfig, toolkit: Toolkit) -> Planner:
    """The Planner, its map sharing the toolkit's memos of map views and frontiers."""
    planner = Planner(reasoner, blobs, method.planner())
    planner.map.view_memo = toolkit.map_views
    planner.map.frontier_memo = toolkit.map_frontiers
    return planner


def _body(toolkit: Toolkit, annotator: Annotator, blobs: BlobStore, scene: Any, init: Pose, seed: int,
          config: BodyConfig, calls: CallCounter) -> Module:
    """The Body; a YOLO annotator's captions go to the captions role's model when the config puts it on
    one (its calls then reach the episode log), else stay with its ``LabelCaptioner``."""
    captions = toolkit.captions
    if captions is None or not hasattr(annotator, "captioner"):
        return Body(toolkit.env, annotator, blobs, scene=scene, init_pose=init, seed=seed, config=config,
                    digests=toolkit.digests)

    def make(sink) -> Module:
        annotator.captioner = captions.captioner(sink, annotator.captioner)  # type: ignore[attr-defined]
        return Body(toolkit.env, annotator, blobs, scene=scene, init_pose=init, seed=seed, config=config,
                    digests=toolkit.digests)

    return captions.logged(make, calls)


def _parser_module(toolkit: Toolkit, calls: CallCounter) -> Module:
    """The Parser: symbolic, or with its parse, urgency and dependency roles on models (config)."""
    models = toolkit.models
    if models is None or not any(models.uses_model(r) for r in ("parse", "urgency", "dependencies")):
        return ParserModule(calls.parser(toolkit.parser), RuleDependencies())

    def make(sink) -> Module:
        est = models.urgency(sink, toolkit.urgency)
        parser = models.parser(sink, toolkit.parser, est) or (toolkit.parser if est is toolkit.urgency
                                                              else Parser(est))
        return ParserModule(calls.parser(parser), models.dependencies(sink) or RuleDependencies())

    return models.logged(make, calls)


def run_scenario(
    scenario: Scenario,
    method: MethodConfig,
    *,
    seed: int = 0,
    toolkit: Toolkit | None = None,
    annotator_factory: AnnotatorFactory | None = None,
    base_dir: str | Path | None = None,
) -> EpisodeResult:
    """Run one scenario with one method and return its episode log (deterministic for a given seed)."""
    t0 = time.perf_counter()
    kit = toolkit or Toolkit()
    scene = kit.scene_of(scenario, base_dir)
    ep_seed = episode_seed(scene, seed)
    factory = annotator_factory or kit.annotator(method)
    calls = CallCounter()
    modules = build_modules(scenario, method, kit, factory(scene, ep_seed), scene, ep_seed, MemoryBlobStore(), calls)
    episode = f"{scenario.id}/{method.name}"
    log = Kernel.in_process(episode, modules).run(EpisodeStart(scenario=scenario.id, max_steps=scenario.max_steps))
    steps = sum(1 for e in log if e.type == "step_taken")
    return EpisodeResult(scenario.id, method.name, tuple(log), steps, time.perf_counter() - t0, calls.counts())
