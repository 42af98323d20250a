"""Re-simulation for display: an episode's scene, its poses, and the floor each pose saw.

A log holds poses, not pixels: the floor plan, the explored area and the camera views are re-rendered
from the logged poses by the built-in simulator. A figure is evaluation, so it may read the scene;
nothing here feeds the agent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.path import Path as MplPath

from coneqsa.dataset.schema import Dataset
from coneqsa.sim.spec import SceneSpec
from coneqsa.timeline import EpisodeLog
from coneqsa.types import NO_INSTANCE, CameraIntrinsics, Pose

if TYPE_CHECKING:
    from coneqsa.sim.camera import Raycaster

__all__ = [
    "BLANK_VIEW_M",
    "CELL_M",
    "SceneContext",
    "display_grid",
    "episode_masks",
    "episode_poses",
    "explored_mask",
    "find_scene",
    "scene_context",
]

#: Side in metres of a cell of the display grid (explored masks, fog).
CELL_M = 0.1
#: Reach in metres of the field-of-view wedge that stands in for a view when there is no scene.
BLANK_VIEW_M = 2.5


@dataclass(frozen=True, slots=True)
class SceneContext:
    """The floor plan for an episode, when one was found; ``note`` says why not otherwise."""

    spec: SceneSpec | None
    init_pose: Pose | None
    note: str = ""


def find_scene(log_path: str | Path, scenario: str, dataset: str | Path | None = None) -> SceneContext:
    """The scene of ``scenario`` from ``dataset``, else from the bench folder's dataset.json (DIR/logs/m/s.jsonl).

    An explicit ``dataset`` that cannot be read raises; a missing implicit one gives an empty context
    whose ``note`` says so, and the figure draws on a blank plan.
    """
    from coneqsa.dataset.io import load_dataset

    if dataset is None:
        parents = Path(log_path).resolve().parents
        guess = parents[2] / "dataset.json" if len(parents) > 2 else None
        if guess is None or not guess.is_file():
            return SceneContext(None, None, "no dataset.json beside the logs; pass --dataset")
        dataset = guess
    dataset = Path(dataset)
    if not dataset.is_file():
        from coneqsa.errors import DatasetError

        raise DatasetError(f"{dataset}: dataset not found")
    return scene_context(load_dataset(dataset, check_scenes=False), scenario, dataset.parent, dataset.name)


def scene_context(ds: Dataset, scenario: str, base_dir: str | Path | None = None,
                  name: str = "the dataset") -> SceneContext:
    """The built-in scene and start pose of ``scenario`` in a loaded dataset (empty, with a note, if none)."""
    from coneqsa.dataset.io import resolve_scene
    from coneqsa.errors import DatasetError

    sc = next((s for s in ds.scenarios if s.id == scenario), None)
    if sc is None:
        return SceneContext(None, None, f"scenario {scenario} is not in {name}")
    init = Pose(sc.init_pose.x, sc.init_pose.y, sc.init_pose.yaw)
    try:
        return SceneContext(resolve_scene(sc, base_dir), init)
    except DatasetError:
        return SceneContext(None, init, "not a built-in scene")


# ------------------------------------------------------------------------------------------ geometry
def episode_poses(ep: EpisodeLog, ctx: SceneContext) -> list[Pose]:
    """The start pose (when known; a team's first robot's) followed by the pose after each step (of
    whichever robot took it)."""
    poses = [Pose(*s.pose) for s in ep.steps]
    start = Pose(*ep.team[0]) if ep.team else ctx.init_pose or (poses[0] if poses else Pose(0.0, 0.0))
    return [start, *poses]


def episode_masks(spec: SceneSpec | None, ep: EpisodeLog, poses: Sequence[Pose], origin: tuple[float, float],
                  shape: tuple[int, int]) -> np.ndarray:
    """``explored_mask`` of ``poses`` (``episode_poses``), a team's other start views included: mask ``k``
    is what was seen once ``k`` steps were taken."""
    others = [Pose(*p) for p in ep.team[1:]]
    return explored_mask(spec, [*others, *poses], origin, shape)[len(others):]


def display_grid(ep: EpisodeLog, ctx: SceneContext, poses: Sequence[Pose]) -> tuple[float, float, int, int]:
    """Origin and shape of the display grid: the scene's bounds, or the trajectory's plus a margin."""
    if ctx.spec is not None:
        x0, y0, x1, y1 = ctx.spec.bounds
    else:
        xs, ys = [p.x for p in poses], [p.y for p in poses]
        m = BLANK_VIEW_M + 0.5
        x0, y0, x1, y1 = min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m
    return x0, y0, max(1, math.ceil((x1 - x0) / CELL_M)), max(1, math.ceil((y1 - y0) / CELL_M))


def explored_mask(spec: SceneSpec | None, poses: Sequence[Pose], origin: tuple[float, float],
                  shape: tuple[int, int], intrinsics: CameraIntrinsics | None = None) -> np.ndarray:
    """Cumulative seen masks, one (ny, nx) bool image per pose, for display only.

    With a scene each pose's view is re-rendered: the farthest floor seen in each image column closes
    a fan around the camera, and the footprint of every object filling 30 pixels or more counts as
    seen. Without a scene a field-of-view wedge of 2.5 m stands in.
    """
    k = intrinsics or CameraIntrinsics()
    nx, ny = shape
    xs = origin[0] + (np.arange(nx) + 0.5) * CELL_M
    ys = origin[1] + (np.arange(ny) + 0.5) * CELL_M
    gx, gy = np.meshgrid(xs, ys)
    centres = np.column_stack([gx.ravel(), gy.ravel()])
    caster = None
    if spec is not None:
        from coneqsa.sim.camera import Raycaster

        caster = Raycaster(spec, k)
    out = np.zeros((len(poses), ny, nx), dtype=bool)
    acc = np.zeros(ny * nx, dtype=bool)
    for i, pose in enumerate(poses):
        fan, seen = _view(caster, pose, k)
        _fill(acc, centres, fan)
        for j in seen:
            fx0, fy0, fx1, fy1 = spec.objects[j].footprint  # type: ignore[union-attr]
            _fill(acc, centres, np.array([[fx0, fy0], [fx1, fy0], [fx1, fy1], [fx0, fy1], [fx0, fy0]]))
        out[i] = _smooth(acc.reshape(ny, nx))
    return out


def _fill(acc: np.ndarray, centres: np.ndarray, polygon: np.ndarray) -> None:
    """Set the cells of ``acc`` whose centres lie inside ``polygon`` (tested only within its bounding box)."""
    lo, hi = polygon.min(axis=0), polygon.max(axis=0)
    near = ((centres[:, 0] >= lo[0]) & (centres[:, 0] <= hi[0]) & (centres[:, 1] >= lo[1])
            & (centres[:, 1] <= hi[1]))
    if near.any():
        inside = MplPath(polygon).contains_points(centres[near])
        acc[np.flatnonzero(near)[inside]] = True


def _smooth(mask: np.ndarray) -> np.ndarray:
    """Close the slivers between neighbouring fans and grow 0.1 m into what they border."""
    from scipy.ndimage import binary_closing, binary_dilation

    return binary_dilation(binary_closing(mask, iterations=2), iterations=1)


def _view(caster: Raycaster | None, pose: Pose, k: CameraIntrinsics,
          min_pixels: int = 30) -> tuple[np.ndarray, list[int]]:
    """Polygon (camera, then one point per image column) bounding the floor seen from ``pose``, and the
    indices of the objects that fill at least ``min_pixels`` of the view."""
    xcam = (np.arange(k.width) + 0.5 - k.width / 2.0) / k.focal_px
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = c + xcam * s, s - xcam * c
    seen: list[int] = []
    if caster is None:
        reach = np.full(k.width, BLANK_VIEW_M / np.sqrt(1.0 + xcam**2))
    else:
        depth, inst = caster.render(pose)
        ycam = (k.height / 2.0 - (np.arange(k.height) + 0.5)) / k.focal_px
        floor = (inst == NO_INSTANCE) & (ycam < 0.0)[:, None]
        reach = np.where(floor, depth, 0.0).max(axis=0)
        ids, counts = np.unique(inst[inst >= 0], return_counts=True)
        seen = [int(i) for i, n in zip(ids, counts, strict=True) if n >= min_pixels]
    pts = np.column_stack([pose.x + reach * dx, pose.y + reach * dy])
    return np.vstack([[pose.x, pose.y], pts, [pose.x, pose.y]]), seen
