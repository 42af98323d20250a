"""The ``Toolkit``: what a process builds once and shares across the episodes it runs.

Results never depend on it, only time does (docs/design.md §9): the environment with its scene caches,
the urgency classifier and parser, the pure per-view memos, the commonsense table, the default embedder,
and what a ``coneqsa.toml`` names (the model clients of its roles, its embedder, annotator weights and
environment; ``runtime.stack``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from coneqsa.config.models import ConeqsaConfig
from coneqsa.dataset.io import resolve_scene
from coneqsa.dataset.schema import HabitatScene, Scenario
from coneqsa.errors import DatasetError, Problem
from coneqsa.memo import BoundedMemo
from coneqsa.memory.agent_map import FrontierSet, ViewCells
from coneqsa.memory.retriever import HashingEmbedder
from coneqsa.perception.base import Annotator
from coneqsa.perception.simulated import PerceptionMemo
from coneqsa.protocol.blobs import ArrayDigests
from coneqsa.reasoning.commonsense import Commonsense
from coneqsa.reasoning.parsing import Parser
from coneqsa.reasoning.urgency import UrgencyClassifier
from coneqsa.runtime.stack import DEFAULT_PROFILE, Stack
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.spec import SceneSpec

__all__ = ["AnnotatorFactory", "Toolkit"]

AnnotatorFactory = Callable[[SceneSpec, int], Annotator]

#: Map views kept per process (a few thousand cells each): the views of a scenario's methods.
_MAP_VIEWS_KEPT = 4096
_MAP_FRONTIERS_KEPT = 1024  # a scenario's maps across its methods (each entry a few tens of KB)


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
        self._world_commonsense: Commonsense | None = None
        self._robot_envs: dict[int, Any] = {}

    def robot_env(self, robot: int) -> Any:
        """The environment of a team's robot ``robot`` >= 1: a twin of ``env`` (its own pose, the same world
        and caches), made once per process and reset by each episode's body."""
        env = self._robot_envs.get(robot)
        if env is None:
            env = self._robot_envs[robot] = self.env.twin()
        return env

    def world_commonsense(self) -> Commonsense:
        """The world's room priors as a table, for the ``coneqsa-world-priors`` bound only (built on first use)."""
        if self._world_commonsense is None:
            from coneqsa.runtime.world_priors import world_commonsense

            self._world_commonsense = world_commonsense()
        return self._world_commonsense

    def annotator(self, method: Any, perception: str = DEFAULT_PROFILE) -> AnnotatorFactory:
        """The annotator factory of ``method`` (its ``agent`` settings) on a run of profile ``perception``
        (``runtime.stack``)."""
        return self.stack.annotator(method, perception, memo=self.perception)

    def scene_of(self, scenario: Scenario, base_dir: str | Path | None = None) -> Any:
        """The scene the environment loads: a built-in spec (which the Habitat environment exports for
        itself), or the scenario's HM3D reference (Habitat only, and not for the simulated annotator,
        which reads a built-in scene's ground truth)."""
        if isinstance(scenario.scene, HabitatScene) and not isinstance(self.env, HouseholdEnv):
            if self.stack.annotator_kind == "simulated":
                raise DatasetError(f"scenario {scenario.id}: HM3D scene with the simulated annotator", [Problem(
                    f"scenario {scenario.id}", "scene", "the simulated annotator reads a built-in scene's ground "
                    "truth, which an HM3D scene has not: use annotator 'yolo', or a built-in scene")])
            return scenario.scene
        return resolve_scene(scenario, base_dir)
