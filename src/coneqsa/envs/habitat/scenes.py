"""Where an HM3D scene's files are, and the camera settings of the Habitat backend (no simulator needed).

HM3D lays a scene out as ``<scenes>/[<split>/]<NNNNN-id>/<id>.basis.glb`` with ``<id>.basis.navmesh``
beside it, and ``<id>.semantic.glb`` plus a ``*.scene_dataset_config.json`` further up when the
semantic annotations are installed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from coneqsa.dataset.schema import HabitatScene
from coneqsa.errors import Problem, ValidationError
from coneqsa.types import CameraIntrinsics

__all__ = ["HabitatSettings", "SceneFiles", "resolve_scene"]

_SPLITS = ("train", "val", "minival", "test", "example")


@dataclass(frozen=True, slots=True)
class HabitatSettings:
    """The Habitat backend's camera and motion; defaults are the paper's (640x480, hfov 120, 1.5 m, -30 deg).

    ``budget_area`` picks the area behind the step budget: ``navigable`` (the navmesh's area) or
    ``bbox`` (its bounding box on the floor plan, which is what the authors' code measures).
    ``export_dir`` holds the built-in scenes exported for Habitat (default: the user's cache,
    ``$XDG_CACHE_HOME/coneqsa/habitat-scenes``).
    """

    scene_dir: Path | None = None
    width: int = 640
    height: int = 480
    hfov_deg: float = 120.0
    camera_height_m: float = 1.5
    tilt_deg: float = -30.0
    max_depth_m: float = 10.0
    semantic: bool = True
    max_step_m: float = 3.0
    agent_radius_m: float = 0.18
    gpu_device_id: int = 0
    budget_area: str = "navigable"
    scene_dataset_config: Path | None = None
    export_dir: Path | None = None

    def __post_init__(self) -> None:
        problems = []
        if self.width < 8 or self.height < 8:
            problems.append(Problem("HabitatSettings", "width/height", f"must be >= 8, got {self.width}x{self.height}"))
        if not 0 < self.hfov_deg < 180:
            problems.append(Problem("HabitatSettings", "hfov_deg", f"must be in (0, 180), got {self.hfov_deg}"))
        if not -90 <= self.tilt_deg <= 90:
            problems.append(Problem("HabitatSettings", "tilt_deg", f"must be in [-90, 90], got {self.tilt_deg}"))
        if not self.max_step_m > 0:
            problems.append(Problem("HabitatSettings", "max_step_m", f"must be > 0, got {self.max_step_m}"))
        if self.budget_area not in ("navigable", "bbox"):
            problems.append(Problem("HabitatSettings", "budget_area",
                                    f"must be navigable or bbox, got {self.budget_area!r}"))
        if problems:
            raise ValidationError("invalid Habitat settings", problems)

    @property
    def scenes_cache(self) -> Path:
        """Where exported built-in scenes go."""
        if self.export_dir is not None:
            return Path(self.export_dir)
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        return Path(base) / "coneqsa" / "habitat-scenes"

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics(width=self.width, height=self.height, hfov_deg=self.hfov_deg,
                                height_m=self.camera_height_m, max_depth_m=self.max_depth_m, tilt_deg=self.tilt_deg)


@dataclass(frozen=True, slots=True)
class SceneFiles:
    """One scene's files; ``semantic`` and ``dataset_config`` are None when not installed."""

    scene_id: str
    floor: int
    glb: Path
    navmesh: Path | None
    semantic: Path | None
    dataset_config: Path | None


def _find_dataset_config(start: Path, stop: Path) -> Path | None:
    for folder in (start, *start.parents):
        found = sorted(folder.glob("*.scene_dataset_config.json"))
        if found:
            annotated = [f for f in found if "annotated" in f.name]
            return (annotated or found)[0]
        if folder == stop or folder == folder.parent:
            break
    return None


def resolve_scene(scene: HabitatScene | str | Path, scene_dir: Path | None,
                  dataset_config: Path | None = None) -> SceneFiles:
    """The files of ``scene``: an ``HabitatScene``, an HM3D id such as ``00800-TEEsavR23oF``, or a
    ``.glb`` path. A missing mesh is an error naming every place looked in."""
    floor = 0
    if isinstance(scene, HabitatScene):
        floor, scene = scene.floor, scene.hm3d
    text = str(scene)
    if text.endswith(".glb"):
        glb = Path(text)
        candidates = [glb]
        scene_id = glb.name.split(".")[0]
    else:
        if scene_dir is None:
            raise ValidationError("no HM3D folder", [Problem("HabitatEnv", "scene_dir",
                                                             f"needed to find scene {text!r}")])
        short = text.split("-", 1)[1] if "-" in text else text
        candidates = [scene_dir / text / f"{short}.basis.glb",
                      *(scene_dir / s / text / f"{short}.basis.glb" for s in _SPLITS)]
        scene_id = text
    glb = next((c for c in candidates if c.is_file()), None)
    if glb is None:
        raise ValidationError(f"HM3D scene {text!r} not found", [Problem(
            "HabitatEnv", "scene", f"no file at any of: {', '.join(str(c) for c in candidates)}")])
    stem = glb.name[: -len(".glb")]  # "<id>.basis"
    navmesh = glb.with_name(f"{stem}.navmesh")
    base = stem[: -len(".basis")] if stem.endswith(".basis") else stem
    semantic = glb.with_name(f"{base}.semantic.glb")
    config = dataset_config or _find_dataset_config(glb.parent, scene_dir or glb.parent)
    return SceneFiles(scene_id, floor, glb, navmesh if navmesh.is_file() else None,
                      semantic if semantic.is_file() else None, config)
