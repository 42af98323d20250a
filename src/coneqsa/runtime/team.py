"""A team of robots on one episode: where they start, and independent robots' episodes merged on the clock.

Start poses come from the scenario (``init_poses``, the first N) or, without them, robot 0 starts at
``init_pose`` and each other robot at a free cell of the region robot 0 can reach, drawn from the
episode's seed and the robot's index (so the same scene and seed give the same team). Either way the
poses are checked against the scene's free space before anything runs, and logged (``team_started``).
This is the simulator's side: it reads the scene's free space, as the environment does; the agent's
modules never see it.

Independent robots (the ``independent`` allocation) share nothing, so each runs as an episode of its
own on the questions dealt to it; ``merge_team_logs`` lays their logs on one clock as one team log.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from coneqsa.dataset.schema import InitPose, Scenario
from coneqsa.errors import DatasetError, Problem
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import ScenarioFinished, ScenarioStarted, StepTaken, TeamStarted
from coneqsa.types import Pose

__all__ = ["TeamStart", "merge_team_logs", "team_start"]


@dataclass(frozen=True, slots=True)
class TeamStart:
    """The team's start poses, robot by robot, and where they come from."""

    poses: tuple[Pose, ...]
    source: Literal["init_poses", "derived"]

    def event(self, allocation: str) -> TeamStarted:
        return TeamStarted(t=0.0, robots=tuple((p.x, p.y, p.yaw) for p in self.poses), source=self.source,
                           allocation=allocation)


def _pose(p: InitPose) -> Pose:
    return Pose(float(p.x), float(p.y), float(p.yaw))


def team_start(scenario: Scenario, robots: int, seed: int, navgrid: Any) -> TeamStart:
    """The start poses of a team of ``robots`` (>= 2) on ``scenario`` (see the module docstring).
    ``navgrid``: the scene's navigation grid (``sim.navgrid.NavGrid``). Too few ``init_poses``, or one
    off the free space robot 0 can reach, is a ``DatasetError`` naming the field."""
    where = f"scenario {scenario.id}"
    first = _pose(scenario.init_pose)
    if scenario.init_poses is not None:
        given = scenario.init_poses
        if len(given) < robots:
            raise DatasetError(f"too few start poses in {where}", [Problem(
                where, "init_poses", f"lists {len(given)} start pose(s); a team of {robots} robots needs {robots}")])
        poses = tuple(_pose(p) for p in given[:robots])
        home = (poses[0].x, poses[0].y)
        for i, p in enumerate(poses):
            if not navgrid.is_free(p.x, p.y) or not navgrid.connected(home, (p.x, p.y)):
                raise DatasetError(f"start pose off the navigable area in {where}", [Problem(
                    where, f"init_poses[{i}]", f"(x={p.x:g}, y={p.y:g}) is not on the free space the first robot "
                    "can reach; move it onto the floor of a room")])
        return TeamStart(poses, "init_poses")
    if not navgrid.is_free(first.x, first.y):
        raise DatasetError(f"start pose off the navigable area in {where}", [Problem(
            where, "init_pose", f"(x={first.x:g}, y={first.y:g}) is not on free space")])
    region = np.flatnonzero(navgrid.labels.ravel() == navgrid.component_of(first.x, first.y))
    home = np.ravel_multi_index(navgrid.world_to_cell(first.x, first.y), navgrid.shape)
    region = region[region != home]
    if len(region) < robots - 1:
        raise DatasetError(f"no room for a team in {where}", [Problem(
            where, "init_pose", f"the free space around it holds {len(region) + 1} cells, fewer than {robots} robots")])
    rng = np.random.default_rng([seed & 0xFFFFFFFF, 0x7EA3])
    cells = rng.choice(region, size=robots - 1, replace=False)
    yaws = rng.uniform(-math.pi, math.pi, size=robots - 1)
    others = []
    for cell, yaw in zip(cells.tolist(), yaws.tolist(), strict=True):
        x, y = navgrid.cell_to_world(*np.unravel_index(cell, navgrid.shape))
        others.append(Pose(round(float(x), 3), round(float(y), 3), round(float(yaw), 4)))
    return TeamStart((first, *others), "derived")


def merge_team_logs(header: ScenarioStarted, team: TeamStarted, logs: Sequence[Sequence[Message]]) -> list[Message]:
    """Independent robots' episode logs (``logs[r]``: robot r's own episode on its questions) as one team
    log: the whole scenario's header and the team, then every robot's events on one clock (by time, then
    robot, then each log's own order), steps numbered anew and tagged with their robot, and one
    ``scenario_finished`` with every step and what each robot remembers."""
    tagged = []
    for r, log in enumerate(logs):
        for i, e in enumerate(log):
            if isinstance(e, ScenarioStarted | ScenarioFinished):
                continue
            tagged.append((e.t, r, i, e))
    tagged.sort(key=lambda x: x[:3])
    out: list[Message] = [header, team]
    step = 0
    for _, r, _, e in tagged:
        if isinstance(e, StepTaken):
            step += 1
            e = e.model_copy(update={"step": step, "robot": r})
        elif "robot" in type(e).model_fields:
            e = e.model_copy(update={"robot": r})
        out.append(e)
    ends = [e for log in logs for e in log if isinstance(e, ScenarioFinished)]
    objects = tuple(sorted({o for e in ends for o in e.objects}))
    t_end = max((e.t for e in out), default=0.0)
    out.append(ScenarioFinished(t=t_end, scenario=header.scenario, steps=step, objects=objects,
                                id=f"{header.episode}#end", episode=header.episode))
    return out
