"""NavGrid keeps its own read-only free grid, so a distance field computed once per goal cell stays right."""

from __future__ import annotations

import numpy as np
import pytest

from coneqsa.sim.navgrid import NavGrid


def _grid() -> tuple[np.ndarray, NavGrid]:
    free = np.ones((20, 30), dtype=bool)
    free[5:15, 10] = False  # a wall with a way round it
    return free, NavGrid(free, (0.0, 0.0), 0.1)


def test_the_grid_is_a_read_only_copy_of_the_array_it_was_given() -> None:
    free, grid = _grid()
    free[:, :] = False
    assert grid.free.all() == False  # noqa: E712 - the wall is still there
    assert grid.free[0].all()
    with pytest.raises(ValueError):
        grid.free[0, 0] = False


def test_distance_fields_are_shared_per_goal_cell_and_read_only() -> None:
    _, grid = _grid()
    a = grid.distance_field((0.55, 1.05))
    b = grid.distance_field((0.51, 1.01))  # the same cell
    c = grid.distance_field((2.55, 1.05))
    assert a is b and a is not c
    assert a[grid.world_to_cell(0.55, 1.05)] == 0.0 and c[grid.world_to_cell(2.55, 1.05)] == 0.0
    # Round the wall: the cell just behind it is far more than its straight-line 0.2 m away.
    assert a[10, 11] - a[10, 9] > 0.5
    with pytest.raises(ValueError):
        a[0, 0] = 1.0


def _clear_plainly(free: np.ndarray, xs: np.ndarray, ys: np.ndarray, rect: np.ndarray, clearance: float) -> None:
    """The clearance rule with whole-array numpy: blocked where the centre is nearer the footprint."""
    dx = np.maximum(np.maximum(rect[0] - xs, xs - rect[2]), 0.0)
    dy = np.maximum(np.maximum(rect[1] - ys, ys - rect[3]), 0.0)
    free &= ~(dy[:, None] ** 2 + dx[None, :] ** 2 < clearance**2 - 1e-9)


def test_clearing_round_boxes_matches_the_rule_cell_for_cell() -> None:
    from coneqsa.sim.navgrid import _clear_boxes

    rng = np.random.default_rng(2)
    xs = -1.0 + (np.arange(70) + 0.5) * 0.1
    ys = -2.0 + (np.arange(50) + 0.5) * 0.1
    lo = rng.uniform(-1.5, 6.0, size=(40, 2))
    rects = np.hstack((lo, lo + rng.uniform(0.0, 1.5, size=(40, 2))))
    rects[:5, 2:] = rects[:5, :2] + 0.05  # tiny boxes, and some on the centre lines of cells
    rects[5:10] = np.round(rects[5:10], 1) + 0.05
    for clearance in (0.0, 0.2, 0.25):
        want = np.ones((50, 70), dtype=bool)
        for rect in rects:
            _clear_plainly(want, xs, ys, rect, clearance)
        got = np.ones((50, 70), dtype=bool)
        _clear_boxes(got, xs, ys, rects, clearance, clearance**2 - 1e-9)
        assert np.array_equal(got, want)
        assert 0 < got.sum() < got.size or clearance == 0.0  # (a zero clearance blocks nothing)
