"""The Habitat backend: frame conversion, paths, floors, budget, semantics and scene files everywhere;
``check_environment`` and an episode on a real scene only where ``habitat_sim`` imports."""

from __future__ import annotations

import importlib.util
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from coneqsa.dataset.schema import HabitatScene
from coneqsa.envs.habitat import frames as F
from coneqsa.envs.habitat.scenes import HabitatSettings, resolve_scene
from coneqsa.errors import BackendUnavailableError, ValidationError
from coneqsa.perception.backproject import backproject
from coneqsa.types import NO_INSTANCE, WALL_INSTANCE, Pose

HAVE_HABITAT = importlib.util.find_spec("habitat_sim") is not None
angles = st.floats(-math.pi, math.pi, allow_nan=False)


@given(x=st.floats(-50, 50), y=st.floats(-50, 50), floor=st.floats(-5, 5), z=st.floats(0, 3))
def test_points_round_trip_between_frames(x, y, floor, z) -> None:
    h = F.to_habitat(x, y, floor, z)
    assert h[1] == pytest.approx(floor + z)
    assert F.from_habitat(h, floor) == pytest.approx((x, y, z), abs=1e-9)


def test_frame_map_is_a_rotation_not_a_mirror() -> None:
    # ours x, y, z -> habitat columns; a proper rotation has determinant +1
    m = np.stack([F.to_habitat(1, 0, 0), F.to_habitat(0, 1, 0), F.to_habitat(0, 0, 0, 1)], axis=1)
    assert np.linalg.det(m) == pytest.approx(1.0)


