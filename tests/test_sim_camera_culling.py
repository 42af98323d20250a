"""The ray caster leaves out boxes behind the camera or beyond its range: no pixel may change for it."""

from __future__ import annotations

import math

import numpy as np

from coneqsa.sim.camera import _render
from coneqsa.types import CameraIntrinsics


def _draw(boxes: np.ndarray, yaw: float, max_depth: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    k = CameraIntrinsics(width=64, height=48, hfov_deg=120.0, max_depth_m=max_depth)
    xcam = (np.arange(k.width) + 0.5 - k.width / 2.0) / k.focal_px
    ycam = (k.height / 2.0 - (np.arange(k.height) + 0.5)) / k.focal_px
    depth = np.empty((k.height, k.width), dtype=np.float32)
    inst = np.empty((k.height, k.width), dtype=np.int32)
    ids = np.arange(len(boxes), dtype=np.int32)
    full = (boxes[:, 4] <= 0.0) & (boxes[:, 5] >= 2.5)
    _render(boxes, ids, full, 0.0, 0.0, math.cos(yaw), math.sin(yaw), xcam, ycam, 1.5, 2.5, max_depth,
            depth, inst)
    return depth, inst


def _box(yaw: float, forward: float, right: float, half: float, top: float) -> list[float]:
    """An axis-aligned box centred ``forward`` ahead and ``right`` to the right of a camera at the origin."""
    x = forward * math.cos(yaw) + right * math.sin(yaw)
    y = forward * math.sin(yaw) - right * math.cos(yaw)
    return [x - half, y - half, x + half, y + half, 0.0, top]


def test_boxes_behind_or_out_of_range_change_nothing_and_boxes_at_the_edge_still_show() -> None:
    for yaw in (0.0, 0.3, -0.7, 2.5):
        shown = [_box(yaw, 2.0, 0.0, 0.3, 1.0), _box(yaw, 5.1, 1.0, 0.25, 2.5),  # near face inside range
                 _box(yaw, 3.0, -1.5, 0.3, 2.5)]
        hidden = [_box(yaw, -1.0, 0.0, 0.4, 2.5), _box(yaw, -2.0, 3.0, 0.4, 1.0),  # behind
                  _box(yaw, 6.0, 0.0, 0.4, 2.5), _box(yaw, 5.6, -2.0, 0.2, 1.0)]   # beyond range
        d_all, i_all = _draw(np.array(hidden[:2] + shown + hidden[2:]), yaw)
        d_few, i_few = _draw(np.array(shown), yaw)
        assert np.array_equal(d_all, d_few)
        # Instance ids differ by the two hidden boxes listed first: map them back.
        assert np.array_equal(np.where(i_all >= 0, i_all - 2, i_all), i_few)
        assert set(np.unique(i_few)) == {-1, 0, 1, 2}
