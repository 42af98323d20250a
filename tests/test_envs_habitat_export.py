"""Built-in scenes exported for habitat-sim (issue 20), checked without a simulator: the frame the files
declare and hold, the object nodes and their ids, the navigation solids, and the cache folder per content.
tests/habitat_real/ loads the same files in a real habitat-sim."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from coneqsa.envs.habitat.export import FRAME, FRAME_KEY, export_scene, exported_files, read_exported
from coneqsa.envs.habitat.frame import check_glb_frame, glb_bounds, glb_json
from coneqsa.errors import SceneFrameError
from coneqsa.sim.examples import kitchen_house
from coneqsa.sim.geometry import wall_boxes
from coneqsa.sim.navgrid import blocks_navigation

pytest.importorskip("trimesh", reason="the habitat export writes glTF with trimesh (the test extra installs it)")


def test_an_exported_house_is_z_up_metres_in_our_own_frame(tmp_path: Path) -> None:
    spec = kitchen_house()
    files = export_scene(spec, tmp_path)
    doc = glb_json(files.glb)
    assert doc["asset"]["extras"][FRAME_KEY] == FRAME == {"up": "+z", "unit": "m"}
    check_glb_frame(files.glb)
    check_glb_frame(files.nav_glb)
    lo, hi = glb_bounds(doc)
    x0, y0, x1, y1 = spec.bounds
    half = spec.wall_thickness / 2
    # Our frame verbatim: the floor plan in x-y, from the floor slab under z = 0 to the ceiling over wall_height.
    assert lo == pytest.approx([x0 - half, y0 - half, -0.05]) and hi == pytest.approx(
        [x1 + half, y1 + half, spec.wall_height + 0.05])


def test_every_object_is_a_node_named_by_its_index_and_id(tmp_path: Path) -> None:
    spec = kitchen_house()
    doc = glb_json(export_scene(spec, tmp_path).glb)
    names = {n["name"] for n in doc["nodes"]}
    assert {f"object_{i}_{o.id}" for i, o in enumerate(spec.objects)} <= names
    assert sum(n.startswith("wall_") for n in names) == len(wall_boxes(spec))
    assert {f"floor_{r.id}" for r in spec.rooms} | {f"ceiling_{r.id}" for r in spec.rooms} <= names


def test_the_navigation_mesh_raises_blockers_to_one_downward_ceiling(tmp_path: Path) -> None:
    spec = kitchen_house()
    files = export_scene(spec, tmp_path)
    doc = glb_json(files.nav_glb)
    names = [n["name"] for n in doc["nodes"]]
    blocking = [f"blocker_{i}_{o.id}" for i, o in enumerate(spec.objects) if blocks_navigation(o.elevation, o.height)]
    assert blocking and set(blocking) <= set(names) and "ceiling" in names
    assert not any(n.startswith("object_") for n in names)


def test_an_export_is_kept_per_content_and_read_back(tmp_path: Path) -> None:
    spec = kitchen_house()
    first = export_scene(spec, tmp_path)
    stamp = first.glb.stat().st_mtime_ns
    assert export_scene(spec, tmp_path) == first and first.glb.stat().st_mtime_ns == stamp
    other = exported_files(kitchen_house(stove_on=False), tmp_path)
    assert other.glb.parent != first.glb.parent
    back = read_exported(first.glb)
    assert back is not None and back.spec == spec and back.navmesh == first.navmesh
    assert read_exported(first.nav_glb) is None


def test_a_file_that_declares_another_frame_is_refused(tmp_path: Path) -> None:
    files = export_scene(kitchen_house(), tmp_path)
    raw = files.glb.read_bytes()
    doc = glb_json(files.glb)
    length = int(np.frombuffer(raw[12:16], dtype="<u4")[0])
    doc["asset"]["extras"][FRAME_KEY] = {"up": "+y", "unit": "m"}
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (length - len(text))
    assert len(text) == length  # the declaration is no longer than before: the binary chunk stays in place
    bad = tmp_path / "declared-y-up.glb"
    bad.write_bytes(raw[:20] + text + raw[20 + length:])
    with pytest.raises(SceneFrameError) as info:
        check_glb_frame(bad)
    assert "'+y'" in str(info.value) and "\n" not in str(info.value)


def test_export_habitat_writes_the_scenes_of_a_spec_a_dataset_or_a_seed(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from coneqsa.cli import app
    from coneqsa.sim.spec import write_scene

    write_scene(kitchen_house(), tmp_path / "kitchen.json")
    r = CliRunner().invoke(app, ["export-habitat", "--spec", str(tmp_path / "kitchen.json"), "--seed", "3",
                                 "--out", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    glbs = sorted(p.name for p in (tmp_path / "out").glob("*/*.glb"))
    assert glbs == ["house-3.glb", "house-3.nav.glb", "kitchen-house.glb", "kitchen-house.nav.glb"]
    for glb in (tmp_path / "out").glob("*/*.glb"):
        check_glb_frame(glb)
    r = CliRunner().invoke(app, ["export-habitat", "--out", str(tmp_path / "out")])
    assert r.exit_code != 0 and "--spec, --dataset or --seed" in str(r.exception)
