"""A level pinhole camera that ray-casts a scene's boxes into planar depth and instance images.

Each image column is one vertical plane through the camera. The kernel intersects the column's 2D
ray with every box footprint once (slab test), keeping the nearest floor-to-ceiling box as an
occluder; then each pixel's 3D ray is tested only against the boxes entered before that occluder,
within the z-range the ray crosses inside each footprint. Floor (z = 0) and ceiling
(z = ``wall_height``) close the world. Nothing is hit beyond ``max_depth_m``.
"""

from __future__ import annotations

import math
import zlib

import numba
import numpy as np

from coneqsa.sim.geometry import boxes_array, scene_boxes
from coneqsa.sim.spec import SceneSpec
from coneqsa.types import NO_INSTANCE, WALL_INSTANCE, CameraIntrinsics, Pose

__all__ = ["COLOR_RGB", "Raycaster", "category_rgb"]

#: The false-colour value of each catalogue colour name.
COLOR_RGB: dict[str, tuple[int, int, int]] = {
    "red": (200, 40, 40), "blue": (40, 70, 200), "green": (40, 150, 60), "yellow": (230, 210, 50),
    "white": (235, 235, 235), "black": (30, 30, 30), "gray": (128, 128, 128), "brown": (120, 80, 40),
    "orange": (240, 140, 30), "pink": (240, 150, 190), "purple": (130, 60, 160), "beige": (220, 200, 160),
}
_WALL_RGB = (200, 195, 185)
_FLOOR_RGB = (150, 120, 90)
_CEILING_RGB = (245, 245, 240)


def category_rgb(category: str) -> tuple[int, int, int]:
    """A fixed colour per category name, the same in every run (a hash, not Python's salted ``hash``)."""
    h = zlib.crc32(category.encode("utf-8"))
    return (64 + (h & 0xFF) % 192, 64 + ((h >> 8) & 0xFF) % 192, 64 + ((h >> 16) & 0xFF) % 192)


#: Metres: how far beyond a culling bound a box must lie (rounding in the slab test is ~1e-14 m).
_CULL_MARGIN = 1e-6


@numba.njit(cache=True)
def _render(boxes, inst, full, px, py, cos_y, sin_y, xcam, ycam, cam_h, ceil_h, max_depth,
            depth, out_inst):
    n = boxes.shape[0]
    width = xcam.shape[0]
    height = ycam.shape[0]
    tin = np.empty(n)
    tout = np.empty(n)
    cand = np.empty(n, dtype=np.int64)
    # A ray's parameter is the forward coordinate of its points, so a box whose footprint lies wholly
    # behind the camera is never entered, and one wholly beyond ``max_depth`` only offers hits that the
    # clamp below turns into "nothing in range" anyway: both are left out (in order, and with a margin
    # far above rounding), which changes no pixel.
    keep = np.empty(n, dtype=np.int64)
    n_keep = 0
    for k in range(n):
        f_lo = np.inf
        f_hi = -np.inf
        for cx in (boxes[k, 0], boxes[k, 2]):
            for cy in (boxes[k, 1], boxes[k, 3]):
                f = (cx - px) * cos_y + (cy - py) * sin_y
                f_lo = min(f_lo, f)
                f_hi = max(f_hi, f)
        if f_hi < -_CULL_MARGIN or f_lo > max_depth + _CULL_MARGIN:
            continue
        keep[n_keep] = k
        n_keep += 1
    for u in range(width):
        # Horizontal ray with unit forward component, so the ray parameter is the planar depth.
        dx = cos_y + xcam[u] * sin_y
        dy = sin_y - xcam[u] * cos_y
        t_occ = np.inf
        occ = NO_INSTANCE
        m = 0
        for kk in range(n_keep):
            k = keep[kk]
            t0 = 0.0
            t1 = np.inf
            if abs(dx) < 1e-12:
                if px < boxes[k, 0] or px > boxes[k, 2]:
                    continue
            else:
                a = (boxes[k, 0] - px) / dx
                b = (boxes[k, 2] - px) / dx
                if a > b:
                    a, b = b, a
                t0 = max(t0, a)
                t1 = min(t1, b)
            if abs(dy) < 1e-12:
                if py < boxes[k, 1] or py > boxes[k, 3]:
                    continue
            else:
                a = (boxes[k, 1] - py) / dy
                b = (boxes[k, 3] - py) / dy
                if a > b:
                    a, b = b, a
                t0 = max(t0, a)
                t1 = min(t1, b)
            if t0 > t1:
                continue
            if full[k]:
                if t0 < t_occ:
                    t_occ = t0
                    occ = inst[k]
            else:
                cand[m] = k
                tin[m] = t0
                tout[m] = t1
                m += 1
        for v in range(height):
            yc = ycam[v]
            if yc < 0.0:
                best = -cam_h / yc
            elif yc > 0.0:
                best = (ceil_h - cam_h) / yc
            else:
                best = np.inf
            hit = NO_INSTANCE
            if t_occ < best:
                best = t_occ
                hit = occ
            for j in range(m):
                lo = tin[j]
                if lo >= best:
                    continue
                k = cand[j]
                hi = tout[j]
                z0 = boxes[k, 4]
                z1 = boxes[k, 5]
                if yc > 0.0:
                    lo = max(lo, (z0 - cam_h) / yc)
                    hi = min(hi, (z1 - cam_h) / yc)
                elif yc < 0.0:
                    lo = max(lo, (z1 - cam_h) / yc)
                    hi = min(hi, (z0 - cam_h) / yc)
                elif cam_h < z0 or cam_h > z1:
                    continue
                if lo <= hi and lo < best:
                    best = lo
                    hit = inst[k]
            if best > max_depth:
                best = max_depth
                hit = NO_INSTANCE
            depth[v, u] = best
            out_inst[v, u] = hit


