"""The agent's body: the environment and the annotator on the bus (adapters in a handler; not a paper box).

It takes the Planner's moves, steps the environment (one step costs ``step_seconds`` of clock), runs
the annotator on the observation and publishes it with its arrays in the blob store. It is the one
place the simulator's observation (instance ids included) exists; modules see the annotated record.
A team has one body per robot (``body``, ``body1``, ...), each with its own environment state and
annotator, taking only the moves addressed to it.
"""

from __future__ import annotations

from dataclasses import dataclass

from coneqsa.envs.base import Environment
from coneqsa.modules.base import Module, Outbox
from coneqsa.modules.group_memory import record_view
from coneqsa.perception.base import Annotator
from coneqsa.protocol.blobs import ArrayDigests, BlobStore, put_array
from coneqsa.protocol.messages import EpisodeStart, MoveCommand, Moving, Observed, body_name
from coneqsa.types import Observation, Pose

__all__ = ["Body", "BodyConfig"]


@dataclass(frozen=True, slots=True)
class BodyConfig:
    """``step_seconds``: clock cost of one exploration step; ``max_step_m``: how far one step goes."""

    step_seconds: float = 10.0
    max_step_m: float = 3.0


class Body(Module):
    name = "body"
    subscribes = (EpisodeStart, MoveCommand)

    def __init__(self, env: Environment, annotator: Annotator, blobs: BlobStore, *, scene: object,
                 init_pose: Pose, seed: int, config: BodyConfig = BodyConfig(),
                 digests: ArrayDigests | None = None, robot: int = 0, stream: int | None = None) -> None:
        """``digests``: a memo of arrays hashed before, which may outlive the episode (``ArrayDigests``).
        ``robot``: this body's index in its team (0 for a single agent). ``stream`` (default ``robot``): the
        annotator's per-view noise stream, its own for each robot of a team (an independent robot runs as a
        single agent on the stream of its index); the persistent errors are the world's (the seed's)."""
        self.name = body_name(robot)  # type: ignore[misc]  # the module name, one per robot
        super().__init__()
        self.env, self.annotator, self.blobs, self.config = env, annotator, blobs, config
        self.digests = digests if digests is not None else ArrayDigests()
        self._scene, self._init, self._seed, self.robot = scene, init_pose, seed, robot
        self._stream = robot if stream is None else stream

    def on_episode_start(self, msg: EpisodeStart) -> Outbox:
        if hasattr(self.env, "max_step_m"):
            self.env.max_step_m = self.config.max_step_m  # type: ignore[attr-defined]
        obs = self.env.reset(self._scene, self._init, seed=self._seed)
        if self._stream == 0:
            self.annotator.reset(seed=self._seed)
        else:
            self.annotator.reset(seed=self._seed, stream=self._stream)
        return [self._observed(obs, msg.t)]

    def on_move_command(self, msg: MoveCommand) -> Outbox:
        until = msg.t + self.config.step_seconds
        obs = self.env.step(Pose(*msg.target))
        return [Moving(t=msg.t, until=until, robot=self.robot), self._observed(obs, until)]

    def _observed(self, obs: Observation, t: float) -> Observed:
        record = self.annotator.annotate(obs)
        i = obs.intrinsics
        intr = {"width": float(i.width), "height": float(i.height), "hfov_deg": i.hfov_deg, "height_m": i.height_m,
                "max_depth_m": i.max_depth_m}
        rgb = None if obs.rgb is None else put_array(self.blobs, obs.rgb, self.digests)
        return Observed(t=t, step=obs.step, pose=(obs.pose.x, obs.pose.y, obs.pose.yaw), record=record_view(record),
                        depth=put_array(self.blobs, obs.depth, self.digests), intrinsics=intr, rgb=rgb,
                        robot=self.robot)
