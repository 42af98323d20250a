"""The parts of the Habitat backend that need no simulator: frames, paths, floors, budgets, semantics.

Habitat is y-up with the agent facing -z at zero rotation; ours is z-up with the floor plan in x-y
and yaw counter-clockwise from +x. The map is the proper rotation ``(x, y, z)_ours = (x_h, -z_h,
y_h - floor)``, so a Habitat rotation ``theta`` about +y is our yaw ``theta + pi/2``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from coneqsa.types import NO_INSTANCE, WALL_INSTANCE, Pose

__all__ = [
    "STRUCTURE_CATEGORIES",
    "WALL_CATEGORIES",
    "advance_along",
    "clean_depth",
    "floor_heights",
    "from_habitat",
    "habitat_angle",
    "habitat_quaternion",
    "heading_of",
    "instance_table",
    "island_of",
    "pose_from_habitat",
    "semantic_to_instance",
    "snap_point",
    "step_budget",
    "to_habitat",
    "yaw_from_habitat",
]

#: Semantic categories that are part of the building, not objects a question can be about.
WALL_CATEGORIES = frozenset({"wall", "walls", "window frame", "door frame"})
STRUCTURE_CATEGORIES = frozenset({"floor", "ceiling", "unknown", "void", "misc", "objects", "stairs", "beam"})


def to_habitat(x: float, y: float, floor_y: float, z: float = 0.0) -> np.ndarray:
    """Our point (x, y, height z above the floor) as a Habitat point."""
    return np.array([x, floor_y + z, -y], dtype=np.float64)


def from_habitat(point: Sequence[float], floor_y: float = 0.0) -> tuple[float, float, float]:
    """A Habitat point as ours: (x, y, height above ``floor_y``)."""
    hx, hy, hz = (float(v) for v in point)
    return (hx, -hz, hy - floor_y)


def habitat_angle(yaw: float) -> float:
    """The rotation about Habitat's +y axis that faces our ``yaw``."""
    return yaw - math.pi / 2.0


def yaw_from_habitat(theta: float) -> float:
    """Our yaw, in (-pi, pi], of a Habitat rotation ``theta`` about +y."""
    yaw = theta + math.pi / 2.0
    return math.atan2(math.sin(yaw), math.cos(yaw))


def habitat_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the Habitat agent rotation facing our ``yaw``."""
    half = habitat_angle(yaw) / 2.0
    return (math.cos(half), 0.0, math.sin(half), 0.0)


def pose_from_habitat(x: float, y: float, z: float, angle: float) -> tuple[Pose, float]:
    """A Habitat start (position and rotation about +y, as the authors' benchmark files give it):
    our pose and the floor height (Habitat y)."""
    px, py, _ = from_habitat((x, y, z), y)
    return Pose(px, py, yaw_from_habitat(angle)), float(y)


def advance_along(points: np.ndarray, budget_m: float) -> tuple[np.ndarray, bool]:
    """The prefix of a path (K x 3 Habitat points) at most ``budget_m`` long on the floor plan
    (x-z distance), ending inside a segment when needed; and whether it reaches the path's end."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) <= 1:
        return pts, True
    seg = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 2]))
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    if cum[-1] <= budget_m + 1e-9:
        return pts, True
    i = int(np.searchsorted(cum, budget_m, side="right")) - 1
    frac = (budget_m - cum[i]) / seg[i] if seg[i] > 0 else 0.0
    if frac <= 1e-9:
        return pts[: i + 1], False
    return np.vstack((pts[: i + 1], pts[i] + frac * (pts[i + 1] - pts[i]))), False


