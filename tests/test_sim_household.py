"""The household simulator as an Environment: reset, bounded steps on free space, determinism, caching."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coneqsa.envs.base import Environment
from coneqsa.errors import NavigationError, ValidationError
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.navgrid import path_length
from coneqsa.sim.spec import DoorSpec, ObjectSpec, RoomSpec, SceneSpec, scene_problems, write_scene
from coneqsa.types import CameraIntrinsics, Pose

DOOR_Y = 3.3
START = Pose(1.0, 0.8, 0.0)


def _scene(closet: bool = False) -> SceneSpec:
    """Rooms A [0,4]x[0,4] and B [4,8]x[0,4] joined by a door at (4, 3.3), furniture, a plant in B."""
    rooms = [RoomSpec(id="a", type="bedroom", name="bedroom", rect=(0, 0, 4, 4)),
             RoomSpec(id="b", type="office", name="office", rect=(4, 0, 8, 4))]
    if closet:
        rooms.append(RoomSpec(id="c", type="laundry room", name="closet", rect=(8, 0, 10, 2)))
    objects = (
        ObjectSpec(id="plant", category="plant", room="b", position=(6.0, 0.8), size=(0.45, 0.45),
                   height=1.0),
        ObjectSpec(id="bed", category="bed", room="a", position=(2.0, 2.6), size=(1.6, 2.0), height=0.6),
        ObjectSpec(id="desk", category="desk", room="b", position=(6.5, 3.5), size=(1.3, 0.65), height=0.75),
        ObjectSpec(id="cup", category="cup", room="b", position=(6.5, 3.5), size=(0.1, 0.1), height=0.12,
                   elevation=0.75, on="desk"),
    )
    spec = SceneSpec(id="house" + ("-c" if closet else ""), rooms=tuple(rooms),
                     doors=(DoorSpec(id="d", rooms=("a", "b"), center=(4, DOOR_Y)),), objects=objects)
    assert scene_problems(spec) == []
    return spec


def _random_targets(seed: int, n: int, bounds=(-0.5, -0.5, 10.5, 4.5)) -> list[Pose]:
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = bounds
    xs, ys = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)
    yaws = rng.uniform(-math.pi, math.pi, n)
    return [Pose(float(x), float(y), float(w)) for x, y, w in zip(xs, ys, yaws, strict=True)]


def test_is_an_environment_and_reset_gives_step_zero():
    env = HouseholdEnv()
    obs = env.reset(_scene(), START, seed=3)
    # After reset: on Python 3.11 the protocol check reads ``pose``, which raises before any reset.
    assert isinstance(env, Environment)
    assert obs.step == 0 and obs.pose == START and env.pose == START
    assert obs.depth.shape == (120, 160) and obs.depth.dtype == np.float32
    assert obs.instance.shape == (120, 160) and obs.instance.dtype == np.int32
    assert obs.rgb is None
    assert env.objects == _scene().objects and env.path_history == [START]


def test_reset_on_a_blocked_pose_raises_naming_the_pose():
    env = HouseholdEnv()
    with pytest.raises(NavigationError, match=r"x=4\.000, y=1\.000"):
        env.reset(_scene(), Pose(4.0, 1.0))  # inside the shared wall
    with pytest.raises(NavigationError, match="init_pose"):
        env.reset(_scene(), Pose(2.0, 2.6))  # on the bed


def test_step_before_reset_raises():
    with pytest.raises(NavigationError, match="reset"):
        HouseholdEnv().step(Pose(1.0, 1.0))


def test_bad_settings_are_rejected_naming_the_field():
    with pytest.raises(ValidationError, match="max_step_m"):
        HouseholdEnv(max_step_m=0.0)


def test_random_steps_stay_on_free_space_and_within_max_step():
    env = HouseholdEnv(max_step_m=1.5)
    env.reset(_scene(closet=True), START)
    grid = env.navgrid
    prev = env.pose
    for i, target in enumerate(_random_targets(11, 150)):
        obs = env.step(target)
        pose = env.pose
        assert obs.step == i + 1 and obs.pose == pose
        assert grid.is_free(pose.x, pose.y)
        assert grid.connected((pose.x, pose.y), (START.x, START.y))
        path = env.last_path
        assert tuple(path[0]) == (prev.x, prev.y) and tuple(path[-1]) == (pose.x, pose.y)
        assert all(grid.is_free(x, y) for x, y in path)
        cells = np.array([grid.world_to_cell(x, y) for x, y in path])
        assert np.abs(np.diff(cells, axis=0)).max(initial=0) <= 1
        assert path_length(path) <= env.max_step_m + 1e-9
        assert pose.distance_to(prev) <= env.max_step_m + 1e-9
        prev = pose
    assert len(env.path_history) == 151


def test_a_near_target_is_reached_with_its_yaw_and_a_far_one_is_approached_by_max_step():
    env = HouseholdEnv(max_step_m=3.0)
    env.reset(_scene(), START)
    env.step(Pose(2.0, 1.0, 1.234))
    assert (env.pose.x, env.pose.y, env.pose.yaw) == (2.0, 1.0, 1.234)
    # Turning in place.
    env.step(Pose(2.0, 1.0, -0.5))
    assert (env.pose.x, env.pose.y, env.pose.yaw) == (2.0, 1.0, -0.5)
    # Into room B: the path is much longer than 3 m, so the step stops short, within one cell's diagonal.
    env.step(Pose(7.0, 1.0, 0.0))
    travelled = path_length(env.last_path)
    assert 3.0 - 0.1 * math.sqrt(2) <= travelled <= 3.0 + 1e-9
    last = env.last_path[-1] - env.last_path[-2]
    assert env.pose.yaw == pytest.approx(math.atan2(last[1], last[0]))


def test_walking_through_the_door_reveals_the_hidden_object():
    env = HouseholdEnv(max_step_m=2.0)
    obs = env.reset(_scene(), START)
    plant = 0
    assert not (obs.instance == plant).any()  # the shared wall hides it
    seen = False
    for _ in range(10):
        obs = env.step(Pose(5.0, 1.0, 0.0))
        seen = seen or bool((obs.instance == plant).any())
    assert seen and (env.pose.x, env.pose.y) == (5.0, 1.0)


def test_unreachable_target_is_snapped_into_the_agents_region():
    env = HouseholdEnv(max_step_m=20.0)
    env.reset(_scene(closet=True), START)
    env.step(Pose(9.0, 1.0))  # the doorless closet
    assert env.navgrid.connected((env.pose.x, env.pose.y), (START.x, START.y))
    assert env.pose.x > 7.0  # as close to the closet as room B allows


def test_same_steps_give_identical_observations():
    targets = _random_targets(5, 25)
    runs = []
    for _ in range(2):
        env = HouseholdEnv(render_rgb=True)
        obs = [env.reset(_scene(), START)] + [env.step(t) for t in targets]
        runs.append(obs)
    for a, b in zip(*runs, strict=True):
        assert a.step == b.step and a.pose == b.pose
        assert np.array_equal(a.depth, b.depth) and np.array_equal(a.instance, b.instance)
        assert a.rgb is not None and np.array_equal(a.rgb, b.rgb)


def test_scene_cache_and_reset_from_a_path(tmp_path):
    env = HouseholdEnv()
    env.reset(_scene(), START)
    grid = env.navgrid
    env.step(Pose(3.0, 1.0))
    obs = env.reset(_scene(), START)
    assert env.navgrid is grid and obs.step == 0 and env.path_history == [START]
    path = tmp_path / "scene.json"
    write_scene(_scene(), path)
    obs_file = HouseholdEnv().reset(path, START)
    assert np.array_equal(obs_file.depth, obs.depth) and np.array_equal(obs_file.instance, obs.instance)


def test_custom_intrinsics_set_the_image_size():
    env = HouseholdEnv(intrinsics=CameraIntrinsics(width=64, height=48))
    obs = env.reset(_scene(), START)
    assert obs.depth.shape == (48, 64) and obs.intrinsics.width == 64


def test_remembered_moves_and_views_equal_fresh_ones_and_are_read_only():
    """A walk repeated on a warm environment (moves and views remembered) gives what a fresh one gives."""
    targets = _random_targets(11, 12)

    def walk(env: HouseholdEnv) -> list:
        out = [env.reset(_scene(), START)]
        out += [env.step(t) for t in targets]
        return [(o.pose, o.depth.tobytes(), o.instance.tobytes()) for o in out]

    warm = HouseholdEnv()
    first = walk(warm)
    again = walk(warm)  # every move and view now comes from the memo
    assert again == first == walk(HouseholdEnv())
    obs = warm.step(targets[0])
    with pytest.raises(ValueError):
        obs.depth[0, 0] = 0.0  # a remembered view is shared: nobody may write into it


def test_another_scene_under_a_known_id_is_not_answered_from_the_memo():
    env = HouseholdEnv()
    plain = env.reset(_scene(), START)
    moved = _scene().model_copy(update={"objects": tuple(
        o.model_copy(update={"position": (2.0, 0.6)}) if o.id == "plant" else o for o in _scene().objects)})
    changed = env.reset(moved, START)
    fresh = HouseholdEnv().reset(moved, START)
    assert changed.instance.tobytes() == fresh.instance.tobytes() != plain.instance.tobytes()


def test_a_remembered_move_is_not_reused_for_another_step_length():
    """The Body sets ``max_step_m`` per method: a move remembered at one length must not serve another."""
    far = Pose(7.0, 1.0, 0.0)
    warm = HouseholdEnv(max_step_m=3.0)
    warm.reset(_scene(), START)
    long_step = warm.step(far).pose
    warm.reset(_scene(), START)
    warm.max_step_m = 1.0
    short_step = warm.step(far).pose
    fresh = HouseholdEnv(max_step_m=1.0)
    fresh.reset(_scene(), START)
    assert short_step == fresh.step(far).pose != long_step
