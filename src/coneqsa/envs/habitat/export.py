"""Built-in scenes as files habitat-sim loads: z-up binary glTF in metres, with the objects' ids kept.

habitat-sim reads a bare ``.glb`` z-up (the MP3D convention) and turns it into its y-up world, so a file
written in our own frame (x-y floor plan, z up, metres) lands exactly where ``frames.to_habitat`` puts it.
One scene gives three files beside each other:

* ``<id>.glb``: what the camera renders: floors, walls with their doors cut out, ceilings and one box
  per object (nodes ``object_<index>_<id>``), coloured like the built-in false-colour view;
* ``<id>.nav.glb``: what the agent collides with, for the navmesh only: the floors, the walls, every object
  that blocks the built-in navigation grid raised to the ceiling (walls and blockers without their top
  faces), under one downward-facing ceiling, so that no table top or roof becomes walkable;
* ``<id>.scene.json``: the scene spec, which the environment uses to say which object a depth pixel hit.

``<id>.navmesh`` is computed by habitat-sim from ``<id>.nav.glb`` (``navmesh.build_navmesh``), where the
simulator runs. Every glb carries ``asset.extras.coneqsa_frame`` (up axis, unit), which the adapter
checks before loading a scene (``frame.check_glb_frame``).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from coneqsa.errors import BackendUnavailableError, OutputError, Problem, ValidationError
from coneqsa.sim.camera import COLOR_RGB, category_rgb
from coneqsa.sim.geometry import SolidBox, object_boxes, wall_boxes
from coneqsa.sim.navgrid import blocks_navigation
from coneqsa.sim.spec import SceneSpec, dump_scene, read_scene

__all__ = ["EXPORT_VERSION", "FRAME", "FRAME_KEY", "ExportedScene", "export_scene", "exported_files", "read_exported"]

#: Bumped whenever the files written for one spec change, so that an older export is rewritten.
EXPORT_VERSION = 1
#: The key under the glb's ``asset.extras`` that records the frame, and the frame we write.
FRAME_KEY = "coneqsa_frame"
FRAME: dict[str, str] = {"up": "+z", "unit": "m"}

_SLAB_M = 0.05  # thickness of floors and ceilings
_WALL_RGB = (200, 195, 185)
_FLOOR_RGB = (150, 120, 90)
_CEILING_RGB = (245, 245, 240)


@dataclass(frozen=True, slots=True)
class ExportedScene:
    """The files of one exported scene (``navmesh`` exists once ``navmesh.build_navmesh`` ran)."""

    spec: SceneSpec
    glb: Path
    nav_glb: Path
    spec_json: Path
    navmesh: Path


def exported_files(spec: SceneSpec, out_dir: Path) -> ExportedScene:
    """Where ``export_scene`` puts the files of ``spec`` under ``out_dir``: a folder per scene content."""
    folder = Path(out_dir) / f"{spec.id}-{_digest(spec)}"
    return ExportedScene(spec, folder / f"{spec.id}.glb", folder / f"{spec.id}.nav.glb",
                         folder / f"{spec.id}.scene.json", folder / f"{spec.id}.navmesh")


def export_scene(spec: SceneSpec, out_dir: Path | str) -> ExportedScene:
    """Write the render and navigation meshes and the spec of ``spec`` (kept when already written: the
    folder name is a digest of the spec and of ``EXPORT_VERSION``)."""
    files = exported_files(spec, Path(out_dir))
    if files.glb.is_file() and files.nav_glb.is_file() and files.spec_json.is_file():
        return files
    trimesh = _trimesh()
    render, nav = _render_scene(trimesh, spec), _nav_scene(trimesh, spec)
    try:
        files.glb.parent.mkdir(parents=True, exist_ok=True)
        _write_atomic(files.spec_json, dump_scene(spec).encode("utf-8"))
        _write_atomic(files.nav_glb, _glb_bytes(nav, f"{spec.id} navigation solids"))
        _write_atomic(files.glb, _glb_bytes(render, spec.id))
    except OSError as exc:
        raise OutputError(str(files.glb.parent), exc.strerror or str(exc)) from None
    return files


def read_exported(glb: Path) -> ExportedScene | None:
    """The exported scene a ``<id>.glb`` belongs to (its ``<id>.scene.json`` beside it), else None."""
    glb = Path(glb)
    name = glb.name
    if not name.endswith(".glb") or name.endswith(".nav.glb"):
        return None
    stem = name[: -len(".glb")]
    spec_json = glb.with_name(f"{stem}.scene.json")
    if not spec_json.is_file():
        return None
    spec = read_scene(spec_json)
    return ExportedScene(spec, glb, glb.with_name(f"{stem}.nav.glb"), spec_json, glb.with_name(f"{stem}.navmesh"))


# ------------------------------------------------------------------------------------- internals
def _trimesh() -> Any:
    try:
        import trimesh
    except ImportError:
        raise BackendUnavailableError("habitat scene export", "habitat", "trimesh is not installed") from None
    return trimesh


def _digest(spec: SceneSpec) -> str:
    return hashlib.sha256(f"v{EXPORT_VERSION}\n{dump_scene(spec)}".encode()).hexdigest()[:12]


def _box(trimesh: Any, box: tuple[float, float, float, float, float, float], rgb: tuple[int, int, int]) -> Any:
    """A closed box ``x0, y0, x1, y1, z0, z1`` with outward faces, in one colour."""
    x0, y0, x1, y1, z0, z1 = box
    if not (x1 > x0 and y1 > y0 and z1 > z0):
        raise ValidationError("degenerate solid", [Problem("export_scene", "box", f"empty extent {box}")])
    mesh = trimesh.creation.box(bounds=[[x0, y0, z0], [x1, y1, z1]])
    mesh.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
        baseColorFactor=[*rgb, 255], metallicFactor=0.0, roughnessFactor=1.0))
    return mesh


def _solid(b: SolidBox) -> tuple[float, float, float, float, float, float]:
    return (b.x0, b.y0, b.x1, b.y1, b.z0, b.z1)


def _add(scene: Any, name: str, mesh: Any) -> None:
    scene.add_geometry(mesh, geom_name=name, node_name=name)


def _floors(trimesh: Any, spec: SceneSpec, scene: Any) -> None:
    for room in spec.rooms:
        x0, y0, x1, y1 = room.rect
        _add(scene, f"floor_{room.id}", _box(trimesh, (x0, y0, x1, y1, -_SLAB_M, 0.0), _FLOOR_RGB))


def _walls(trimesh: Any, spec: SceneSpec, scene: Any) -> None:
    for k, wall in enumerate(wall_boxes(spec)):
        _add(scene, f"wall_{k}", _box(trimesh, _solid(wall), _WALL_RGB))


def _render_scene(trimesh: Any, spec: SceneSpec) -> Any:
    scene = trimesh.Scene()
    _floors(trimesh, spec, scene)
    _walls(trimesh, spec, scene)
    h = spec.wall_height
    for room in spec.rooms:
        x0, y0, x1, y1 = room.rect
        _add(scene, f"ceiling_{room.id}", _box(trimesh, (x0, y0, x1, y1, h, h + _SLAB_M), _CEILING_RGB))
    for obj, box in zip(spec.objects, object_boxes(spec), strict=True):
        rgb = COLOR_RGB.get(obj.color or "", category_rgb(obj.category))
        _add(scene, f"object_{box.instance}_{obj.id}", _box(trimesh, _solid(box), rgb))
    return scene


def _nav_scene(trimesh: Any, spec: SceneSpec) -> Any:
    scene = trimesh.Scene()
    _floors(trimesh, spec, scene)
    h = spec.wall_height
    for k, wall in enumerate(wall_boxes(spec)):
        _add(scene, f"wall_{k}", _open_top(trimesh, _box(trimesh, _solid(wall), _WALL_RGB)))
    for obj, box in zip(spec.objects, object_boxes(spec), strict=True):
        if blocks_navigation(obj.elevation, obj.height):
            _add(scene, f"blocker_{box.instance}_{obj.id}",
                 _open_top(trimesh, _box(trimesh, (box.x0, box.y0, box.x1, box.y1, 0.0, h), _WALL_RGB)))
    x0, y0, x1, y1 = spec.bounds
    pad = spec.wall_thickness
    _add(scene, "ceiling", _down_facing_quad(trimesh, (x0 - pad, y0 - pad, x1 + pad, y1 + pad), h))
    return scene


def _open_top(trimesh: Any, mesh: Any) -> Any:
    """``mesh`` without its upward faces: Recast makes a solid's top walkable only through an upward face, and
    a top at the ceiling would otherwise be a walkable roof."""
    keep = mesh.face_normals[:, 2] < 0.5
    return trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces[keep], process=False)


def _down_facing_quad(trimesh: Any, rect: tuple[float, float, float, float], z: float) -> Any:
    """One quad at height ``z`` whose normal points down: it bounds the head room but is never walkable."""
    x0, y0, x1, y1 = rect
    vertices = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=np.float64)
    faces = np.array([[0, 2, 1], [0, 3, 2]])  # clockwise seen from above: the normal is -z
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def _glb_bytes(scene: Any, title: str) -> bytes:
    def mark_frame(tree: dict[str, Any]) -> None:
        tree.setdefault("asset", {}).setdefault("extras", {})[FRAME_KEY] = dict(FRAME)
        tree["asset"]["extras"]["title"] = title
        tree["asset"]["generator"] = f"coneqsa export v{EXPORT_VERSION}"

    from trimesh.exchange.gltf import export_glb

    return export_glb(scene, include_normals=True, tree_postprocessor=mark_frame)


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")  # processes exporting one scene at once: no clash
    tmp.write_bytes(data)
    tmp.replace(path)

