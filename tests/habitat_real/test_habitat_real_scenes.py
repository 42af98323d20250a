"""A built-in house exported for habitat-sim, in a real habitat-sim (issue 20): the frame, the units, the
navmesh habitat-sim computes, the depth it renders against the built-in ray caster's, the objects the
depth labels, walking the navmesh, and the Environment conformance check."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from coneqsa.envs.checker import check_environment
from coneqsa.envs.habitat import HabitatEnv, HabitatSettings
from coneqsa.errors import SceneFrameError
from coneqsa.sim.examples import kitchen_house
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.navgrid import NavGrid
from coneqsa.types import NO_INSTANCE, WALL_INSTANCE, CameraIntrinsics, Pose

START = Pose(1.5, 1.0, 0.0)
#: Views of the kitchen house: down the hallway, into the kitchen through its door, the living room's sofa
#: wall, the kitchen's stove corner, the bedroom's bed.
VIEWS = [START, Pose(1.5, 1.0, math.pi / 2), Pose(6.0, 3.0, math.pi / 2), Pose(2.5, 3.5, 2.6),
         Pose(3.0, -1.0, -2.2)]


def _builtin_camera_settings(tmp: Path, **kw) -> HabitatSettings:
    k = CameraIntrinsics()
    return HabitatSettings(width=k.width, height=k.height, hfov_deg=k.hfov_deg, camera_height_m=k.height_m,
                           tilt_deg=0.0, export_dir=tmp, **kw)


@pytest.fixture(scope="module")
def habitat(tmp_path_factory: pytest.TempPathFactory):
    env = HabitatEnv(_builtin_camera_settings(tmp_path_factory.mktemp("scenes")))
    yield env
    env.close()


def test_the_exported_house_stands_where_the_spec_says(habitat: HabitatEnv) -> None:
    spec = kitchen_house()
    obs = habitat.reset(spec, START, seed=0)
    assert (obs.pose.x, obs.pose.y) == pytest.approx((START.x, START.y))
    # habitat-sim's own navmesh, from the navigation solids: the floor of the rooms less the agent's radius
    # around walls and furniture; nothing on top of a table or the roof (the navmesh has one floor).
    floor_area = sum(r.area for r in spec.rooms)
    grid_area = NavGrid.from_scene(spec, robot_radius=habitat.settings.agent_radius_m).navigable_area_m2
    assert 0.6 * floor_area < habitat.navigable_area_m2 < floor_area
    assert habitat.navigable_area_m2 == pytest.approx(grid_area, rel=0.1)
    heights = np.array([v[1] for v in habitat._sim.pathfinder.build_navmesh_vertices()])
    assert heights.max() - heights.min() < 0.3  # one level: Habitat's y is up, every vertex near the floor


@pytest.mark.parametrize("view", VIEWS, ids=["hall", "kitchen-door", "living", "stove", "bedroom"])
def test_habitat_depth_and_labels_match_the_builtin_ray_caster(habitat: HabitatEnv, view: Pose) -> None:
    spec = kitchen_house()
    builtin = HouseholdEnv()
    habitat.reset(spec, view, seed=0)
    ours = habitat._observe()
    ref = builtin.reset(spec, view)
    # Measured: every pixel within 1 cm (median difference under 0.1 mm), labels the same on 99.2 to 99.9 %.
    close = np.abs(ours.depth - ref.depth) < 0.01
    assert close.mean() > 0.995, f"depth differs by more than 1 cm on {1 - close.mean():.2%} of the pixels"
    same = ours.instance == ref.instance
    assert same.mean() > 0.98, f"labels differ on {1 - same.mean():.2%} of the pixels"
    seen = set(np.unique(ref.instance).tolist()) - {NO_INSTANCE, WALL_INSTANCE}
    assert seen <= set(np.unique(ours.instance).tolist())  # every object the built-in camera sees, Habitat shows
    assert ours.rgb is not None and ours.rgb.std() > 5  # a real picture, not a blank buffer


def test_walking_the_navmesh_reaches_the_kitchen_through_its_door(habitat: HabitatEnv) -> None:
    spec = kitchen_house()
    habitat.reset(spec, START, seed=0)
    grid = NavGrid.from_scene(spec, robot_radius=0.1)
    target = Pose(2.5, 4.0, 1.0)
    poses = [habitat.step(target).pose for _ in range(4)]
    end = poses[-1]
    assert math.hypot(end.x - target.x, end.y - target.y) < 0.1 and end.yaw == pytest.approx(1.0)
    assert all(grid.is_free(p.x, p.y) for p in poses)  # never through a wall or a piece of furniture
    assert sum(1 for p in poses[:-1] if math.hypot(p.x - target.x, p.y - target.y) > 0.1) >= 1  # 3 m a step


def test_the_environment_conformance_check_passes_on_an_exported_house(habitat: HabitatEnv) -> None:
    targets = [Pose(2.5, 4.0, 1.0), Pose(8.0, 4.0, 0.0), Pose(20.0, 20.0, 0.0), Pose(7.5, -2.0, 2.0)]
    check_environment(habitat, kitchen_house(), START, targets, seed=0)


def test_a_y_up_glb_is_refused_before_any_simulator_starts(tmp_path: Path) -> None:
    from test_envs_habitat import write_room_glb

    glb = tmp_path / "room.glb"
    write_room_glb(glb, z_up=False)
    env = HabitatEnv(HabitatSettings(width=64, height=48))
    with pytest.raises(SceneFrameError, match="looks y-up"):
        env.reset(str(glb), Pose(3.0, 3.0, 0.0), seed=0)
    assert env._sim is None
