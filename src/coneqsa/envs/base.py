"""The Environment protocol: what the agent may ask of a world, built-in simulator or Habitat alike.

Small on purpose (Gymnasium's lesson): reset to a scene and pose, step towards a target pose,
read the current pose. An environment owns its clock-free physics; the runtime owns the clock.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from coneqsa.types import CameraIntrinsics, Observation, Pose

__all__ = ["Environment"]


@runtime_checkable
class Environment(Protocol):
    """A single-floor indoor world with one agent and one RGB-D camera.

    ``step`` moves the agent along a collision-free shortest path towards ``target`` by at most
    ``max_step_m`` metres, turns it to face the direction of travel (or ``target.yaw`` once there),
    and returns one observation. A target off free space is snapped to the nearest free cell.
    """

    intrinsics: CameraIntrinsics
    max_step_m: float

    def reset(self, scene: Any, init_pose: Pose, *, seed: int | None = None) -> Observation: ...

    def step(self, target: Pose) -> Observation: ...

    @property
    def pose(self) -> Pose: ...

    def close(self) -> None: ...
