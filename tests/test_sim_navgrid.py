"""Walls from a scene spec, and the navigation grid: clearance, doors, paths, distance fields, regions."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from coneqsa.errors import NavigationError, ValidationError
from coneqsa.sim.geometry import object_boxes, scene_boxes, wall_boxes
from coneqsa.sim.navgrid import NavGrid, path_length
from coneqsa.sim.spec import DoorSpec, ObjectSpec, RoomSpec, SceneSpec, scene_problems
from coneqsa.types import WALL_INSTANCE

DOOR_Y, DOOR_W = 3.3, 0.9


def _scene(objects: tuple[ObjectSpec, ...] = (), closet: bool = False) -> SceneSpec:
    """Rooms A [0,4]x[0,4] and B [4,8]x[0,4] joined by a door at (4, 3.3); optionally a doorless closet C."""
    rooms = [RoomSpec(id="a", type="bedroom", name="bedroom", rect=(0, 0, 4, 4)),
             RoomSpec(id="b", type="office", name="office", rect=(4, 0, 8, 4))]
    if closet:
        rooms.append(RoomSpec(id="c", type="laundry room", name="closet", rect=(8, 0, 10, 2)))
    spec = SceneSpec(id="nav", rooms=tuple(rooms),
                     doors=(DoorSpec(id="d", rooms=("a", "b"), center=(4, DOOR_Y), width=DOOR_W),),
                     objects=objects)
    assert scene_problems(spec) == []
    return spec


def _obj(oid: str, category: str, room: str, pos, size, height, elevation=0.0) -> ObjectSpec:
    return ObjectSpec(id=oid, category=category, room=room, position=pos, size=size, height=height,
                      elevation=elevation)


def _box_distance(x: float, y: float, fp) -> float:
    x0, y0, x1, y1 = fp
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def _cell_centres(grid: NavGrid, mask: np.ndarray) -> list[tuple[float, float]]:
    return [grid.cell_to_world(int(r), int(c)) for r, c in zip(*np.nonzero(mask), strict=True)]


# ----------------------------------------------------------------------------------------- geometry
def test_shared_wall_appears_once_with_the_door_cut_out():
    spec = _scene()
    shared = [w for w in wall_boxes(spec) if abs((w.x0 + w.x1) / 2 - 4.0) < 1e-9 and w.x1 - w.x0 < 0.2]
    assert len(shared) == 2
    spans = sorted((w.y0, w.y1) for w in shared)
    assert spans[0][1] == pytest.approx(DOOR_Y - DOOR_W / 2)
    assert spans[1][0] == pytest.approx(DOOR_Y + DOOR_W / 2)
    for w in wall_boxes(spec):
        assert w.z0 == 0.0 and w.z1 == spec.wall_height and w.instance == WALL_INSTANCE
        assert min(w.x1 - w.x0, w.y1 - w.y0) == pytest.approx(spec.wall_thickness)


def test_scene_boxes_are_walls_then_objects_in_spec_order():
    spec = _scene((_obj("t", "dining table", "a", (2, 2), (1.0, 0.6), 0.75),
                   _obj("c", "cup", "a", (2, 2), (0.1, 0.1), 0.12, elevation=0.75)))
    boxes = scene_boxes(spec)
    objs = object_boxes(spec)
    assert boxes[-2:] == objs
    assert [b.instance for b in objs] == [0, 1]
    assert objs[1].z0 == pytest.approx(0.75) and objs[1].z1 == pytest.approx(0.87)


# ----------------------------------------------------------------------------------------- clearance
def test_free_cells_keep_the_robot_radius_from_walls_and_blocking_objects():
    table = _obj("t", "dining table", "a", (2, 2), (1.0, 0.6), 0.75)
    spec = _scene((table,))
    grid = NavGrid.from_scene(spec, robot_radius=0.2)
    walls = wall_boxes(spec)
    for x, y in _cell_centres(grid, grid.free):
        assert spec.room_at(x, y) is not None
        assert min(_box_distance(x, y, w.footprint) for w in walls) >= 0.2 - 1e-9
        assert _box_distance(x, y, table.footprint) >= 0.2 - 1e-9
    # Blocked cells inside rooms are blocked for a reason.
    inside = np.zeros_like(grid.free)
    for r in range(grid.shape[0]):
        for c in range(grid.shape[1]):
            inside[r, c] = spec.room_at(*grid.cell_to_world(r, c)) is not None
    for x, y in _cell_centres(grid, inside & ~grid.free):
        near_wall = min(_box_distance(x, y, w.footprint) for w in walls) < 0.2
        assert near_wall or _box_distance(x, y, table.footprint) < 0.2


def test_rugs_wall_objects_ceiling_objects_and_things_on_tables_do_not_block():
    objects = (_obj("rug", "rug", "a", (2, 2), (2.0, 1.4), 0.02),
               _obj("win", "window", "b", (6, 3.9), (1.2, 0.1), 1.2, elevation=0.9),
               _obj("smoke", "smoke detector", "b", (6, 2), (0.15, 0.15), 0.06, elevation=2.4),
               _obj("cup", "cup", "b", (5, 1), (0.1, 0.1), 0.12, elevation=0.75))
    spec = _scene(objects)
    assert np.array_equal(NavGrid.from_scene(spec).free, NavGrid.from_scene(_scene()).free)
    grid = NavGrid.from_scene(spec)
    assert grid.is_free(2.0, 2.0) and grid.is_free(6.0, 2.0) and grid.is_free(5.0, 1.0)


def test_a_table_blocks_its_footprint_and_a_ring_around_it():
    spec = _scene((_obj("t", "dining table", "a", (2, 2), (1.0, 0.6), 0.75),))
    grid = NavGrid.from_scene(spec)
    assert not grid.is_free(2.0, 2.0)
    assert not grid.is_free(2.0 + 0.5 + 0.15, 2.0)
    assert grid.is_free(2.0 + 0.5 + 0.3, 2.0)


def test_bad_settings_are_rejected_naming_the_field():
    with pytest.raises(ValidationError, match="resolution"):
        NavGrid.from_scene(_scene(), resolution=0.0)


# ----------------------------------------------------------------------------------------- paths
def test_path_goes_through_the_door_on_free_adjacent_cells():
    grid = NavGrid.from_scene(_scene())
    start, goal = (1.0, 1.0), (7.0, 1.0)
    path = grid.shortest_path(start, goal)
    assert tuple(path[0]) == start and tuple(path[-1]) == goal
    cells = np.array([grid.world_to_cell(x, y) for x, y in path])
    assert all(grid.is_free(x, y) for x, y in path)
    assert np.abs(np.diff(cells, axis=0)).max() <= 1
    crossing = [y for (x0, y), (x1, _) in itertools.pairwise(path) if x0 < 4.0 <= x1]
    assert crossing and all(DOOR_Y - DOOR_W / 2 < y < DOOR_Y + DOOR_W / 2 for y in crossing)
    # The path crosses x = 4 at least 0.2 m inside the opening, far above the straight line.
    assert path_length(path) >= 2 * math.dist(start, (4.0, DOOR_Y - DOOR_W / 2 + 0.2)) - 1e-9


def test_random_paths_stay_on_free_adjacent_cells_and_match_the_distance_field():
    spec = _scene((_obj("t", "dining table", "a", (2, 2), (1.0, 0.6), 0.75),
                   _obj("s", "bookshelf", "b", (6, 2), (1.0, 0.4), 1.9)))
    grid = NavGrid.from_scene(spec)
    rng = np.random.default_rng(7)
    free_cells = np.argwhere(grid.free)
    for _ in range(40):
        (r0, c0), (r1, c1) = free_cells[rng.choice(len(free_cells), size=2, replace=False)]
        start, goal = grid.cell_to_world(r0, c0), grid.cell_to_world(r1, c1)
        path = grid.shortest_path(start, goal)
        cells = np.array([grid.world_to_cell(x, y) for x, y in path])
        assert grid.free[cells[:, 0], cells[:, 1]].all()
        steps = np.abs(np.diff(cells, axis=0))
        assert steps.max() <= 1
        # No corner cutting: a diagonal move has both side cells free.
        for (ra, ca), (rb, cb) in itertools.pairwise(cells):
            if ra != rb and ca != cb:
                assert grid.free[ra, cb] and grid.free[rb, ca]
        assert path_length(path) >= math.dist(start, goal) - 1e-9
        assert path_length(path) == pytest.approx(grid.distance_field(goal)[r0, c0], abs=1e-9)


def test_start_off_free_space_or_unreachable_goal_raises():
    grid = NavGrid.from_scene(_scene(closet=True))
    with pytest.raises(NavigationError, match="start"):
        grid.shortest_path((4.0, 1.0), (1.0, 1.0))  # inside the wall
    with pytest.raises(NavigationError, match="unreachable"):
        grid.shortest_path((1.0, 1.0), (9.0, 1.0))  # the closet has no door


def test_no_corner_cutting_between_diagonal_cells():
    free = np.array([[True, False], [False, True]])
    grid = NavGrid(free, origin=(0.0, 0.0), resolution=0.1)
    assert grid.num_components == 2
    with pytest.raises(NavigationError):
        grid.shortest_path((0.05, 0.05), (0.15, 0.15))


# ----------------------------------------------------------------------------------------- regions
def test_components_and_navigable_area():
    grid = NavGrid.from_scene(_scene(closet=True))
    assert grid.num_components == 2
    assert grid.component_of(1, 1) == 0 and grid.component_of(7, 1) == 0 and grid.component_of(9, 1) == 1
    assert grid.connected((1, 1), (7, 1)) and not grid.connected((1, 1), (9, 1))
    assert grid.navigable_area_m2 == pytest.approx(grid.component_sizes[0] * 0.01)
    assert grid.free_area_m2 > grid.navigable_area_m2
    # Each 4 m x 4 m room keeps cells whose centre is >= 0.25 m from its edges: about 3.5-3.6 m a side.
    assert 2 * 3.5 * 3.5 < grid.navigable_area_m2 < 2 * 3.7 * 3.7


def test_distance_field_is_zero_at_goal_and_inf_where_unreachable():
    grid = NavGrid.from_scene(_scene(closet=True))
    field = grid.distance_field((1.0, 1.0))
    assert field[grid.world_to_cell(1.0, 1.0)] == 0.0
    assert np.isinf(field[grid.world_to_cell(9.0, 1.0)])
    assert np.isinf(field[~grid.free]).all()
    assert np.isfinite(field[grid.labels == 0]).all()


def test_nearest_free_snaps_and_respects_reachability():
    grid = NavGrid.from_scene(_scene(closet=True))
    assert grid.nearest_free(1.0, 1.0) == (1.0, 1.0)
    x, y = grid.nearest_free(4.0, 1.0)  # in the wall
    assert grid.is_free(x, y) and math.dist((x, y), (4.0, 1.0)) < 0.35
    x, y = grid.nearest_free(9.0, 1.0, reachable_from=(1.0, 1.0))
    assert grid.connected((x, y), (1.0, 1.0))
    x, y = grid.nearest_free(-3.0, 2.0)  # outside the house
    assert grid.is_free(x, y)
