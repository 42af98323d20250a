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
