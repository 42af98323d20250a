"""``coneqsa export-habitat``: built-in scenes as files habitat-sim loads (z-up glb in metres, ids kept).

A plain function, registered on the app by ``coneqsa.cli``; the export needs trimesh (the habitat extra),
not habitat-sim: the navmesh is computed by habitat-sim the first time the Habitat environment loads a scene.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from coneqsa.cli.console import info as _info
from coneqsa.cli.console import say as _say

__all__ = ["export_habitat"]


def export_habitat(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder to write into (a folder per scene).")],
    spec: Annotated[list[Path] | None, typer.Option("--spec", help="A scene-spec JSON file; may be repeated.",
                                                    show_default=False)] = None,
    dataset: Annotated[Path | None, typer.Option("--dataset", "-d", help="Export every built-in scene of this "
                                                 "CAEQs dataset.", show_default=False)] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="Export the generated scene of this seed.",
                                             show_default=False)] = None,
) -> None:
    """Export built-in scenes for habitat-sim: per scene a z-up glb (objects named object_<index>_<id>), the
    navigation solids habitat-sim computes its navmesh from, and the spec."""
    from coneqsa.bench.checks import ArgumentError, existing_file

    if not spec and dataset is None and seed is None:
        raise ArgumentError("--spec, --dataset or --seed: name the scenes to export")
    for s in spec or ():
        existing_file(s, "--spec", "scene-spec JSON file")
    if dataset is not None:
        existing_file(dataset, "--dataset", "CAEQs dataset file")
    from coneqsa.dataset.io import load_dataset, resolve_scene
    from coneqsa.dataset.schema import HabitatScene
    from coneqsa.envs.habitat.export import export_scene
    from coneqsa.sim.scenegen import generate_scene
    from coneqsa.sim.spec import read_scene

    scenes = [read_scene(s) for s in spec or ()]
    if dataset is not None:
        ds = load_dataset(dataset)
        scenes += [resolve_scene(sc, dataset.parent) for sc in ds.scenarios if not isinstance(sc.scene, HabitatScene)]
    if seed is not None:
        scenes.append(generate_scene(seed))
    unique = {s.id: s for s in scenes}
    for s in unique.values():
        files = export_scene(s, out)
        _say(_info(), f"wrote {files.glb.parent}: {files.glb.name}, {files.nav_glb.name}, {files.spec_json.name}")
