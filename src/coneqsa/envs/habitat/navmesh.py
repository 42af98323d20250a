"""habitat-sim's navmesh of an exported scene, computed from its navigation solids (``<id>.nav.glb``).

The navmesh is computed once per exported scene, by habitat-sim's own Recast build for the agent's radius
and height, and saved as ``<id>.navmesh`` beside the render mesh, where habitat-sim loads it by itself.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from coneqsa.envs.habitat.export import ExportedScene
from coneqsa.errors import OutputError, Problem, ValidationError

__all__ = ["build_navmesh", "navmesh_settings"]


def navmesh_settings(hs: Any, agent_radius_m: float, agent_height_m: float) -> Any:
    """habitat-sim's defaults with our agent's radius and height."""
    nav = hs.NavMeshSettings()
    nav.set_defaults()
    nav.agent_radius, nav.agent_height = float(agent_radius_m), float(agent_height_m)
    return nav


def build_navmesh(hs: Any, scene: ExportedScene, agent_radius_m: float, agent_height_m: float) -> Path:
    """``scene.navmesh``, computed by habitat-sim from ``scene.nav_glb`` unless it exists already."""
    if scene.navmesh.is_file():
        return scene.navmesh
    backend = hs.SimulatorConfiguration()
    backend.scene_id = str(scene.nav_glb)
    backend.enable_physics = False
    backend.create_renderer = True  # habitat-sim keeps the scene's geometry only with a renderer
    agent = hs.agent.AgentConfiguration()
    tiny = hs.CameraSensorSpec()  # 0.2.2 starts no renderer for an agent without a sensor
    tiny.uuid, tiny.sensor_type, tiny.resolution = "depth", hs.SensorType.DEPTH, [8, 8]
    agent.sensor_specifications = [tiny]
    sim = hs.Simulator(hs.Configuration(backend, [agent]))
    try:
        pf = sim.pathfinder
        if not sim.recompute_navmesh(pf, navmesh_settings(hs, agent_radius_m, agent_height_m)) or not pf.is_loaded:
            raise ValidationError("no navmesh", [Problem("HabitatEnv", "navmesh",
                                                         f"habitat-sim built none from {scene.nav_glb}")])
        tmp = scene.navmesh.with_name(f"{scene.navmesh.name}.{os.getpid()}.tmp")
        if not pf.save_nav_mesh(str(tmp)):
            raise OutputError(tmp, "habitat-sim could not save the navmesh")
        tmp.replace(scene.navmesh)
    finally:
        sim.close()
    return scene.navmesh
