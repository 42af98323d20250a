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
from dataclasses import dataclass, field, replace
from pathlib import Path

from coneqsa.dataset.io import scenario_digest
from coneqsa.dataset.schema import HabitatScene, InitPose, Scenario
from coneqsa.methods import MethodLike, resolve
from coneqsa.modules.allocation import round_robin
from coneqsa.protocol.blobs import BlobStore, MemoryBlobStore
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import EpisodeStart, ScenarioStarted
from coneqsa.runtime.assembly import Episode, build_modules
from coneqsa.runtime.calls import CallCounter
from coneqsa.runtime.kernel import Kernel
from coneqsa.runtime.stack import DEFAULT_PROFILE, run_profile
from coneqsa.runtime.team import merge_team_logs
from coneqsa.runtime.toolkit import AnnotatorFactory, Toolkit
from coneqsa.sim.spec import SceneSpec

__all__ = ["EpisodeResult", "Toolkit", "build_modules", "episode", "episode_seed", "run_scenario"]


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    scenario: str
    method: str
    events: tuple[Message, ...]
    steps: int
    wall_s: float
    model_calls: dict[str, int] = field(default_factory=dict)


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
                   calls if calls is not None else CallCounter(), lambda: factory(scene, ep_seed),
                   run_profile(toolkit.stack.config, perception))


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
    if ep.method.separate_robots:
        return _independent(ep, seed, annotator_factory, base_dir, perception, t0)
    log = Kernel.in_process(f"{scenario.id}/{name}", build_modules(ep)).run(
        EpisodeStart(scenario=scenario.id, max_steps=scenario.max_steps))
    steps = sum(1 for e in log if e.type == "step_taken")
    return EpisodeResult(scenario.id, name, tuple(log), steps, time.perf_counter() - t0, ep.calls.counts())


def _independent(ep: Episode, seed: int, annotator_factory: AnnotatorFactory | None, base_dir: str | Path | None,
                 perception: str, t0: float) -> EpisodeResult:
    """Independent robots: each robot's episode alone (one robot, its own modules, the questions dealt to it,
    its start pose), merged on the clock into one team log (``runtime.team.merge_team_logs``)."""
    sc, name, team = ep.scenario, ep.method.name, ep.team()
    single = ep.method.with_robots(1)
    dealt = round_robin([q.arrival_s for q in sc.questions], ep.robots)
    logs, calls = [], CallCounter()
    for r, idx in enumerate(dealt):
        if not idx:  # more robots than questions: this one stands
            logs.append([])
            continue
        p = team.poses[r]
        part = sc.model_copy(update={"questions": tuple(sc.questions[i] for i in idx), "init_pose": InitPose(
            x=p.x, y=p.y, yaw=p.yaw), "init_poses": None})
        sub = episode(part, single, ep.toolkit, seed=seed, annotator_factory=annotator_factory, base_dir=base_dir,
                      perception=perception, calls=calls)
        sub = replace(sub, scene=ep.scene, seed=ep.seed, stream=r)
        label = f"{sc.id}/{name}#r{r}"
        logs.append(Kernel.in_process(label, build_modules(sub)).run(
            EpisodeStart(scenario=sc.id, max_steps=sc.max_steps)))
    episode_id = f"{sc.id}/{name}"
    header = ScenarioStarted(t=0.0, scenario=sc.id, method=name, max_steps=sc.max_steps,
                             step_seconds=ep.method.agent.step_seconds, n_questions=len(sc.questions),
                             scenario_digest=scenario_digest(sc, ep.scene), id=f"{episode_id}#start",
                             episode=episode_id)
    started = team.event(ep.method.spec.allocation.use).model_copy(update={"id": f"{episode_id}#team",
                                                                           "episode": episode_id})
    log = merge_team_logs(header, started, logs)
    steps = sum(1 for e in log if e.type == "step_taken")
    return EpisodeResult(sc.id, name, tuple(log), steps, time.perf_counter() - t0, calls.counts())

