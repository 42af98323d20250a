"""What a service needs to build its module of one episode: the episode config the coordinator writes.

The config carries the method's whole spec (normalized) and where each plugin implementation comes
from, so a service builds exactly the module the embedded runtime builds for its role, and only that
one (``runtime.assembly.build_module``); a service that lacks a plugin, or holds another version of it,
refuses the episode with one line naming it.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from coneqsa.config.models import ConeqsaConfig
from coneqsa.dataset.schema import MAX_ROBOTS, Scenario
from coneqsa.errors import Problem
from coneqsa.methods import MethodError, MethodSpec, ResolvedMethod, resolve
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
from coneqsa.protocol.messages import body_name
from coneqsa.runtime.assembly import build_module, module_roles
from coneqsa.runtime.calls import CallCounter
from coneqsa.runtime.embedded import Toolkit, episode

__all__ = ["ALL_ROLES", "ROLES", "EpisodeConfig", "build_role", "episode_id", "run_roles", "subscriptions"]

#: Module classes by role, in delivery order (``runtime.assembly.MODULE_ROLES``; a test keeps them equal).
ROLES: dict[str, type[Module]] = {c.name: c for c in (
    GroupMemoryModule, Generator, Body, ParserModule, FinishingModule, QuestionPoolModule, Planner,
    StoppingModule, AnsweringModule)}
#: Every role a service may serve: ``ROLES`` and the bodies of a team's other robots (``body1``, ...), a
#: service each, so that a robot's body runs on a machine of its own.
ALL_ROLES: dict[str, type[Module]] = {**ROLES, **{body_name(r): Body for r in range(1, MAX_ROBOTS)}}


def run_roles(robots: int = 1) -> tuple[str, ...]:
    """The roles an episode of a team of ``robots`` needs, in delivery order (``runtime.assembly.module_roles``)."""
    return module_roles(robots)


def subscriptions(robots: int = 1) -> list[tuple[str, tuple]]:
    """The kernel's subscription table for a Redis run of a team of ``robots``: (role, message types), in
    delivery order."""
    return [(name, ALL_ROLES[name].subscribes) for name in run_roles(robots)]


def episode_id(scenario: str, method: str) -> str:
    return f"{scenario}/{method}"


class EpisodeConfig(BaseModel):
    """One episode: the method's normalized spec with the identity of each role's implementation (a
    plugin's distribution, version and source digest), the scenario with its scene inline, the run's seed,
    and its parsed ``coneqsa.toml`` when reasoning roles run on models (``bench --config``: key variable
    names, never keys). The run's perception profile is in the spec (``ResolvedMethod.with_perception``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    method: MethodSpec
    code: dict[str, str] = Field(default_factory=dict)
    seed: int
    scenario: Scenario
    settings: ConeqsaConfig | None = None

    @classmethod
    def of(cls, method: ResolvedMethod, scenario: Scenario, seed: int,
           settings: ConeqsaConfig | None = None) -> EpisodeConfig:
        return cls(method=method.spec, code=method.identities(), seed=seed, scenario=scenario, settings=settings)

    @property
    def episode(self) -> str:
        return episode_id(self.scenario.id, self.method.name)

    def resolved(self) -> ResolvedMethod:
        """The method built here as the coordinator built it: refused, naming the role and the code, when
        this process lacks a plugin or holds other code for one."""
        m = resolve(self.method)
        theirs = {r: c for r, c in self.code.items() if c != m.identities().get(r)}
        if theirs:
            raise MethodError("other code", [Problem(
                f"method {m.name}", f"{r}.use", f"the run uses {c}, this process has {m.identities().get(r)}; "
                "install the same version of the plugin here") for r, c in sorted(theirs.items())])
        return m


class _EpisodeToolkit(Toolkit):
    """The process's toolkit with an environment of the episode's own (the body's env is stateful); the
    embedder, annotator weights and model clients stay the process's."""

    def __init__(self, shared: Toolkit, env: Any) -> None:  # no super().__init__: nothing to rebuild
        vars(self).update(vars(shared))  # every memo, model client and table the process holds
        self.env = env
        self._robot_envs = {}  # a team robot's body: a twin of this episode's environment, not the process's


def build_role(role: str, config: EpisodeConfig, toolkit: Toolkit, blobs: BlobStore) -> tuple[Module, CallCounter]:
    """The ``role`` module of the episode, built as ``run_scenario`` builds it and nothing else (a method
    this process cannot build fails, naming why), and the counter of its model calls."""
    kit = _EpisodeToolkit(toolkit, toolkit.stack.environment()) if role.startswith("body") else toolkit
    ep = episode(config.scenario, config.resolved(), kit, seed=config.seed, blobs=blobs)
    return build_module(role, ep), ep.calls
