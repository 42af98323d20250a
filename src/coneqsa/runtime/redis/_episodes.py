"""What a service needs to build its module of one episode: the episode config the coordinator writes.

The roles are the modules of ``runtime.embedded.build_modules``, in the same order; a service builds
the episode's modules exactly as the embedded runtime does and keeps the one of its role, so both
runtimes run the same handlers on the same inputs.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from coneqsa.config.models import ConeqsaConfig
from coneqsa.dataset.schema import Scenario
from coneqsa.methods import method as get_method
from coneqsa.modules.answering import AnsweringModule
from coneqsa.modules.base import Module
from coneqsa.modules.body import Body
from coneqsa.modules.finishing import FinishingModule
from coneqsa.modules.generator import Generator
from coneqsa.modules.group_memory import GroupMemoryModule
from coneqsa.modules.parser import ParserModule
from coneqsa.modules.planner import Planner
from coneqsa.modules.question_pool import QuestionPoolModule
from coneqsa.modules.stopping import StoppingModule
from coneqsa.protocol.blobs import BlobStore
from coneqsa.runtime.calls import CallCounter
from coneqsa.runtime.embedded import Toolkit, build_modules, episode_seed

__all__ = ["ROLES", "EpisodeConfig", "build_role", "episode_id", "subscriptions"]

#: Module classes by role, in delivery order (the order of ``build_modules``; a test keeps them equal).
ROLES: dict[str, type[Module]] = {c.name: c for c in (
    GroupMemoryModule, Generator, Body, ParserModule, FinishingModule, QuestionPoolModule, Planner,
    StoppingModule, AnsweringModule)}


def subscriptions() -> list[tuple[str, tuple]]:
    """The kernel's subscription table for a Redis run: (role, message types), in delivery order."""
    return [(name, cls.subscribes) for name, cls in ROLES.items()]


def episode_id(scenario: str, method: str) -> str:
    return f"{scenario}/{method}"


class EpisodeConfig(BaseModel):
    """One episode: a named method, the scenario with its scene inline, and the run's seed; the run's
    perception profile when the method does not fix its own (``bench --perception``), and its parsed
    ``coneqsa.toml`` when reasoning roles run on models (``bench --config``: key variable names, never keys)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    method: str = Field(min_length=1)
    seed: int
    scenario: Scenario
    perception: str | None = None
    settings: ConeqsaConfig | None = None

    @property
    def episode(self) -> str:
        return episode_id(self.scenario.id, self.method)


class _EpisodeToolkit(Toolkit):
    """The process's toolkit with an environment of the episode's own (the body's env is stateful); the
    embedder, annotator weights and model clients stay the process's."""

    def __init__(self, shared: Toolkit, env: Any) -> None:  # no super().__init__: nothing to rebuild
        vars(self).update(vars(shared))  # every memo, model client and table the process holds
        self.env = env


def build_role(role: str, config: EpisodeConfig, toolkit: Toolkit, blobs: BlobStore) -> tuple[Module, CallCounter]:
    """The ``role`` module of the episode, built as ``run_scenario`` builds it (an unknown method fails),
    and the counter of its model calls."""
    method = get_method(config.method)
    if config.perception is not None:
        method = replace(method, perception=config.perception)
    scene = toolkit.scene_of(config.scenario)
    seed = episode_seed(scene, config.seed)
    kit = _EpisodeToolkit(toolkit, toolkit.stack.environment()) if role == "body" else toolkit
    annotator = toolkit.annotator(method)(scene, seed)
    calls = CallCounter()
    modules = build_modules(config.scenario, method, kit, annotator, scene, seed, blobs, calls)
    return next(m for m in modules if m.name == role), calls
