"""Pixels plus planar depth, camera intrinsics and the agent's pose to world points, and back.

Our frame: the floor is the x-y plane, z is up, the agent's yaw turns about z counter-clockwise from
+x. The camera sits ``intrinsics.height_m`` above the agent, looks along the yaw and is pitched by
``intrinsics.tilt_deg`` (negative looks down). Pixel ``(row, col)`` has its centre at
``(col + 0.5, row + 0.5)``; columns grow to the right, rows downwards; depth is planar, along the
optical axis (what the built-in ray caster and Habitat's depth sensor both return).
"""

from __future__ import annotations

import math

import numpy as np

from coneqsa.errors import Problem, ValidationError
from coneqsa.types import Box, CameraIntrinsics, Pose

__all__ = ["backproject", "backproject_box", "backproject_image", "camera_basis", "project"]


def _basis(pose: Pose, intr: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Camera centre and its forward, right and up unit axes in the world frame."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    ct, st = math.cos(math.radians(intr.tilt_deg)), math.sin(math.radians(intr.tilt_deg))
    centre = np.array([pose.x, pose.y, intr.height_m])
    forward = np.array([ct * c, ct * s, st])
    right = np.array([s, -c, 0.0])
    up = np.array([-st * c, -st * s, ct])
    return centre, forward, right, up


def camera_basis(pose: Pose, intr: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The camera's centre and its forward, right and up unit axes in the world frame (for kernels that
    back-project pixel by pixel, as ``backproject`` does)."""
    return _basis(pose, intr)


def backproject(rows: np.ndarray, cols: np.ndarray, depth: np.ndarray, intr: CameraIntrinsics,
                pose: Pose) -> np.ndarray:
    """World points (N x 3) seen at pixel centres ``(rows, cols)`` at planar depths ``depth`` (metres)."""
    r = np.asarray(rows, dtype=float).ravel()
    c = np.asarray(cols, dtype=float).ravel()
    d = np.asarray(depth, dtype=float).ravel()
    if not r.shape == c.shape == d.shape:
        raise ValidationError("backproject needs one depth per pixel", [Problem(
            "backproject", "rows/cols/depth", f"lengths {r.size}, {c.size}, {d.size} differ")])
    xr = (c + 0.5 - intr.cx) / intr.fx
    yu = (intr.cy - (r + 0.5)) / intr.fy
    centre, fwd, right, up = _basis(pose, intr)
    return centre + d[:, None] * (fwd + xr[:, None] * right + yu[:, None] * up)


def backproject_image(depth: np.ndarray, intr: CameraIntrinsics, pose: Pose) -> np.ndarray:
    """The world point of every pixel of an HxW planar depth image, as HxWx3."""
    if depth.shape != (intr.height, intr.width):
        raise ValidationError("depth does not match the intrinsics", [Problem(
            "backproject_image", "depth", f"shape {depth.shape} != {(intr.height, intr.width)}")])
    rows, cols = np.indices(depth.shape)
    return backproject(rows, cols, depth, intr, pose).reshape(*depth.shape, 3)


def backproject_box(depth: np.ndarray, box: Box, intr: CameraIntrinsics, pose: Pose, *,
                    max_depth_m: float | None = None) -> tuple[float, float, float] | None:
    """An object's 3D centre from its image box: the median world point of the box's valid depths.

    Depths at or beyond ``max_depth_m`` (default: the camera's range) or not positive are ignored;
    ``None`` when the box has none.
    """
    far = intr.max_depth_m if max_depth_m is None else max_depth_m
    r0, r1 = max(0, box.row0), min(depth.shape[0], box.row1)
    c0, c1 = max(0, box.col0), min(depth.shape[1], box.col1)
    if r0 >= r1 or c0 >= c1:
        return None
    patch = depth[r0:r1, c0:c1]
    rows, cols = np.nonzero((patch > 0) & (patch < far) & np.isfinite(patch))
    if rows.size == 0:
        return None
    pts = backproject(rows + r0, cols + c0, patch[rows, cols], intr, pose)
    x, y, z = np.median(pts, axis=0)
    return (float(x), float(y), float(z))


def project(points: np.ndarray, intr: CameraIntrinsics, pose: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inverse: (row, col, planar depth) of world points (N x 3); rows and cols are fractional
    pixel coordinates of the centre (``row + 0.5`` convention undone), depth <= 0 is behind the camera."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    centre, fwd, right, up = _basis(pose, intr)
    rel = p - centre
    d = rel @ fwd
    with np.errstate(divide="ignore", invalid="ignore"):
        cols = (rel @ right) / d * intr.fx + intr.cx - 0.5
        rows = intr.cy - (rel @ up) / d * intr.fy - 0.5
    return rows, cols, d
