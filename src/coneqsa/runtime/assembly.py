"""One episode's modules, built from its method: each role's implementation inside the module that hosts it.

The hosts are the paper's boxes (``modules/``); a method (``coneqsa.methods``) says which implementation
plays each role. Every module is built by ``build_module(role, episode)`` alone, so a Redis service
builds only the module it serves, exactly as the embedded runtime builds it. Each reasoning module has
its own reasoner (symbolic, or a model's when a ``coneqsa.toml`` puts its role on one); none shares
state with another. A team of N robots (the method's ``agent.robots``) has N bodies (``body``,
``body1``, ...), each with its own environment state and annotator, one Planner with N step loops and
the method's allocation, and one of every other module.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from coneqsa.dataset.io import scenario_digest
from coneqsa.dataset.schema import Scenario
from coneqsa.errors import DatasetError, Problem, UnknownNameError
from coneqsa.memory.group_memory import GroupMemory
from coneqsa.methods import ResolvedMethod
from coneqsa.methods.spec import AgentSettings
from coneqsa.modules.answering import AnsweringModule
from coneqsa.modules.base import Module
from coneqsa.modules.body import Body, BodyConfig
from coneqsa.modules.finishing import FinishingModule
from coneqsa.modules.generator import Generator
from coneqsa.modules.parser import ParserModule, RuleDependencies, RuleParser
from coneqsa.modules.planner import Planner
from coneqsa.modules.question_pool import QuestionPoolModule
from coneqsa.modules.stopping import StoppingModule
from coneqsa.perception.base import Annotator
from coneqsa.protocol.blobs import BlobStore
from coneqsa.protocol.messages import body_name
from coneqsa.reasoning.commonsense import Commonsense
from coneqsa.reasoning.parsing import Parser
from coneqsa.reasoning.perception_model import PerceptionModel
from coneqsa.reasoning.port import Reasoner
from coneqsa.reasoning.recalibration import Recalibration
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.runtime.calls import CallCounter, CountingReasoner
from coneqsa.runtime.oracle import GroundTruth
from coneqsa.runtime.stack import DEFAULT_PROFILE
from coneqsa.runtime.team import TeamStart, team_start
from coneqsa.runtime.toolkit import Toolkit
from coneqsa.types import Pose

__all__ = ["MODULE_ROLES", "Episode", "build_module", "build_modules", "module_roles"]

#: Every module of an episode, by name, in delivery order (Group Memory first: it is written before
#: anyone reads it).
MODULE_ROLES: tuple[str, ...] = ("memory", "generator", "body", "parser", "finishing", "pool", "planner",
                                 "stopping", "answering")


@dataclass
class Episode:
    """What building one episode's modules needs: the scenario, its resolved method, the process's
    toolkit, the scene and the episode's noise seed, its blob store and call counter. ``annotator`` is
    made only when the body is built."""

    scenario: Scenario
    method: ResolvedMethod
    toolkit: Toolkit
    scene: Any
    seed: int
    blobs: BlobStore
    calls: CallCounter
    annotator: Callable[[], Annotator]
    profile: str = DEFAULT_PROFILE
    _truth: GroundTruth | None = field(default=None, repr=False)
    _team: TeamStart | None = field(default=None, repr=False)
    #: The annotator stream of a single robot that is robot ``stream`` of independent robots (their own episodes).
    stream: int = 0

    @property
    def robots(self) -> int:
        return self.method.agent.robots

    def team(self) -> TeamStart:
        """The team's start poses (a team of two or more; checked against the scene's free space)."""
        if self._team is None:
            env = self.toolkit.env
            if not hasattr(env, "navgrid_for") or not callable(getattr(env, "twin", None)):
                raise DatasetError(f"a team needs the built-in simulator (scenario {self.scenario.id})", [Problem(
                    f"method {self.method.name}", "agent.robots", f"{self.robots} robots run on the built-in "
                    "simulator only; this environment has one agent: run one robot")])
            self._team = team_start(self.scenario, self.robots, self.seed, env.navgrid_for(self.scene))
        return self._team

    def pose(self, robot: int) -> Pose:
        """Robot ``robot``'s start pose (a single agent's: the scenario's ``init_pose``)."""
        if self.robots == 1:
            p = self.scenario.init_pose
            return Pose(p.x, p.y, p.yaw)
        return self.team().poses[robot]

    def truth(self) -> GroundTruth:
        """The episode's ground truth, for a bound's implementation only (the registry hands it over)."""
        if self._truth is None:
            self._truth = GroundTruth(self.scenario, self.scene, self.toolkit.env, self.method.agent.max_step_m)
        return self._truth

    def make(self, role: str) -> Any:
        """A fresh instance of ``role``'s implementation for this episode."""
        impl = self.method.implementation(role)
        return self.method.make(role, self.truth() if impl.reads_ground_truth else None)

    def perception_model(self) -> PerceptionModel:
        """The datasheet of the method's perception, the profile its agent settings name (the run's
        when they say ``run``): what the reasoner may know of its sensor's errors."""
        return PerceptionModel.for_profile(self.method.agent.perception_profile(self.profile))

    def reasoned(self, make: Callable[[Reasoner], Module], role: str, name: str) -> Module:
        """The module ``make`` builds around ``role``'s reasoner: symbolic, or (config) a model's."""
        kit, calls = self.toolkit, self.calls
        setting = self.method.agent.commonsense
        commonsense = (kit.world_commonsense() if setting == "world" else kit.commonsense if setting
                       else Commonsense.flat())
        symbolic = SymbolicReasoner(commonsense=commonsense, perception=self.perception_model(),
                                    recalibration=recalibration_for(self.method.agent, self.profile))
        models = kit.models
        if models is None or not models.uses_model(role):
            return make(CountingReasoner(symbolic, calls, name))
        return models.logged(lambda sink: make(CountingReasoner(models.reasoner(role, sink, self.blobs, symbolic),
                                                                calls, name)), calls)


