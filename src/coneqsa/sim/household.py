"""The built-in household simulator: an ``Environment`` over a scene spec, a navigation grid and a ray caster.

A step follows the grid's shortest path towards the target for at most ``max_step_m`` metres of path
length, turns to face the last motion (or ``target.yaw`` once the target is reached) and renders one
observation. Physics is deterministic: the same scene, initial pose and targets give identical
observations. Grid and camera are built once per scene and kept, so resetting to a scene seen before
costs only a render. Moves and renders are pure functions of (scene, pose[, target]), so the last few
thousand of each are remembered: episodes of several methods on one scene walk the same poses often
(59 % of the views of the default bench), and a view seen before is returned read-only, not recomputed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coneqsa.errors import NavigationError, Problem, ValidationError
from coneqsa.memo import BoundedMemo
from coneqsa.sim.camera import Raycaster
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.spec import ObjectSpec, SceneSpec, read_scene
from coneqsa.types import CameraIntrinsics, Observation, Pose

__all__ = ["HouseholdEnv"]


@dataclass(frozen=True, slots=True)
class _SceneAssets:
    spec: SceneSpec
    navgrid: NavGrid
    raycaster: Raycaster


def _advance(path: np.ndarray, budget: float, grid: NavGrid) -> tuple[np.ndarray, bool]:
    """The prefix of ``path`` no longer than ``budget`` metres, and whether it reaches the path's end.

    The prefix ends on a path point or on a free point interpolated inside the next segment.
    """
    seg = np.hypot(*np.diff(path, axis=0).T)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    if cum[-1] <= budget + 1e-9:
        return path, True
    i = int(np.searchsorted(cum, budget, side="right")) - 1  # last point within budget
    frac = (budget - cum[i]) / seg[i] if seg[i] > 0 else 0.0
    inter = path[i] + frac * (path[i + 1] - path[i])
    if frac > 1e-9 and grid.is_free(float(inter[0]), float(inter[1])):
        return np.vstack((path[: i + 1], inter[None, :])), False
    return path[: i + 1], False


_VIEWS_KEPT = 1024  # about 150 MB of 160x120 views: the current scene's poses, for every method on it
_MOVES_KEPT = 4096


class HouseholdEnv:
    """The offline household simulator behind the ``Environment`` protocol."""

    def __init__(self, intrinsics: CameraIntrinsics | None = None, max_step_m: float = 3.0,
                 resolution: float = 0.1, robot_radius: float = 0.2, render_rgb: bool = False) -> None:
        problems = []
        if not max_step_m > 0:
            problems.append(Problem("HouseholdEnv", "max_step_m", f"must be > 0, got {max_step_m}"))
        if not resolution > 0:
            problems.append(Problem("HouseholdEnv", "resolution", f"must be > 0, got {resolution}"))
        if not robot_radius >= 0:
            problems.append(Problem("HouseholdEnv", "robot_radius", f"must be >= 0, got {robot_radius}"))
        if problems:
            raise ValidationError("invalid household simulator settings", problems)
        self.intrinsics: CameraIntrinsics = intrinsics or CameraIntrinsics()
        self.max_step_m: float = float(max_step_m)
        self.resolution = float(resolution)
        self.robot_radius = float(robot_radius)
        self.render_rgb = bool(render_rgb)
        self._cache: dict[str, _SceneAssets] = {}
        # (scene id, pose) -> (depth, instance), read-only; (scene id, step length, pose, target) -> (path, end)
        self._views: BoundedMemo[tuple] = BoundedMemo(_VIEWS_KEPT)
        self._moves: BoundedMemo[tuple] = BoundedMemo(_MOVES_KEPT)
        self._assets: _SceneAssets | None = None
        self._pose: Pose | None = None
        self._steps = 0
        self._history: list[Pose] = []
        self._last_path = np.empty((0, 2))

    # ------------------------------------------------------------------------------ protocol
    def reset(self, scene: SceneSpec | str | Path, init_pose: Pose, *,
              seed: int | None = None) -> Observation:
        """Load ``scene`` (a spec or a scene JSON path), place the agent at ``init_pose``, observe (step 0).

        ``seed`` is accepted for the protocol; the simulator draws no random numbers.
        Raises ``NavigationError`` when ``init_pose`` is not on free space.
        """
        spec = scene if isinstance(scene, SceneSpec) else read_scene(scene)
        assets = self._assets_for(spec)
        if not assets.navgrid.is_free(init_pose.x, init_pose.y):
            raise NavigationError(f"init_pose (x={init_pose.x:.3f}, y={init_pose.y:.3f}) of scene "
                                  f"{spec.id!r} is not on free space")
        self._assets = assets
        self._pose = Pose(float(init_pose.x), float(init_pose.y), float(init_pose.yaw))
        self._steps = 0
        self._history = [self._pose]
        self._last_path = np.array([[self._pose.x, self._pose.y]])
        return self._observe()

    def step(self, target: Pose) -> Observation:
        """Move towards ``target`` along a shortest path by at most ``max_step_m``, then observe.

        A target off free space, or in a region the agent cannot reach, is snapped to the nearest
        cell the agent can reach.
        """
        assets, pose = self._require()
        key = (assets.spec.id, self.max_step_m, pose.x, pose.y, pose.yaw, float(target.x), float(target.y),
               float(target.yaw))
        move = self._moves.get(key)
        if move is None:
            move = self._moves.put(key, self._move(assets.navgrid, pose, target))
        done, self._pose = move
        self._steps += 1
        self._history.append(self._pose)
        self._last_path = done
        return self._observe()

    @property
    def pose(self) -> Pose:
        return self._require()[1]

    def close(self) -> None:
        """Forget the cached scenes; the environment can be reset again afterwards."""
        self._cache.clear()
        self._views.clear()
        self._moves.clear()
        self._assets = None
        self._pose = None

    # ------------------------------------------------------------------------------ extras
    def twin(self) -> HouseholdEnv:
        """Another robot in the same world: its own pose and step count, this simulator's settings and its
        scene, move and view caches (pure functions of scene, pose and target, so shared safely)."""
        other = HouseholdEnv(self.intrinsics, self.max_step_m, self.resolution, self.robot_radius, self.render_rgb)
        other._cache, other._views, other._moves = self._cache, self._views, self._moves
        return other

    @property
    def scene(self) -> SceneSpec:
        return self._require()[0].spec

    @property
    def navgrid(self) -> NavGrid:
        return self._require()[0].navgrid

    def navgrid_for(self, scene: SceneSpec) -> NavGrid:
        """The navigation grid of a scene (built once and cached), before or after ``reset``."""
        return self._assets_for(scene).navgrid

    @property
    def raycaster(self) -> Raycaster:
        return self._require()[0].raycaster

    @property
    def objects(self) -> tuple[ObjectSpec, ...]:
        """The scene's objects; instance index ``i`` in an observation is ``objects[i]``."""
        return self._require()[0].spec.objects

    @property
    def path_history(self) -> list[Pose]:
        """The pose of every observation since reset, in order (index = ``Observation.step``)."""
        self._require()
        return list(self._history)

    @property
    def last_path(self) -> np.ndarray:
        """The (K, 2) world points the last step went through, from the previous pose to the current one."""
        self._require()
        return self._last_path.copy()

    # ------------------------------------------------------------------------------ internals
    def _assets_for(self, spec: SceneSpec) -> _SceneAssets:
        cached = self._cache.get(spec.id)
        if cached is not None and cached.spec == spec:
            return cached
        if cached is not None:  # another scene under a known id: what was remembered of the old one goes
            self._views.clear()
            self._moves.clear()
        grid = NavGrid.from_scene(spec, resolution=self.resolution, robot_radius=self.robot_radius)
        assets = _SceneAssets(spec, grid, Raycaster(spec, self.intrinsics))
        self._cache[spec.id] = assets
        return assets

    def _move(self, grid: NavGrid, pose: Pose, target: Pose) -> tuple[np.ndarray, Pose]:
        gx, gy = grid.nearest_free(target.x, target.y, reachable_from=(pose.x, pose.y))
        path = grid.shortest_path((pose.x, pose.y), (gx, gy))
        done, reached = _advance(path, self.max_step_m, grid)
        end = done[-1]
        if reached:
            yaw = float(target.yaw)
        else:
            moves = np.diff(done, axis=0)
            moving = np.flatnonzero(np.hypot(moves[:, 0], moves[:, 1]) > 1e-9)
            yaw = math.atan2(moves[moving[-1], 1], moves[moving[-1], 0]) if len(moving) else pose.yaw
        done.flags.writeable = False
        return done, Pose(float(end[0]), float(end[1]), yaw)

    def _require(self) -> tuple[_SceneAssets, Pose]:
        if self._assets is None or self._pose is None:
            raise NavigationError("the household environment has no scene: call reset() first")
        return self._assets, self._pose

    def _observe(self) -> Observation:
        assets, pose = self._require()
        key = (assets.spec.id, pose.x, pose.y, pose.yaw)
        view = self._views.get(key)
        if view is None:
            depth, inst = assets.raycaster.render(pose)
            depth.flags.writeable = inst.flags.writeable = False
            view = self._views.put(key, (depth, inst))
        depth, inst = view
        rgb = assets.raycaster.false_color(depth, inst) if self.render_rgb else None
        return Observation(step=self._steps, pose=pose, depth=depth, instance=inst,
                           intrinsics=self.intrinsics, rgb=rgb)
