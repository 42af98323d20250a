"""Procedural single-floor houses for the built-in simulator, written as scene specs.

``generate_scene(seed)`` draws everything from ``numpy.random.default_rng(seed)``, so a seed names a
house. The work is done in three parts: the rooms and doors (``coneqsa.sim.layout``), what each room
holds (``coneqsa.sim.placement``: a per-house perturbation of the catalog's room priors, with a share
of portable objects left in other rooms) and where each object goes in its room
(``coneqsa.sim.furnish``). All lengths are rounded to centimetres (room edges to decimetres) so that
``dump_scene`` round-trips byte for byte. The floor and a wall of every room are things too (a
slab over the floor, a thin slab over the longest stretch of plain wall) so that the camera sees them.
"""

from __future__ import annotations

import numpy as np

from coneqsa.catalog import Vocabulary
from coneqsa.sim.furnish import Furnisher
from coneqsa.sim.layout import layout, plan_rooms
from coneqsa.sim.placement import house_inventories
from coneqsa.sim.scenegen_config import SceneGenConfig
from coneqsa.sim.spec import ObjectSpec, SceneSpec

__all__ = ["SceneGenConfig", "generate_scene"]


def generate_scene(seed: int, *, scene_id: str | None = None, config: SceneGenConfig | None = None,
                   vocabulary: Vocabulary | None = None) -> SceneSpec:
    """The house of ``seed``: the same seed, config (default ``SceneGenConfig()``) and vocabulary (default the
    built-in one) give the same spec. A category a user's vocabulary adds changes nothing in a house it
    does not enter: what a room holds is drawn per category (``coneqsa.sim.placement``)."""
    config = config if config is not None else SceneGenConfig()
    rng = np.random.default_rng(seed)
    plan = plan_rooms(rng, config)
    rooms, doors = layout(rng, config, plan)
    bounds = (min(r.rect[0] for r in rooms), min(r.rect[1] for r in rooms),
              max(r.rect[2] for r in rooms), max(r.rect[3] for r in rooms))
    inventories = house_inventories(rng, seed, config, rooms, vocabulary)
    counters: dict[str, int] = {}
    objects: list[ObjectSpec] = []
    for room, inventory in zip(rooms, inventories, strict=True):
        room_doors = [d for d in doors if room.id in d.rooms]
        objects.extend(Furnisher(rng, config, room, room_doors, bounds, counters, inventory,
                                 vocabulary).furnish())
    return SceneSpec(id=scene_id or f"house-{seed}", seed=seed, wall_height=config.wall_height,
                     wall_thickness=config.wall_thickness, rooms=tuple(rooms), doors=tuple(doors),
                     objects=tuple(objects))
