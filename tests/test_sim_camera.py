"""The ray caster: occlusion by walls and furniture, planar depth, apparent size, image conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coneqsa.sim.camera import Raycaster
from coneqsa.sim.spec import DoorSpec, ObjectSpec, RoomSpec, SceneSpec, scene_problems
from coneqsa.types import NO_INSTANCE, WALL_INSTANCE, CameraIntrinsics, Pose

DOOR_Y, DOOR_W = 3.3, 0.9
K = CameraIntrinsics()


def _scene(*objects: ObjectSpec) -> SceneSpec:
    """Rooms A [0,4]x[0,4] and B [4,8]x[0,4], a 0.9 m door at (4, 3.3)."""
    spec = SceneSpec(
        id="cam",
        rooms=(RoomSpec(id="a", type="bedroom", name="bedroom", rect=(0, 0, 4, 4)),
               RoomSpec(id="b", type="office", name="office", rect=(4, 0, 8, 4))),
        doors=(DoorSpec(id="d", rooms=("a", "b"), center=(4, DOOR_Y), width=DOOR_W),),
        objects=objects)
    assert scene_problems(spec) == []
    return spec


def _obj(oid, category, room, pos, size, height, elevation=0.0) -> ObjectSpec:
    return ObjectSpec(id=oid, category=category, room=room, position=pos, size=size, height=height,
                      elevation=elevation)


def _facing(src: tuple[float, float], dst: tuple[float, float]) -> float:
    return math.atan2(dst[1] - src[1], dst[0] - src[0])


PLANT = _obj("plant", "plant", "b", (6.0, 0.8), (0.45, 0.45), 1.0)


def test_object_behind_a_wall_is_hidden_and_seen_through_the_door():
    cam = Raycaster(_scene(PLANT), K)
    # From room A looking straight at it: the shared wall is in between.
    _, inst = cam.render(Pose(1.0, 0.8, 0.0))
    assert not (inst == 0).any()
    assert (inst == WALL_INSTANCE).any()
    # From the doorway, facing it.
    door = (4.0, DOOR_Y)
    _, inst = cam.render(Pose(*door, _facing(door, PLANT.position)))
    assert (inst == 0).sum() > 20
    # From room A, looking through the opening at an object lined up with it.
    lined = _obj("lined", "plant", "b", (6.5, DOOR_Y), (0.45, 0.45), 1.0)
    cam = Raycaster(_scene(PLANT, lined), K)
    _, inst = cam.render(Pose(1.5, DOOR_Y, 0.0))
    assert (inst == 1).sum() > 20 and not (inst == 0).any()


def test_depth_of_a_wall_ahead_is_planar():
    cam = Raycaster(_scene(), K)
    x, y = 1.0, 1.5
    face = 4.0 - 0.05  # the shared wall's face towards room A
    for yaw in (0.0, math.radians(25.0), math.radians(-35.0)):
        depth, inst = cam.render(Pose(x, y, yaw))
        f = K.focal_px
        checked = 0
        for u in range(K.width):
            xc = (u + 0.5 - K.width / 2) / f
            dx, dy = math.cos(yaw) + xc * math.sin(yaw), math.sin(yaw) - xc * math.cos(yaw)
            if dx <= 0:
                continue
            t = (face - x) / dx
            hit_y = y + t * dy
            if not 0.2 < hit_y < DOOR_Y - DOOR_W / 2 - 0.05:
                continue
            row = K.height // 2
            assert inst[row, u] == WALL_INSTANCE
            assert depth[row, u] == pytest.approx(t, abs=1e-4)
            checked += 1
        assert checked > 10
    # Facing the wall squarely, every pixel that sees it has the same planar depth.
    depth, inst = cam.render(Pose(x, y, 0.0))
    right_half = np.zeros_like(inst, dtype=bool)
    right_half[:, K.width // 2: K.width // 2 + 20] = True
    wall = (inst == WALL_INSTANCE) & right_half
    assert wall.sum() > 500
    assert np.allclose(depth[wall], face - x, atol=1e-4)


def test_floor_and_ceiling_depth_follow_the_camera_height():
    cam = Raycaster(_scene(), K)
    depth, inst = cam.render(Pose(2.0, 2.0, 0.0))
    f = K.focal_px
    bottom = K.height - 1
    yc = (K.height / 2 - (bottom + 0.5)) / f
    assert inst[bottom, K.width // 2] == NO_INSTANCE
    assert depth[bottom, K.width // 2] == pytest.approx(K.height_m / -yc, rel=1e-5)
    yc_top = (K.height / 2 - 0.5) / f
    assert inst[0, K.width // 2] == NO_INSTANCE
    assert depth[0, K.width // 2] == pytest.approx((2.6 - K.height_m) / yc_top, rel=1e-5)


def test_nothing_beyond_max_depth():
    short = CameraIntrinsics(max_depth_m=1.0)
    depth, inst = Raycaster(_scene(), short).render(Pose(1.0, 1.5, 0.0))
    row = short.height // 2
    assert depth[row, short.width // 2] == pytest.approx(1.0)
    assert inst[row, short.width // 2] == NO_INSTANCE
    assert depth.max() <= 1.0


def test_cup_on_table_is_seen_above_it_and_shrinks_with_distance():
    table = _obj("table", "dining table", "a", (3.0, 2.0), (1.0, 0.6), 0.75)
    cup = _obj("cup", "cup", "a", (3.0, 2.0), (0.1, 0.1), 0.12, elevation=0.75)
    cam = Raycaster(_scene(table, cup), K)
    _, near = cam.render(Pose(1.9, 2.0, 0.0))
    _, far = cam.render(Pose(0.4, 2.0, 0.0))
    n_near, n_far = int((near == 1).sum()), int((far == 1).sum())
    assert n_far > 0
    assert n_near > 2 * n_far
    # Back-projected, the cup's pixels lie between the table top and the cup's top ...
    depth, _ = cam.render(Pose(1.9, 2.0, 0.0))
    rows, cols = np.nonzero(near == 1)
    yc = (K.height / 2 - (rows + 0.5)) / K.focal_px
    z = K.height_m + yc * depth[rows, cols]
    assert z.min() >= 0.75 - 1e-4 and z.max() <= 0.87 + 1e-4
    # ... and right below the cup in the image is the table it stands on.
    for u in np.unique(cols):
        assert near[np.flatnonzero(near[:, u] == 1).max() + 1, u] == 0


def test_tall_furniture_occludes_what_is_behind_it():
    behind = _obj("behind", "plant", "a", (3.3, 2.0), (0.45, 0.45), 1.0)
    wardrobe = _obj("wardrobe", "wardrobe", "a", (2.4, 2.0), (0.6, 1.2), 2.0)
    _, inst = Raycaster(_scene(behind), K).render(Pose(0.8, 2.0, 0.0))
    assert (inst == 0).sum() > 50
    _, inst = Raycaster(_scene(behind, wardrobe), K).render(Pose(0.8, 2.0, 0.0))
    assert not (inst == 0).any() and (inst == 1).sum() > 50


def test_objects_to_the_left_appear_in_left_columns():
    plant = _obj("plant", "plant", "a", (3.0, 3.0), (0.45, 0.45), 1.0)
    _, inst = Raycaster(_scene(plant), K).render(Pose(1.0, 1.0, 0.0))  # plant is ahead and to the left
    cols = np.flatnonzero((inst == 0).any(axis=0))
    assert cols.size and cols.max() < K.width // 2


def test_false_color_is_an_rgb_image():
    plant = _obj("plant", "plant", "a", (3.0, 1.5), (0.45, 0.45), 1.0)
    cam = Raycaster(_scene(plant), K)
    depth, inst = cam.render(Pose(1.0, 1.5, 0.0))
    rgb = cam.false_color(depth, inst)
    assert rgb.shape == (K.height, K.width, 3) and rgb.dtype == np.uint8
    assert not np.array_equal(rgb[inst == 0][0], rgb[inst == WALL_INSTANCE][0])
