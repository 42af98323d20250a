"""Habitat-sim behind the ``Environment`` protocol: HM3D scenes, and built-in scenes exported for it.

One RGB-D camera (+ semantic when the scene has annotations) at ``camera_height_m``, pitched by
``tilt_deg``; the agent moves along navmesh shortest paths by at most ``max_step_m`` per step and faces
the way it went (or the target's yaw once there). A built-in ``SceneSpec`` is exported to a z-up glb
(``export``) with habitat-sim's own navmesh, and its instance image is labelled from Habitat's depth
(``visibility``). Any other ``.glb`` must be z-up metres (``frame``). Written for habitat-sim 0.3.x
(conda; see the README) and verified on the registry's 0.2.2 build (``scripts/habitat/real_sim.sh``),
whose pathfinder has no islands.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from coneqsa.dataset.schema import HabitatScene
from coneqsa.envs.habitat.export import ExportedScene, export_scene, read_exported
from coneqsa.envs.habitat.frame import check_glb_frame
from coneqsa.envs.habitat.frames import (
    advance_along,
    clean_depth,
    floor_heights,
    from_habitat,
    habitat_quaternion,
    heading_of,
    instance_table,
    island_of,
    semantic_to_instance,
    snap_point,
    step_budget,
    to_habitat,
)
from coneqsa.envs.habitat.navmesh import build_navmesh, navmesh_settings
from coneqsa.envs.habitat.scenes import HabitatSettings, SceneFiles, resolve_scene
from coneqsa.envs.habitat.visibility import SceneSolids
from coneqsa.errors import BackendUnavailableError, NavigationError, Problem, ValidationError
from coneqsa.sim.spec import SceneSpec
from coneqsa.types import NO_INSTANCE, CameraIntrinsics, Observation, Pose

__all__ = ["HabitatEnv", "HabitatObject", "import_habitat"]

#: How far (m, on the floor plan) a start pose may lie from the navmesh before reset refuses it.
_START_TOLERANCE_M = 0.05


def import_habitat() -> Any:
    """The ``habitat_sim`` module, or a one-line error saying how to install it."""
    try:
        import habitat_sim
    except ImportError as exc:
        raise BackendUnavailableError(
            "habitat environment", "habitat",
            f"{exc}; habitat-sim 0.3.x itself comes from conda, for Python 3.11: conda install habitat-sim "
            "headless -c conda-forge -c aihabitat-nightly; or habitat-sim 0.2.2 on the CPU in a Debian 13 root: "
            "scripts/habitat/real_sim.sh") from None
    return habitat_sim


class HabitatObject:
    """An annotated object of the scene: instance index, semantic id, category and centre (our frame)."""

    __slots__ = ("category", "index", "position", "semantic_id")

    def __init__(self, index: int, semantic_id: int, category: str, position: tuple[float, float, float]) -> None:
        self.index, self.semantic_id, self.category, self.position = index, semantic_id, category, position

    def __repr__(self) -> str:
        return f"HabitatObject({self.index}, {self.semantic_id}, {self.category!r})"


class HabitatEnv:
    """The ``Environment`` for HM3D scenes; one simulator, rebuilt only when the scene changes."""

    def __init__(self, settings: HabitatSettings | None = None) -> None:
        self.settings = settings or HabitatSettings()
        self._hs = import_habitat()
        self.intrinsics: CameraIntrinsics = self.settings.intrinsics
        self.max_step_m: float = float(self.settings.max_step_m)
        self._sim: Any = None
        self._files: SceneFiles | None = None
        self._floor_y = 0.0
        self._pose: Pose | None = None
        self._position: np.ndarray | None = None
        self._island = -1
        self._steps = 0
        self._table = np.full(1, NO_INSTANCE, dtype=np.int32)
        self._solids: SceneSolids | None = None
        self._body_y: float | None = None
        self.objects: tuple[HabitatObject, ...] = ()

    # ------------------------------------------------------------------------------ protocol
    def reset(self, scene: SceneSpec | HabitatScene | str | Path, init_pose: Pose, *,
              seed: int | None = None) -> Observation:
        """Load ``scene`` (kept when unchanged), stand at ``init_pose`` on its floor, observe (step 0).

        ``scene``: a built-in spec (exported on first use under ``settings.export_dir``), an HM3D reference,
        or a ``.glb`` path (refused, in one line, when it is not z-up metres)."""
        files, exported = self._scene_files(scene)
        if self._files is None or self._files.glb != files.glb or self._sim is None:
            self.close()
            self._sim = self._make_simulator(files, seed or 0)
            self._solids = SceneSolids(exported.spec) if exported is not None else None
        self._files = files
        pf = self._sim.pathfinder
        if seed is not None:
            pf.seed(int(seed))
        floors = floor_heights(float(v[1]) for v in pf.build_navmesh_vertices())
        if not 0 <= files.floor < len(floors):
            raise ValidationError("no such floor", [Problem("HabitatEnv.reset", "scene.floor",
                                                            f"{files.floor} not in [0, {len(floors)})")])
        self._floor_y = floors[files.floor]
        # Recast's navmesh floats a few centimetres above the floor it was built on. An exported scene's floor
        # is at z = 0, and the body stands there so that the camera is camera_height_m above it; HM3D's true
        # floor is not known, and the body stands on the navmesh.
        self._body_y = 0.0 if self._solids is not None else None
        self._table, self.objects = self._semantic_objects()
        start = np.asarray(snap_point(pf, to_habitat(init_pose.x, init_pose.y, self._floor_y), -1), dtype=np.float64)
        off = math.hypot(start[0] - init_pose.x, start[2] + init_pose.y) if np.all(np.isfinite(start)) else math.inf
        if off > _START_TOLERANCE_M:
            raise NavigationError(f"init_pose (x={init_pose.x:.3f}, y={init_pose.y:.3f}) of scene "
                                  f"{files.scene_id!r} is not on the navmesh of floor {files.floor}")
        start[0], start[2] = init_pose.x, -init_pose.y
        self._island = island_of(pf, start)
        self._steps = 0
        self._place(start, Pose(float(init_pose.x), float(init_pose.y), float(init_pose.yaw)))
        return self._observe()

    def step(self, target: Pose) -> Observation:
        """Walk the navmesh shortest path towards ``target`` (snapped to the agent's island), at most ``max_step_m``."""
        sim, pose, here = self._require()
        pf = sim.pathfinder
        goal = np.asarray(snap_point(pf, to_habitat(target.x, target.y, self._floor_y), self._island),
                          dtype=np.float64)
        points = np.array([here])
        if np.all(np.isfinite(goal)):
            path = self._hs.ShortestPath()
            path.requested_start, path.requested_end = here, goal
            if pf.find_path(path) and len(path.points) > 0:
                points = np.vstack([here, *(np.asarray(p, dtype=np.float64) for p in path.points)])
        walked, reached = advance_along(points, self.max_step_m)
        end = walked[-1]
        yaw = float(target.yaw) if reached and np.all(np.isfinite(goal)) else heading_of(walked, pose.yaw)
        x, y, _ = from_habitat(end, self._floor_y)
        self._steps += 1
        self._place(end, Pose(x, y, yaw))
        return self._observe()

    @property
    def pose(self) -> Pose:
        return self._require()[1]

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
        self._sim, self._files, self._pose, self._position, self._solids = None, None, None, None, None

    # ------------------------------------------------------------------------------ extras
    @property
    def navigable_area_m2(self) -> float:
        return float(self._require()[0].pathfinder.navigable_area)

    @property
    def bbox_area_m2(self) -> float:
        lo, hi = self._require()[0].pathfinder.get_bounds()
        return abs(float(hi[0]) - float(lo[0])) * abs(float(hi[2]) - float(lo[2]))

    def step_budget(self) -> int:
        """``int(3 * sqrt(area))`` of the loaded scene, with the area the settings name."""
        area = self.navigable_area_m2 if self.settings.budget_area == "navigable" else self.bbox_area_m2
        return step_budget(area)

    # ------------------------------------------------------------------------------ internals
    def _scene_files(self, scene: SceneSpec | HabitatScene | str | Path) -> tuple[SceneFiles, ExportedScene | None]:
        """The files to load, and the exported scene they come from (None for HM3D and foreign meshes)."""
        s = self.settings
        exported = export_scene(scene, s.scenes_cache) if isinstance(scene, SceneSpec) else None
        files = resolve_scene(exported.glb if exported is not None else scene, s.scene_dir, s.scene_dataset_config)
        if isinstance(scene, HabitatScene) or files.glb.name.endswith(".basis.glb"):
            return files, None  # HM3D: its dataset config gives the frame
        check_glb_frame(files.glb)
        exported = exported or read_exported(files.glb)
        if exported is not None and files.navmesh is None:
            navmesh = build_navmesh(self._hs, exported, s.agent_radius_m, s.camera_height_m)
            files = SceneFiles(files.scene_id, files.floor, files.glb, navmesh, files.semantic, files.dataset_config)
        return files, exported

    def _require(self) -> tuple[Any, Pose, np.ndarray]:
        if self._sim is None or self._pose is None or self._position is None:
            raise NavigationError("the Habitat environment has no scene: call reset() first")
        return self._sim, self._pose, self._position

    def _make_simulator(self, files: SceneFiles, seed: int) -> Any:
        import magnum as mn  # ships with habitat-sim

        hs, s = self._hs, self.settings
        backend = hs.SimulatorConfiguration()
        backend.scene_id = str(files.glb)
        if files.dataset_config is not None:
            backend.scene_dataset_config_file = str(files.dataset_config)
        backend.enable_physics = False
        backend.gpu_device_id = int(s.gpu_device_id)
        backend.random_seed = int(seed)
        semantic = s.semantic and files.semantic is not None
        if hasattr(backend, "load_semantic_mesh"):
            backend.load_semantic_mesh = semantic
        specs = []
        kinds = [("rgb", hs.SensorType.COLOR), ("depth", hs.SensorType.DEPTH)]
        if semantic:
            kinds.append(("semantic", hs.SensorType.SEMANTIC))
        for uuid, kind in kinds:
            spec = hs.CameraSensorSpec()
            spec.uuid, spec.sensor_type = uuid, kind
            spec.resolution = [s.height, s.width]
            spec.position = [0.0, s.camera_height_m, 0.0]
            spec.orientation = [math.radians(s.tilt_deg), 0.0, 0.0]
            spec.hfov = mn.Deg(s.hfov_deg)
            spec.far = s.max_depth_m
            specs.append(spec)
        agent = hs.agent.AgentConfiguration()
        agent.sensor_specifications = specs
        agent.radius = s.agent_radius_m
        sim = hs.Simulator(hs.Configuration(backend, [agent]))
        pf = sim.pathfinder
        if not pf.is_loaded and files.navmesh is not None:
            pf.load_nav_mesh(str(files.navmesh))
        if not pf.is_loaded:  # a scene shipped without a navmesh: build one for this agent
            sim.recompute_navmesh(pf, navmesh_settings(hs, s.agent_radius_m, s.camera_height_m))
        if not pf.is_loaded:
            sim.close()
            raise ValidationError("no navmesh", [Problem("HabitatEnv", "navmesh",
                                                         f"none next to {files.glb} and none could be built")])
        return sim

    def _semantic_objects(self) -> tuple[np.ndarray, tuple[HabitatObject, ...]]:
        scene = getattr(self._sim, "semantic_scene", None)
        entries, centres = [], {}
        for obj in getattr(scene, "objects", None) or ():
            if obj is None or obj.category is None:
                continue
            sid = int(obj.semantic_id)
            entries.append((sid, obj.category.name()))
            centres[sid] = from_habitat(np.asarray(obj.aabb.center), self._floor_y)
        table, objs = instance_table(entries)
        return table, tuple(HabitatObject(i, sid, cat, centres[sid]) for i, (sid, cat) in enumerate(objs))

    def _place(self, position: np.ndarray, pose: Pose) -> None:
        agent = self._sim.get_agent(0)
        state = self._hs.agent.AgentState()
        body = np.asarray(position, dtype=np.float32).copy()
        if self._body_y is not None:
            body[1] = self._body_y
        state.position = body
        w, x, y, z = habitat_quaternion(pose.yaw)
        state.rotation = _np_quaternion(w, x, y, z)
        agent.set_state(state, reset_sensors=True)
        self._position, self._pose = np.asarray(position, dtype=np.float64), pose

    def _observe(self) -> Observation:
        sim, pose, _ = self._require()
        raw = sim.get_sensor_observations()
        depth = clean_depth(raw["depth"], self.intrinsics.max_depth_m)
        rgb = np.ascontiguousarray(np.asarray(raw["rgb"])[..., :3], dtype=np.uint8)
        if "semantic" in raw:
            instance = semantic_to_instance(raw["semantic"], self._table)
        elif self._solids is not None:
            instance = self._solids.instance_image(depth, self.intrinsics, pose)
        else:
            instance = np.full(depth.shape, NO_INSTANCE, dtype=np.int32)
        return Observation(step=self._steps, pose=pose, depth=depth, instance=instance,
                           intrinsics=self.intrinsics, rgb=rgb)


def _np_quaternion(w: float, x: float, y: float, z: float) -> Any:
    """A numpy-quaternion value, the type habitat-sim's AgentState holds."""
    import quaternion  # installed with habitat-sim, and by the habitat extra

    return quaternion.quaternion(w, x, y, z)
