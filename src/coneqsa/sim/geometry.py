"""Solid geometry of a scene spec: wall boxes derived from the rooms and doors, and object boxes.

The spec lists no walls. Every room edge is a wall ``wall_thickness`` thick, centred on the edge and
floor to ceiling, except the opening of each door lying on it. Collinear edges of neighbouring rooms
are merged first, so a shared wall appears once. Every solid is an axis-aligned box; the navigation
grid and the ray caster both work from these boxes and nothing else.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coneqsa.sim.spec import SceneSpec
from coneqsa.types import WALL_INSTANCE

__all__ = [
    "SolidBox",
    "boxes_array",
    "object_boxes",
    "scene_boxes",
    "wall_boxes",
]

_TOL = 1e-6


@dataclass(frozen=True, slots=True)
class SolidBox:
    """An axis-aligned box ``[x0, x1] x [y0, y1] x [z0, z1]`` in metres.

    ``instance`` is the index of the object in ``spec.objects``, or ``WALL_INSTANCE`` for a wall.
    """

    x0: float
    y0: float
    x1: float
    y1: float
    z0: float
    z1: float
    instance: int = WALL_INSTANCE

    @property
    def footprint(self) -> tuple[float, float, float, float]:
        return (self.x0, self.y0, self.x1, self.y1)

    @property
    def is_wall(self) -> bool:
        return self.instance == WALL_INSTANCE


def _union(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Merge overlapping or touching 1D intervals, sorted."""
    out: list[tuple[float, float]] = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1] + _TOL:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def cut_span(span: tuple[float, float], holes: Sequence[tuple[float, float]],
             keep_points: bool = False) -> list[tuple[float, float]]:
    """The parts of ``span`` outside every hole, longer than the tolerance (single points too when
    ``keep_points``)."""
    pieces = [span]
    for h0, h1 in holes:
        nxt = []
        for p0, p1 in pieces:
            if h1 <= p0 or h0 >= p1:
                nxt.append((p0, p1))
                continue
            if h0 > p0:
                nxt.append((p0, h0))
            if h1 < p1:
                nxt.append((h1, p1))
        pieces = nxt
    return [(a, b) for a, b in pieces if b - a > (-_TOL if keep_points else _TOL)]


def _edges(spec: SceneSpec) -> dict[tuple[str, float], list[tuple[float, float]]]:
    """Room edges grouped by line: ("x", c) is the vertical line x = c with its y-intervals."""
    lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for room in spec.rooms:
        x0, y0, x1, y1 = room.rect
        for x in (x0, x1):
            lines.setdefault(("x", round(x, 6)), []).append((y0, y1))
        for y in (y0, y1):
            lines.setdefault(("y", round(y, 6)), []).append((x0, x1))
    return lines


def wall_boxes(spec: SceneSpec) -> tuple[SolidBox, ...]:
    """The wall boxes of a scene, floor (z = 0) to ceiling (z = ``wall_height``), doors cut out.

    A wall run is extended by half a thickness past its outer ends so that corners close; the sides
    of a door opening are not, so an opening is exactly ``door.width`` wide.
    """
    half = spec.wall_thickness / 2.0
    out: list[SolidBox] = []
    for (axis, c), intervals in sorted(_edges(spec).items()):
        for run in _union(intervals):
            holes = []
            for door in spec.doors:
                along, across = (door.center[1], door.center[0]) if axis == "x" else door.center
                if abs(across - c) < _TOL and run[0] - _TOL <= along <= run[1] + _TOL:
                    holes.append((along - door.width / 2.0, along + door.width / 2.0))
            for a, b in cut_span(run, holes):
                a_ext = a - half if abs(a - run[0]) < _TOL else a
                b_ext = b + half if abs(b - run[1]) < _TOL else b
                if axis == "x":
                    out.append(SolidBox(c - half, a_ext, c + half, b_ext, 0.0, spec.wall_height))
                else:
                    out.append(SolidBox(a_ext, c - half, b_ext, c + half, 0.0, spec.wall_height))
    return tuple(out)


def object_boxes(spec: SceneSpec) -> tuple[SolidBox, ...]:
    """One box per object, in ``spec.objects`` order: footprint x ``elevation .. elevation + height``."""
    out = []
    for i, obj in enumerate(spec.objects):
        x0, y0, x1, y1 = obj.footprint
        out.append(SolidBox(x0, y0, x1, y1, obj.elevation, obj.top, i))
    return tuple(out)


def scene_boxes(spec: SceneSpec) -> tuple[SolidBox, ...]:
    """Every solid of the scene for rendering and ray casting: walls first, then objects."""
    return wall_boxes(spec) + object_boxes(spec)


def boxes_array(boxes: tuple[SolidBox, ...] | list[SolidBox]) -> tuple[np.ndarray, np.ndarray]:
    """Boxes as a float64 ``(N, 6)`` array of ``x0, y0, x1, y1, z0, z1`` and an int32 ``(N,)`` instances."""
    coords = np.array([(b.x0, b.y0, b.x1, b.y1, b.z0, b.z1) for b in boxes], dtype=np.float64)
    inst = np.array([b.instance for b in boxes], dtype=np.int32)
    return coords.reshape(-1, 6), inst
