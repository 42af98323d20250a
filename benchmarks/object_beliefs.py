"""How far the agent's beliefs of sizes and supports are from the world's, next to the old reading.

The agent's beliefs (``reasoning/object_beliefs.py``, the shipped MiniLM table) against the world's
vocabulary (``data/household.toml``: ``Category.size`` and ``Category.on``), which the reasoner and the
object map read directly before (the "old reading": the world's own numbers, so it agrees perfectly by
construction). Prints figures only.

- *Sizes*, over every category: Spearman rho of the believed largest side, footprint and height against
  the world's (largest of x, y, height; longest of x, y; height), the median factor between believed and
  world largest side, the share within a factor of 2, and the agreement on "small" (largest side at most
  ``ReasonerConfig.small_object_m``: the Planner visits a room for a small thing). The same rho over the
  categories no size anchor of ``scripts/build_object_beliefs.py`` names (name or synonym).
- *Supports*, over every (thing placed on a surface, other category) pair: AUC of the believed P(thing
  stands on it) (0 where the shipped table lists no such support; ties count half) at telling the world's
  supports (``Category.on``) from the rest; and the share of the world's supports among the agent's
  listed ones.
- *Home rooms*: the named room the Parser adds to a question's targets (the agent's commonsense) against
  the world's (``extra.room_name``).

Run: ``python benchmarks/object_beliefs.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.stats import rankdata, spearmanr

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

from build_object_beliefs import SIZE_ANCHORS

from coneqsa.catalog import CATEGORIES
from coneqsa.reasoning.commonsense import shipped_home_rooms
from coneqsa.reasoning.object_beliefs import ObjectBeliefs
from coneqsa.reasoning.symbolic import ReasonerConfig


def auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney, ties count half)."""
    pos = labels.astype(bool)
    n1, n0 = int(pos.sum()), int((~pos).sum())
    ranks = rankdata(scores)
    return float((ranks[pos].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def _world_sizes(names: list[str]) -> np.ndarray:
    """(names x 3): the world's largest side, footprint (longest of x, y) and height."""
    return np.array([(max(c.size), max(c.size[:2]), c.size[2]) for c in (CATEGORIES[n] for n in names)])


def _belief_sizes(beliefs: ObjectBeliefs, names: list[str]) -> np.ndarray:
    return np.array([(beliefs.largest(n, np.nan), beliefs.footprint(n, np.nan), beliefs.height(n, np.nan))
                     for n in names])


def _size_lines(label: str, world: np.ndarray, belief: np.ndarray, small_m: float) -> list[str]:
    rho = [spearmanr(world[:, j], belief[:, j]).statistic for j in range(3)]
    factor = np.exp(np.abs(np.log(belief[:, 0] / world[:, 0])))
    small_w, small_b = world[:, 0] <= small_m, belief[:, 0] <= small_m
    return [f"  {label:<34} rho largest {rho[0]:.3f}, footprint {rho[1]:.3f}, height {rho[2]:.3f}; "
            f"median factor {np.median(factor):.2f}, within 2x {np.mean(factor <= 2.0):.3f}; "
            f"'small' (<= {small_m:g} m) agrees {np.mean(small_w == small_b):.3f} "
            f"(world {int(small_w.sum())}, belief {int(small_b.sum())}, both {int((small_w & small_b).sum())})"]


def sizes_report(beliefs: ObjectBeliefs) -> list[str]:
    names = list(CATEGORIES)
    small_m = ReasonerConfig().small_object_m
    anchored = {a for a, _, _ in SIZE_ANCHORS}
    free = [n for n in names if not ({CATEGORIES[n].name, *CATEGORIES[n].synonyms} & anchored)]
    world, belief = _world_sizes(names), _belief_sizes(beliefs, names)
    keep = [names.index(n) for n in free]
    out = [f"sizes: {len(names)} categories ({len(free)} named by no size anchor)"]
    out += _size_lines("agent (MiniLM, shipped)", world, belief, small_m)
    out += _size_lines("agent, categories no anchor names", world[keep], belief[keep], small_m)
    out += _size_lines("old reading (the world's sizes)", world, world, small_m)
    return out


def supports_report(beliefs: ObjectBeliefs) -> list[str]:
    things = [n for n, c in CATEGORIES.items() if c.placement == "surface" and c.on]
    rows = [(t, s) for t in things for s in CATEGORIES if s != t]
    truth = np.array([s in CATEGORIES[t].on for t, s in rows])
    agent = np.array([beliefs.support(t, s) for t, s in rows])
    listed = sum(1 for t, s in rows if s in CATEGORIES[t].on and beliefs.support(t, s) > 0)
    old = truth.astype(float)
    return [f"supports: {len(things)} things placed on surfaces, {len(rows)} (thing, other category) pairs, "
            f"{int(truth.sum())} of them the world's supports",
            f"  agent (MiniLM, shipped)            AUC {auc(agent, truth):.3f}; world's supports listed by the "
            f"agent {listed} / {int(truth.sum())}; agent's listed supports {int((agent > 0).sum())}",
            f"  old reading (the world's 'on')     AUC {auc(old, truth):.3f}"]


def home_rooms_report() -> list[str]:
    world = {n: c.extra["room_name"] for n, c in CATEGORIES.items() if c.extra.get("room_name")}
    agent = dict(shipped_home_rooms())
    both = sorted(n for n in world if agent.get(n) == world[n])
    return [f"home rooms (a named room a thing implies): world {len(world)} {sorted(world)}, agent {len(agent)} "
            f"{sorted(agent)}, both {len(both)} {both}"]


def main() -> int:
    beliefs = ObjectBeliefs.default()
    for line in [*sizes_report(beliefs), *supports_report(beliefs), *home_rooms_report()]:
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
