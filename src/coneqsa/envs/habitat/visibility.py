"""Which object each pixel of a Habitat depth image shows, for scenes exported from a built-in spec.

Our exported meshes carry no semantic annotation habitat-sim 0.2.2 can render, so the environment labels a
pixel from what Habitat measured: the pixel's depth is back-projected to the surface point it hit, and the
point belongs to the smallest solid (object or wall box) it lies on, within ``tolerance_m``. Floor,
ceiling (any point within the tolerance of it, where it meets the walls too) and pixels with nothing in
range are ``NO_INSTANCE``, as in the built-in ray caster. This is the
simulator's side reading its own scene (the agent never sees instance images).
"""

from __future__ import annotations

import numba
import numpy as np

from coneqsa.perception.backproject import camera_basis
from coneqsa.sim.geometry import boxes_array, scene_boxes
from coneqsa.sim.spec import SceneSpec
from coneqsa.types import NO_INSTANCE, CameraIntrinsics, Pose

__all__ = ["DEFAULT_TOLERANCE_M", "SceneSolids"]

#: How far (m) a depth point may lie from a box's surface and still be on it: Habitat's float depth is
#: good to millimetres on boxes; the margin covers that and the meshes' float32 vertices.
DEFAULT_TOLERANCE_M = 0.02


#: Side (m) of the floor-plan cells that index the solids: a point is tested against its cell's solids only.
_CELL_M = 0.5


@numba.njit(cache=True)
def _label(depth, max_depth, fx, fy, cx, cy, basis, boxes, inst, volume, tol, ceiling, origin_x, origin_y, cell,
           ncols, nrows, starts, members, out):
    height, width = depth.shape
    for r in range(height):
        yu = (cy - (r + 0.5)) / fy
        for q in range(width):
            out[r, q] = NO_INSTANCE
            d = depth[r, q]
            if d >= max_depth:
                continue
            xr = (q + 0.5 - cx) / fx
            # the surface point the pixel saw, as perception.backproject computes it
            x = basis[0, 0] + d * (basis[1, 0] + xr * basis[2, 0] + yu * basis[3, 0])
            y = basis[0, 1] + d * (basis[1, 1] + xr * basis[2, 1] + yu * basis[3, 1])
            z = basis[0, 2] + d * (basis[1, 2] + xr * basis[2, 2] + yu * basis[3, 2])
            out[r, q] = _solid_at(x, y, z, boxes, inst, volume, tol, ceiling, origin_x, origin_y, cell, ncols,
                                  nrows, starts, members)


@numba.njit(cache=True)
def _solid_at(x, y, z, boxes, inst, volume, tol, ceiling, origin_x, origin_y, cell, ncols, nrows, starts, members):
    """The instance of the smallest solid the point (x, y, z) lies on, else NO_INSTANCE."""
    found = NO_INSTANCE
    if z >= ceiling - tol:  # the ceiling, also where it meets a wall
        return found
    col = int(np.floor((x - origin_x) / cell))
    row = int(np.floor((y - origin_y) / cell))
    if col < 0 or row < 0 or col >= ncols or row >= nrows:
        return found
    c = row * ncols + col
    best = np.inf
    for j in range(starts[c], starts[c + 1]):
        k = members[j]
        b = boxes[k]
        if (b[0] - tol <= x <= b[2] + tol and b[1] - tol <= y <= b[3] + tol
                and b[4] - tol <= z <= b[5] + tol and volume[k] < best):
            best = volume[k]
            found = inst[k]
    return found


class SceneSolids:
    """The solids of one scene spec (walls and objects, ``sim.geometry``), ready to label depth images."""

    def __init__(self, spec: SceneSpec, tolerance_m: float = DEFAULT_TOLERANCE_M) -> None:
        self.spec = spec
        self.tolerance_m = tol = float(tolerance_m)
        self._boxes, self._inst = boxes_array(scene_boxes(spec))
        b = self._boxes
        self._volume = np.ascontiguousarray((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]) * (b[:, 5] - b[:, 4]))
        # A grid of floor-plan cells, each listing the solids that reach into it (with the tolerance).
        self._origin = (float(b[:, 0].min()) - tol, float(b[:, 1].min()) - tol) if len(b) else (0.0, 0.0)
        ox, oy = self._origin
        self._ncols = max(1, int(np.ceil((float(b[:, 2].max()) + tol - ox) / _CELL_M))) if len(b) else 1
        self._nrows = max(1, int(np.ceil((float(b[:, 3].max()) + tol - oy) / _CELL_M))) if len(b) else 1
        cells: list[list[int]] = [[] for _ in range(self._ncols * self._nrows)]
        for k, (x0, y0, x1, y1, _z0, _z1) in enumerate(b):
            c0, c1 = int((x0 - tol - ox) // _CELL_M), int((x1 + tol - ox) // _CELL_M)
            r0, r1 = int((y0 - tol - oy) // _CELL_M), int((y1 + tol - oy) // _CELL_M)
            for r in range(max(r0, 0), min(r1, self._nrows - 1) + 1):
                for c in range(max(c0, 0), min(c1, self._ncols - 1) + 1):
                    cells[r * self._ncols + c].append(k)
        self._starts = np.cumsum([0, *(len(m) for m in cells)]).astype(np.int64)
        self._members = np.array([k for m in cells for k in m], dtype=np.int64)

    def instance_image(self, depth: np.ndarray, intrinsics: CameraIntrinsics, pose: Pose) -> np.ndarray:
        """An int32 HxW instance image (indices into ``spec.objects``, ``WALL_INSTANCE``, ``NO_INSTANCE``)."""
        d = np.ascontiguousarray(depth, dtype=np.float64)
        k = intrinsics
        basis = np.ascontiguousarray(np.stack(camera_basis(pose, k)))
        out = np.empty(d.shape, dtype=np.int32)
        _label(d, float(k.max_depth_m), k.fx, k.fy, k.cx, k.cy, basis, self._boxes, self._inst, self._volume,
               self.tolerance_m, float(self.spec.wall_height), self._origin[0], self._origin[1], _CELL_M,
               self._ncols, self._nrows, self._starts, self._members, out)
        return out