class Raycaster:
    """Renders depth and instance images of one scene from any pose.

    ``instance`` holds the index into ``spec.objects`` of the object seen, ``WALL_INSTANCE`` for a
    wall and ``NO_INSTANCE`` for floor, ceiling or nothing within range.
    """

    def __init__(self, spec: SceneSpec, intrinsics: CameraIntrinsics | None = None) -> None:
        self.spec = spec
        self.intrinsics = intrinsics or CameraIntrinsics()
        k = self.intrinsics
        self._boxes, self._inst = boxes_array(scene_boxes(spec))
        self._full = (self._boxes[:, 4] <= 0.0) & (self._boxes[:, 5] >= spec.wall_height)
        f = k.focal_px
        self._xcam = (np.arange(k.width) + 0.5 - k.width / 2.0) / f
        self._ycam = (k.height / 2.0 - (np.arange(k.height) + 0.5)) / f
        palette = [COLOR_RGB.get(o.color or "", category_rgb(o.category)) for o in spec.objects]
        # Index 0 is the wall, 1 floor, 2 ceiling, 3.. objects.
        self._palette = np.array([_WALL_RGB, _FLOOR_RGB, _CEILING_RGB, *palette], dtype=np.float32)

    @property
    def vfov_deg(self) -> float:
        k = self.intrinsics
        return math.degrees(2.0 * math.atan((k.height / 2.0) / k.focal_px))

    def render(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """(depth float32 HxW in metres along the optical axis, instance int32 HxW), row 0 at the top."""
        k = self.intrinsics
        depth = np.empty((k.height, k.width), dtype=np.float32)
        inst = np.empty((k.height, k.width), dtype=np.int32)
        _render(self._boxes, self._inst, self._full, float(pose.x), float(pose.y),
                math.cos(pose.yaw), math.sin(pose.yaw), self._xcam, self._ycam, float(k.height_m),
                float(self.spec.wall_height), float(k.max_depth_m), depth, inst)
        return depth, inst

    def false_color(self, depth: np.ndarray, instance: np.ndarray) -> np.ndarray:
        """A cheap uint8 HxWx3 picture: object (else category) colour, walls, floor, ceiling; depth-shaded."""
        k = self.intrinsics
        idx = instance.astype(np.int64) + 3
        idx[instance == WALL_INSTANCE] = 0
        below = (self._ycam < 0.0)[:, None]
        none = instance == NO_INSTANCE
        idx[none & below] = 1
        idx[none & ~below] = 2
        shade = 1.0 - 0.6 * np.clip(depth / k.max_depth_m, 0.0, 1.0)
        rgb = self._palette[idx] * shade[..., None]
        return rgb.astype(np.uint8)