def heading_of(points: np.ndarray, default: float) -> float:
    """Our yaw along the last segment of a walked Habitat path that moves on the floor plan."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    for a, b in zip(pts[-2::-1], pts[:0:-1], strict=True):
        dx, dy = b[0] - a[0], -(b[2] - a[2])
        if math.hypot(dx, dy) > 1e-9:
            return math.atan2(dy, dx)
    return default


def floor_heights(ys: Iterable[float], *, bin_m: float = 0.1, min_share: float = 0.1,
                  merge_m: float = 1.0) -> list[float]:
    """Floor levels (Habitat y, ascending) from navmesh vertex heights: dense height bins, merged
    when closer than ``merge_m``. Stairs spread thinly over many bins, so they do not make floors."""
    y = np.sort(np.asarray(list(ys), dtype=np.float64))
    if y.size == 0:
        return []
    bins = np.floor((y - y[0]) / bin_m).astype(np.int64)
    ids, counts = np.unique(bins, return_counts=True)
    dense = ids[counts >= max(1, min_share * counts.max())]
    groups: list[list[int]] = []
    for b in dense:
        if groups and (b - groups[-1][-1]) * bin_m < merge_m:
            groups[-1].append(int(b))
        else:
            groups.append([int(b)])
    return [float(np.median(y[np.isin(bins, g)])) for g in groups]


def step_budget(area_m2: float, ratio: float = 3.0) -> int:
    """The paper's exploration budget, ``int(ratio * sqrt(area))`` steps (ratio 3), at least 1."""
    return max(1, int(ratio * math.sqrt(max(0.0, area_m2))))


def instance_table(entries: Iterable[tuple[int, str]]) -> tuple[np.ndarray, tuple[tuple[int, str], ...]]:
    """From (semantic id, category) pairs: a lookup table semantic id -> our instance value, and the
    objects in instance order. Walls map to ``WALL_INSTANCE``; floor, ceiling and unlabelled ids to
    ``NO_INSTANCE``; every other id to its index in the returned object list (sorted by id)."""
    pairs = sorted({(int(i), c.strip().lower()) for i, c in entries if int(i) >= 0})
    size = (pairs[-1][0] + 1) if pairs else 1
    table = np.full(size, NO_INSTANCE, dtype=np.int32)
    objects: list[tuple[int, str]] = []
    for sid, cat in pairs:
        if cat in WALL_CATEGORIES:
            table[sid] = WALL_INSTANCE
        elif cat and cat not in STRUCTURE_CATEGORIES:
            table[sid] = len(objects)
            objects.append((sid, cat))
    return table, tuple(objects)


def semantic_to_instance(semantic: np.ndarray, table: np.ndarray) -> np.ndarray:
    """A Habitat semantic image (ids) as our int32 instance image; unknown ids are ``NO_INSTANCE``."""
    sem = np.asarray(semantic).astype(np.int64)
    out = np.full(sem.shape, NO_INSTANCE, dtype=np.int32)
    ok = (sem >= 0) & (sem < len(table))
    out[ok] = table[sem[ok]]
    return out


def clean_depth(depth: np.ndarray, max_depth_m: float) -> np.ndarray:
    """Habitat depth (0 where nothing was hit) as ours: float32, ``max_depth_m`` where nothing is in range."""
    d = np.asarray(depth, dtype=np.float32)
    if d.ndim == 3:
        d = d[..., 0]
    bad = ~np.isfinite(d) | (d <= 0.0) | (d > max_depth_m)
    return np.where(bad, np.float32(max_depth_m), d).astype(np.float32)


def island_of(pathfinder: Any, point: np.ndarray) -> int:
    """The navmesh island of ``point`` (habitat-sim 0.3.x), or -1, the whole navmesh, where the pathfinder
    has no islands (0.2.x)."""
    return int(pathfinder.get_island(point)) if hasattr(pathfinder, "get_island") else -1


def snap_point(pathfinder: Any, point: np.ndarray, island: int) -> Any:
    """``point`` snapped onto ``island`` (habitat-sim 0.3.x), or onto the whole navmesh where the
    pathfinder has no islands (0.2.x, whose ``snap_point`` takes the point alone) or ``island`` is -1."""
    if island >= 0 and hasattr(pathfinder, "get_island"):
        return pathfinder.snap_point(point, island)
    return pathfinder.snap_point(point)
