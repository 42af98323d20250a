"""The world's room priors as a commonsense table: for the ``coneqsa-world-priors`` bound only.

The house generator draws every house around the catalog's room priors (``Category.rooms``; a child's
item in a child's bedroom at ``SceneGenConfig.p_child_item``). An agent handed that table knows where
the world put things on average, which no agent can know: a method whose ``agent.commonsense`` is
``"world"`` is therefore a bound (``ResolvedMethod.bound``), reported apart, like ``oracle``. It measures
what the gap between the agent's own belief (``reasoning/commonsense.py``) and the world's costs.
Nothing else may build this table.
"""

from __future__ import annotations

from coneqsa.catalog import CATEGORIES
from coneqsa.reasoning.commonsense import UNLISTED, Commonsense
from coneqsa.sim.scenegen_config import SceneGenConfig

__all__ = ["world_commonsense", "world_table"]


def world_table(config: SceneGenConfig | None = None) -> dict[str, dict[str, float]]:
    """thing -> room type (or a child's room's name) -> the catalog's chance of at least one there."""
    cfg = config if config is not None else SceneGenConfig()
    out: dict[str, dict[str, float]] = {}
    for name, cat in CATEGORIES.items():
        row = {room: float(p) for room, p in cat.rooms.items() if p > 0}
        named = cat.extra.get("room_name")
        if named:
            row[named] = float(cfg.p_child_item)
        out[name] = row
    return out


def world_commonsense() -> Commonsense:
    """The world's priors as the reasoner's table (rooms it never draws a thing in: the unlisted level,
    since displaced things turn up anywhere)."""
    return Commonsense.from_table(world_table(), unlisted=UNLISTED)