def recalibration_for(agent: AgentSettings, run_profile: str) -> Recalibration:
    """The method's own curves when it lists them, else the held-out curves for the agent's perception
    profile and commonsense (identity when the method turns them off or none were fitted for that setting)."""
    if isinstance(agent.recalibration, dict):
        return Recalibration.from_table(agent.recalibration, "agent.recalibration", "the method's own curves")
    if not agent.recalibration:
        return Recalibration.identity()
    return Recalibration.shipped(agent.perception_profile(run_profile), agent.commonsense)


def module_roles(robots: int = 1) -> tuple[str, ...]:
    """The modules of an episode of a team of ``robots``, by name, in delivery order: ``MODULE_ROLES`` with
    a body per robot after the first's."""
    i = MODULE_ROLES.index("body") + 1
    return (*MODULE_ROLES[:i], *(body_name(r) for r in range(1, robots)), *MODULE_ROLES[i:])


def build_module(role: str, ep: Episode) -> Module:
    """The module called ``role`` (one of ``module_roles(ep.robots)``) of episode ``ep``."""
    if role.startswith("body") and role != "body":
        robot = int(role[4:]) if role[4:].isdigit() else 0
        if not 1 <= robot < ep.robots:
            raise UnknownNameError("module role", role, module_roles(ep.robots))
        return _body(ep, robot)
    return _BUILDERS[role](ep)


def build_modules(ep: Episode) -> list[Module]:
    """Every module of episode ``ep``, in delivery order."""
    return [build_module(role, ep) for role in module_roles(ep.robots)]


def _memory(ep: Episode) -> Module:
    embedder = ep.toolkit.stack.episode_embedder(ep.calls)
    impl = ep.method.implementation("memory")
    return impl.obj(ep.method.params("memory"), GroupMemory(embedder if embedder is not None else ep.toolkit.hashing))


def _generator(ep: Episode) -> Module:
    team = ep.team().event(ep.method.spec.allocation.use) if ep.robots > 1 else None
    return Generator(ep.scenario, method=ep.method.name, step_seconds=ep.method.agent.step_seconds,
                     digest=scenario_digest(ep.scenario, ep.scene), team=team)


