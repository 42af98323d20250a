"""Which object each pixel of a Habitat depth image shows, for scenes exported from a built-in spec.

Our exported meshes carry no semantic annotation habitat-sim 0.2.2 can render, so the environment labels a
pixel from what Habitat measured: the pixel's depth is back-projected to the surface point it hit, and the
point belongs to the smallest solid (object or wall box) it lies on, within ``tolerance_m``. Floor,
ceiling and pixels with nothing in range are ``NO_INSTANCE``, as in the built-in ray caster. This is the
simulator's side reading its own scene (the agent never sees instance images).
"""

from __future__ import annotations

import numba
import numpy as np

from coneqsa.perception.backproject import backproject_image
from coneqsa.sim.geometry import boxes_array, scene_boxes
from coneqsa.sim.spec import SceneSpec
from coneqsa.types import NO_INSTANCE, CameraIntrinsics, Pose

__all__ = ["DEFAULT_TOLERANCE_M", "SceneSolids"]

#: How far (m) a depth point may lie from a box's surface and still be on it: Habitat's float depth is
#: good to millimetres on boxes; the margin covers that and the meshes' float32 vertices.
DEFAULT_TOLERANCE_M = 0.02


@numba.njit(cache=True)
def _label(points, valid, boxes, inst, volume, tol, out):
    n = boxes.shape[0]
    for p in range(points.shape[0]):
        out[p] = NO_INSTANCE
        if not valid[p]:
            continue
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        best = np.inf
        for k in range(n):
            b = boxes[k]
            if (b[0] - tol <= x <= b[2] + tol and b[1] - tol <= y <= b[3] + tol
                    and b[4] - tol <= z <= b[5] + tol and volume[k] < best):
                best = volume[k]
                out[p] = inst[k]


class SceneSolids:
    """The solids of one scene spec (walls and objects, ``sim.geometry``), ready to label depth images."""

    def __init__(self, spec: SceneSpec, tolerance_m: float = DEFAULT_TOLERANCE_M) -> None:
        self.spec = spec
        self.tolerance_m = float(tolerance_m)
        self._boxes, self._inst = boxes_array(scene_boxes(spec))
        b = self._boxes
        self._volume = np.ascontiguousarray((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]) * (b[:, 5] - b[:, 4]))

    def instance_image(self, depth: np.ndarray, intrinsics: CameraIntrinsics, pose: Pose) -> np.ndarray:
        """An int32 HxW instance image (indices into ``spec.objects``, ``WALL_INSTANCE``, ``NO_INSTANCE``)."""
        d = np.asarray(depth, dtype=np.float64)
        points = backproject_image(d, intrinsics, pose).reshape(-1, 3)
        valid = (d < intrinsics.max_depth_m).ravel()
        out = np.empty(points.shape[0], dtype=np.int32)
        _label(np.ascontiguousarray(points), valid, self._boxes, self._inst, self._volume, self.tolerance_m, out)
        return out.reshape(d.shape)
