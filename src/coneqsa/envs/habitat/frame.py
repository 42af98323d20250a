"""Whether a ``.glb`` is in the frame habitat-sim will read it in: z up, metres.

habitat-sim treats a bare ``.glb`` as z-up (the MP3D convention) whatever glTF itself says (y-up), so a
y-up file lands on its side and the agent falls off the navmesh; a file in centimetres is a hundred times
too large. Before loading a scene the adapter reads the file's JSON chunk (no simulator needed):

* a file written by ``export.export_scene`` says its frame in ``asset.extras.coneqsa_frame``; any other
  value than z-up metres is refused;
* any other file must look like a building in z-up metres: the smallest extent of its vertices is z, at
  most ``MAX_HEIGHT_M``, and its floor plan is between ``MIN_SIDE_M`` and ``MAX_SIDE_M`` a side.

HM3D's ``*.basis.glb`` files are not checked: their scene dataset config gives their frame.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

from coneqsa.envs.habitat.export import FRAME, FRAME_KEY
from coneqsa.errors import SceneFrameError

__all__ = ["MAX_HEIGHT_M", "MAX_SIDE_M", "MIN_SIDE_M", "check_glb_frame", "glb_bounds", "glb_json"]

MAX_HEIGHT_M = 20.0  # a few storeys
MIN_SIDE_M = 1.0
MAX_SIDE_M = 500.0

_GLB_MAGIC = b"glTF"
_JSON_CHUNK = b"JSON"


def _refuse(glb: Path, reason: str) -> SceneFrameError:
    return SceneFrameError(glb, reason)


def glb_json(glb: Path) -> dict:
    """The JSON chunk of a binary glTF file (a refused scene when it is not one)."""
    with open(glb, "rb") as f:
        head = f.read(20)
        if len(head) < 20 or head[:4] != _GLB_MAGIC:
            raise _refuse(glb, "not a binary glTF file")
        length, kind = struct.unpack("<I4s", head[12:20])
        if kind != _JSON_CHUNK:
            raise _refuse(glb, "its first chunk is not JSON: not a binary glTF file")
        try:
            return json.loads(f.read(length))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise _refuse(glb, f"unreadable glTF JSON ({exc})") from None


def glb_bounds(doc: dict) -> np.ndarray | None:
    """(min, max) of every vertex in file coordinates, from the accessors' bounds and the node transforms
    (translation and scale; rotations are rotated as boxes); None when no position has bounds."""
    accessors = doc.get("accessors", [])
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    nodes = doc.get("nodes", [])

    def visit(index: int, matrix: np.ndarray, depth: int) -> None:
        nonlocal lo, hi
        if depth > 64 or not 0 <= index < len(nodes):
            return
        node = nodes[index]
        m = matrix @ _node_matrix(node)
        mesh = node.get("mesh")
        if isinstance(mesh, int) and 0 <= mesh < len(doc.get("meshes", [])):
            for prim in doc["meshes"][mesh].get("primitives", []):
                acc = prim.get("attributes", {}).get("POSITION")
                if isinstance(acc, int) and 0 <= acc < len(accessors) and "min" in accessors[acc]:
                    a, b = np.asarray(accessors[acc]["min"], float), np.asarray(accessors[acc]["max"], float)
                    corners = np.array([[x, y, z, 1.0] for x in (a[0], b[0]) for y in (a[1], b[1])
                                        for z in (a[2], b[2])]) @ m.T
                    lo, hi = np.minimum(lo, corners[:, :3].min(0)), np.maximum(hi, corners[:, :3].max(0))
        for child in node.get("children", []):
            visit(child, m, depth + 1)

    scenes = doc.get("scenes", [])
    roots = scenes[doc.get("scene", 0)].get("nodes", []) if scenes else range(len(nodes))
    for root in roots:
        visit(root, np.eye(4), 0)
    return None if not np.all(np.isfinite(lo)) else np.stack([lo, hi])


def _node_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=float).reshape(4, 4).T  # glTF stores column-major
    m = np.eye(4)
    x, y, z, w = node.get("rotation", (0.0, 0.0, 0.0, 1.0))
    m[:3, :3] = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                          [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                          [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m[:3, :3] = m[:3, :3] * np.asarray(node.get("scale", (1.0, 1.0, 1.0)), dtype=float)
    m[:3, 3] = node.get("translation", (0.0, 0.0, 0.0))
    return m


def check_glb_frame(glb: Path) -> None:
    """Refuse, in one line naming the file and what is wrong, a glb that is not z-up metres (module doc)."""
    glb = Path(glb)
    doc = glb_json(glb)
    extras = doc.get("asset", {}).get("extras") or {}
    declared = extras.get(FRAME_KEY) if isinstance(extras, dict) else None
    if declared is not None:
        if declared != FRAME:
            raise _refuse(glb, f"declares {FRAME_KEY} {declared}; habitat-sim reads a bare .glb "
                               f"as {FRAME} (z up, metres): export the scene again (coneqsa export-habitat)")
        return
    bounds = glb_bounds(doc)
    if bounds is None:
        raise _refuse(glb, "no vertex bounds to check its up axis and units against")
    ext = bounds[1] - bounds[0]
    up = int(np.argmin(ext))
    if up != 2:
        raise _refuse(glb, f"looks {'xyz'[up]}-up (its {'xyz'[up]} extent, {ext[up]:.2f}, is the "
                           f"smallest; extents {np.round(ext, 2).tolist()}); habitat-sim reads a bare .glb z-up: "
                           "rotate it to z-up, or export the scene with coneqsa export-habitat")
    side = float(max(ext[0], ext[1]))
    if not (ext[2] <= MAX_HEIGHT_M and MIN_SIDE_M <= side <= MAX_SIDE_M):
        raise _refuse(glb, f"{side:g} x {ext[2]:g} (side x height) in file units, not a building in "
                           f"metres ({MIN_SIDE_M:g} to {MAX_SIDE_M:g} m a side, at most {MAX_HEIGHT_M:g} m high): "
                           "write it in metres")