def _body(ep: Episode, robot: int = 0) -> Module:
    """Robot ``robot``'s Body (its own environment state: the toolkit's environment for the first, a twin
    sharing its caches for the others); a YOLO annotator's captions go to the captions role's model when
    the config puts it on one (its calls then reach the episode log), else stay with its ``LabelCaptioner``."""
    kit, agent = ep.toolkit, ep.method.agent
    config = BodyConfig(step_seconds=agent.step_seconds, max_step_m=agent.max_step_m)
    init = ep.pose(robot)
    env = kit.env if robot == 0 else kit.robot_env(robot)
    annotator = ep.annotator()
    captions = kit.captions
    if captions is None or not hasattr(annotator, "captioner"):
        return Body(env, annotator, ep.blobs, scene=ep.scene, init_pose=init, seed=ep.seed, config=config,
                    digests=kit.digests, robot=robot, stream=robot or ep.stream)

    def make(sink) -> Module:
        annotator.captioner = captions.captioner(sink, annotator.captioner)  # type: ignore[attr-defined]
        return Body(env, annotator, ep.blobs, scene=ep.scene, init_pose=init, seed=ep.seed, config=config,
                    digests=kit.digests, robot=robot, stream=robot or ep.stream)

    return captions.logged(make, ep.calls)


def _parser(ep: Episode) -> Module:
    """The Parser: the built-in rules (symbolic, or with its parse, urgency and dependency roles on the
    config's models), or the method's own parser with its ``infer`` or the dependency rule."""
    kit, calls, n = ep.toolkit, ep.calls, ep.robots
    if ep.method.implementation("parser").obj is not RuleParser:
        own = ep.make("parser")
        deps = own if hasattr(own, "infer") else RuleDependencies()
        return ParserModule(calls.parser(own, deps), robots=n)
    models = kit.models
    if models is None or not any(models.uses_model(r) for r in ("parse", "urgency", "dependencies")):
        return ParserModule(calls.parser(kit.parser, RuleDependencies()), robots=n)

    def make(sink) -> Module:
        est = models.urgency(sink, kit.urgency)
        parser = models.parser(sink, kit.parser, est) or (kit.parser if est is kit.urgency else Parser(est))
        return ParserModule(calls.parser(parser, models.dependencies(sink) or RuleDependencies()), robots=n)

    return models.logged(make, calls)


def _finishing(ep: Episode) -> Module:
    on, team = ep.method.finishing, ep.robots > 1
    return ep.reasoned(lambda r: FinishingModule(r, ep.make("finishing"), enabled=on, team=team), "finishing",
                       "finishing")


def _pool(ep: Episode) -> Module:
    return QuestionPoolModule(ep.make("pool"))


def _planner(ep: Episode) -> Module:
    """The Planner with the method's exploration policy (one per robot) and, for a team, its allocation; its
    map shares the toolkit's memos of map views and frontiers."""
    kit, n = ep.toolkit, ep.robots

    def make(r: Reasoner) -> Module:
        first = ep.make("planner")
        team = tuple(ep.make("planner") for _ in range(1, n))
        allocation = ep.make("allocation") if n > 1 else None
        planner = Planner(r, ep.blobs, ep.method.host("planner"), first, team_explorers=team,
                          allocation=allocation, allocation_name=ep.method.spec.allocation.use)
        planner.map.view_memo = kit.map_views
        planner.map.frontier_memo = kit.map_frontiers
        return planner

    return ep.reasoned(make, "frontier_relevance", "relevance")


def _stopping(ep: Episode) -> Module:
    return ep.reasoned(lambda r: StoppingModule(r, ep.make("stopping"), recheck_waiting=ep.method.finishing),
                       "stopping", "stopping")


def _answering(ep: Episode) -> Module:
    return ep.reasoned(lambda r: AnsweringModule(r, ep.make("answering")), "answering", "answering")


_BUILDERS: dict[str, Callable[[Episode], Module]] = {
    "memory": _memory, "generator": _generator, "body": _body, "parser": _parser, "finishing": _finishing,
    "pool": _pool, "planner": _planner, "stopping": _stopping, "answering": _answering,
}