def _rotate(q: tuple[float, float, float, float], v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


@given(yaw=angles)
def test_the_habitat_rotation_faces_our_yaw(yaw) -> None:
    forward_h = _rotate(F.habitat_quaternion(yaw), np.array([0.0, 0.0, -1.0]))  # habitat cameras look along -z
    fx, fy, fz = F.from_habitat(forward_h)
    assert fz == pytest.approx(0.0, abs=1e-9)
    assert (fx, fy) == pytest.approx((math.cos(yaw), math.sin(yaw)), abs=1e-9)
    assert math.cos(F.yaw_from_habitat(F.habitat_angle(yaw)) - yaw) == pytest.approx(1.0)


def test_habitat_start_poses_convert() -> None:
    pose, floor = F.pose_from_habitat(1.0, 0.2, -3.0, 0.0)  # rotation 0 faces habitat -z, our +y (north)
    assert floor == 0.2 and (pose.x, pose.y) == (1.0, 3.0) and pose.yaw == pytest.approx(math.pi / 2)


def test_advance_along_caps_floor_plan_length_and_ends_inside_a_segment() -> None:
    path = np.array([[0, 0, 0], [2, 0, 0], [2, 0.3, -2], [5, 0.3, -2]], dtype=float)
    walked, reached = F.advance_along(path, 3.0)
    assert not reached and walked[-1] == pytest.approx([2, 0.15, -1])
    seg = np.hypot(np.diff(walked[:, 0]), np.diff(walked[:, 2]))
    assert seg.sum() == pytest.approx(3.0)
    walked, reached = F.advance_along(path, 10.0)
    assert reached and np.array_equal(walked, path)
    assert F.advance_along(path[:1], 1.0)[1]
    assert F.heading_of(walked, 0.0) == pytest.approx(0.0)  # last leg goes +x
    assert F.heading_of(path[:3], 0.0) == pytest.approx(math.pi / 2)  # habitat -z is our +y
    assert F.heading_of(path[:1], 0.7) == 0.7


def test_floors_from_navmesh_heights_ignore_stairs() -> None:
    rng = np.random.default_rng(0)
    ground = rng.normal(0.05, 0.01, 800)
    upper = rng.normal(2.95, 0.01, 600)
    stairs = np.linspace(0.1, 2.9, 40)
    assert F.floor_heights(np.concatenate([upper, stairs, ground])) == pytest.approx([0.05, 2.95], abs=0.02)
    assert F.floor_heights([]) == []


def test_step_budget_is_three_root_area() -> None:
    assert F.step_budget(100.0) == 30 and F.step_budget(180.0) == 40 and F.step_budget(0.0) == 1


def test_semantic_ids_become_instance_indices() -> None:
    table, objects = F.instance_table([(5, "Chair"), (1, "wall"), (2, "floor"), (9, "sofa"), (3, "")])
    assert objects == ((5, "chair"), (9, "sofa"))
    sem = np.array([[0, 1, 2], [5, 9, 42]], dtype=np.uint32)
    inst = F.semantic_to_instance(sem, table)
    assert inst.dtype == np.int32
    assert inst.tolist() == [[NO_INSTANCE, WALL_INSTANCE, NO_INSTANCE], [0, 1, NO_INSTANCE]]


class _Pathfinder03:
    """A habitat-sim 0.3.x pathfinder as far as islands go: two islands, split at x = 5."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def get_island(self, point) -> int:
        return int(point[0] > 5)

    def snap_point(self, point, island_index: int = -1):
        self.calls.append((tuple(point), island_index))
        return point


class _Pathfinder02:
    """habitat-sim 0.2.2's: no islands, ``snap_point(point)`` only."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def snap_point(self, point):
        self.calls.append((tuple(point),))
        return point


def test_snapping_keeps_to_the_agents_island_where_the_pathfinder_has_islands() -> None:
    new, old = _Pathfinder03(), _Pathfinder02()
    p = np.array([7.0, 0.0, -1.0])
    assert F.island_of(new, p) == 1 and F.island_of(old, p) == -1
    F.snap_point(new, p, 1)
    F.snap_point(new, p, -1)
    F.snap_point(old, p, -1)
    F.snap_point(old, p, 1)  # an island from elsewhere: 0.2.x snaps onto the whole navmesh
    assert new.calls == [((7.0, 0.0, -1.0), 1), ((7.0, 0.0, -1.0), -1)]
    assert old.calls == [((7.0, 0.0, -1.0),), ((7.0, 0.0, -1.0),)]


def test_depth_holes_become_out_of_range() -> None:
    d = F.clean_depth(np.array([[0.0, 1.5], [np.nan, 12.0]], dtype=np.float32)[..., None], 10.0)
    assert d.dtype == np.float32 and d.tolist() == [[10.0, 1.5], [10.0, 10.0]]


def test_settings_give_the_papers_camera_and_reject_bad_values() -> None:
    k = HabitatSettings().intrinsics
    assert (k.width, k.height, k.hfov_deg, k.height_m, k.tilt_deg) == (640, 480, 120.0, 1.5, -30.0)
    assert k.fx == pytest.approx(320 / math.tan(math.radians(60)))
    with pytest.raises(ValidationError) as info:
        HabitatSettings(hfov_deg=190, max_step_m=0, budget_area="rooms")
    assert {p.field for p in info.value.problems} == {"hfov_deg", "max_step_m", "budget_area"}


def test_a_floor_pixel_of_the_tilted_habitat_camera_back_projects_onto_the_floor() -> None:
    k = HabitatSettings(width=641, height=481).intrinsics
    (x, _y, z), = backproject([240], [320], [3.0], k, Pose(0.0, 0.0, 0.0))  # 1.5 m / sin(30 deg)
    assert z == pytest.approx(0.0, abs=1e-9) and x == pytest.approx(1.5 * math.sqrt(3))


def test_hm3d_scene_files_are_found_in_the_layout_or_named(tmp_path: Path) -> None:
    scene = tmp_path / "hm3d" / "val" / "00800-TEEsavR23oF"
    scene.mkdir(parents=True)
    (scene / "TEEsavR23oF.basis.glb").write_bytes(b"")
    (scene / "TEEsavR23oF.basis.navmesh").write_bytes(b"")
    (tmp_path / "hm3d" / "val" / "hm3d_annotated_val_basis.scene_dataset_config.json").write_text("{}")
    files = resolve_scene(HabitatScene(hm3d="00800-TEEsavR23oF", floor=1), tmp_path / "hm3d")
    assert files.glb == scene / "TEEsavR23oF.basis.glb" and files.navmesh is not None and files.floor == 1
    assert files.semantic is None and files.dataset_config is not None
    assert resolve_scene(str(files.glb), None).glb == files.glb
    with pytest.raises(ValidationError, match="00801-nothere"):
        resolve_scene("00801-nothere", tmp_path / "hm3d")
    with pytest.raises(ValidationError, match="scene_dir"):
        resolve_scene("00800-TEEsavR23oF", None)


@pytest.mark.skipif(HAVE_HABITAT, reason="habitat_sim is installed")
def test_without_habitat_sim_the_error_names_the_route() -> None:
    from coneqsa.envs.habitat import HabitatEnv

    with pytest.raises(BackendUnavailableError, match="conda"):
        HabitatEnv()


def write_room_glb(path: Path, size: float = 6.0, wall: float = 2.5, *, z_up: bool = True) -> None:
    """A 6 m x 6 m room (floor facing up, four walls both ways) as a binary glTF with no frame marker: z-up
    as habitat-sim reads a bare .glb, or (``z_up=False``) y-up as glTF itself would have it."""
    import json
    import struct

    s = size
    floor = [(0, 0, 0), (s, 0, -s), (0, 0, -s), (0, 0, 0), (s, 0, 0), (s, 0, -s)]  # y-up: x-z floor, -z north
    corners = [(0, 0), (s, 0), (s, -s), (0, -s), (0, 0)]
    tris = list(floor)
    for (x0, z0), (x1, z1) in itertools.pairwise(corners):
        a, b, c, d = (x0, 0, z0), (x1, 0, z1), (x1, wall, z1), (x0, wall, z0)
        quad = [a, b, c, a, c, d]
        tris += quad + quad[::-1]
    pos = np.array(tris, dtype=np.float32)
    if z_up:  # (x, y, z) y-up -> (x, -z, y) z-up: our own frame, which habitat-sim maps back to its y-up
        pos = np.stack([pos[:, 0], -pos[:, 2], pos[:, 1]], axis=1)
    idx = np.arange(len(pos), dtype=np.uint32)
    binary = pos.tobytes() + idx.tobytes()
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(binary)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": pos.nbytes},
                        {"buffer": 0, "byteOffset": pos.nbytes, "byteLength": idx.nbytes}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3",
                       "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
                      {"bufferView": 1, "componentType": 5125, "count": len(idx), "type": "SCALAR"}],
    }
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(binary), b"BIN\0") + binary
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)


def test_a_y_up_or_centimetre_glb_is_refused_in_one_line(tmp_path: Path) -> None:
    from coneqsa.envs.habitat.frame import check_glb_frame

    check_glb_frame(_room(tmp_path / "zup.glb"))
    with pytest.raises(ValidationError) as info:
        check_glb_frame(_room(tmp_path / "yup.glb", z_up=False))
    assert "y-up" in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(ValidationError, match="metres"):
        check_glb_frame(_room(tmp_path / "cm.glb", size=600.0, wall=250.0))
    (tmp_path / "not.glb").write_bytes(b"PK\3\4 not a glb at all")
    with pytest.raises(ValidationError, match="not a binary glTF"):
        check_glb_frame(tmp_path / "not.glb")


def _room(path: Path, **kw) -> Path:
    write_room_glb(path, **kw)
    return path


@pytest.mark.skipif(not HAVE_HABITAT, reason="habitat_sim does not import (scripts/habitat/real_sim.sh test runs it)")
def test_check_environment_and_a_walk_in_a_generated_room(tmp_path: Path) -> None:
    from coneqsa.envs.checker import check_environment
    from coneqsa.envs.habitat import HabitatEnv

    glb = tmp_path / "room.basis.glb"
    write_room_glb(glb)
    env = HabitatEnv(HabitatSettings(width=160, height=120, max_step_m=1.0))
    try:
        start = Pose(3.0, 3.0, 0.0)
        targets = [Pose(5.0, 3.0, 1.0), Pose(1.0, 1.0, 0.0), Pose(9.0, 9.0, 0.0), Pose(3.0, 5.0, 2.0)]
        check_environment(env, str(glb), start, targets, seed=0)
        obs = env.reset(str(glb), start, seed=0)
        assert obs.rgb is not None and obs.rgb.shape == (120, 160, 3) and obs.intrinsics.tilt_deg == -30.0
        assert 25.0 < env.navigable_area_m2 < 36.0 and env.step_budget() == F.step_budget(env.navigable_area_m2)
        for _ in range(4):
            obs = env.step(Pose(5.0, 3.0, 0.5))
        assert math.hypot(obs.pose.x - 5.0, obs.pose.y - 3.0) < 0.3 and obs.pose.yaw == pytest.approx(0.5)
    finally:
        env.close()


def test_env_option_names_the_world_and_refuses_habitat_where_it_is_missing() -> None:
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.cli.options import EnvKind, with_environment
    from coneqsa.config.models import ConeqsaConfig, EnvironmentSettings

    assert with_environment(None, None) is None and with_environment(None, EnvKind.builtin) is None
    hm3d = ConeqsaConfig(environment=EnvironmentSettings(kind="habitat"))
    with pytest.raises(ArgumentError, match="drop one"):
        with_environment(hm3d, EnvKind.builtin)
    if HAVE_HABITAT:
        cfg = with_environment(None, EnvKind.habitat)
        assert cfg.environment.kind == "habitat" and cfg.environment.tilt_deg == 0.0
        assert (cfg.environment.width, cfg.environment.height) == (160, 120)
    else:
        with pytest.raises(ArgumentError, match=r"habitat_sim.*real_sim\.sh") as info:
            with_environment(None, EnvKind.habitat)
        assert "\n" not in str(info.value)


def test_labels_from_depth_give_back_the_builtin_instance_image() -> None:
    """The Habitat environment labels an exported scene's pixels from depth alone; fed the built-in ray
    caster's depth, it must say what the ray caster's own instance image says."""
    from coneqsa.envs.habitat.visibility import SceneSolids
    from coneqsa.sim.examples import kitchen_house
    from coneqsa.sim.household import HouseholdEnv

    spec = kitchen_house()
    env, solids = HouseholdEnv(), SceneSolids(spec)
    for pose in (Pose(1.5, 1.0, 0.0), Pose(1.5, 1.0, math.pi / 2), Pose(6.0, 3.0, math.pi / 2), Pose(2.5, 3.5, 2.6)):
        obs = env.reset(spec, pose)
        labels = solids.instance_image(obs.depth, obs.intrinsics, pose)
        assert labels.dtype == np.int32 and labels.shape == obs.instance.shape
        assert (labels == obs.instance).mean() > 0.99
        assert set(np.unique(obs.instance).tolist()) <= set(np.unique(labels).tolist())
