"""How far the agent's commonsense is from the world's room priors, and how well each predicts the test houses.

Three beliefs of "a room of type R holds at least one T" are compared: the agent's (the shipped MiniLM
table, ``Commonsense.default()``), the old hand-written table (``benchmarks/handwritten_commonsense.py``,
which was in effect the catalog rewritten) and the world's own catalog priors (``Category.rooms``, a
child's item at ``SceneGenConfig.p_child_item`` in the child's bedroom). Prints figures only.

- *Agreement* over every category x room type pair (a bare type takes the highest of its named rooms, as
  ``Commonsense.room_prior`` does): Pearson r and Spearman rho against the world's priors.
- *Support*: of the world's non-zero pairs, how many a belief rates above its unlisted level; and how many
  pairs it rates at least ``--high`` where the world never puts the thing.
- *AUC at predicting the houses*: every (category, room) of every house of the default test split (seed 0),
  positive when the room holds at least one; scored by each belief at the room's name, by the catalog
  priors and by the house's own redrawn priors (``sim.placement.house_priors``, replayed from the house's
  seed), which bounds what any table of priors can do before the displacement of portable things.
- ``--bench N``: what the gap costs, ``coneqsa bench --scenes N`` of coneqsa (its own belief) against
  ``coneqsa-world-priors`` (the world's priors: a bound) and the prior-only floor.

Run: ``python benchmarks/prior_agreement.py [--scenes 40] [--high 0.3] [--bench 5]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.stats import pearsonr, rankdata, spearmanr

sys.path.insert(0, str(Path(__file__).resolve().parent))

from coneqsa.catalog import CATEGORIES, ROOM_TYPES
from coneqsa.dataset.generator import generate_dataset
from coneqsa.reasoning.commonsense import Commonsense
from coneqsa.runtime.world_priors import world_commonsense, world_table
from coneqsa.sim.layout import layout, plan_rooms
from coneqsa.sim.placement import house_priors
from coneqsa.sim.scenegen_config import SceneGenConfig
from coneqsa.sim.spec import SceneSpec
from handwritten_commonsense import handwritten


def auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney, ties count half)."""
    pos = labels.astype(bool)
    n1, n0 = int(pos.sum()), int((~pos).sum())
    ranks = rankdata(scores)
    return float((ranks[pos].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def type_pairs(cs: Commonsense) -> np.ndarray:
    return np.array([cs.room_prior(c, r) for c in CATEGORIES for r in ROOM_TYPES])


def world_pairs() -> np.ndarray:
    """The catalog's prior of each category x room type (a bare type: the highest of its named rooms)."""
    table = world_table()
    return np.array([max([p for room, p in table[c].items() if r in room], default=0.0)
                     for c in CATEGORIES for r in ROOM_TYPES])


def redrawn_priors(scene: SceneSpec, cfg: SceneGenConfig) -> dict[str, dict[str, float]] | None:
    """The house's own priors, replayed from its seed (None when the replay does not give its rooms)."""
    rng = np.random.default_rng(scene.seed)
    rooms, _ = layout(rng, cfg, plan_rooms(rng, cfg))
    if [(r.id, r.name) for r in rooms] != [(r.id, r.name) for r in scene.rooms]:
        return None
    return house_priors(rng, cfg)


def house_rows(n_scenes: int, beliefs: dict[str, Commonsense]) -> tuple[dict[str, np.ndarray], np.ndarray, int]:
    """Scores of every (category, room) of the test houses by each source, the labels, houses replayed."""
    cfg = SceneGenConfig()
    ds = generate_dataset(split="test", n_scenes=n_scenes, seed=0)
    houses = {sc.scene.id: sc.scene for sc in ds.scenarios if isinstance(sc.scene, SceneSpec)}
    cols: dict[str, list[float]] = {name: [] for name in (*beliefs, "world catalog", "house's own")}
    labels: list[int] = []
    replayed = 0
    for scene in houses.values():
        own = redrawn_priors(scene, cfg)
        replayed += own is not None
        held = {(o.category, o.room) for o in scene.objects}
        for room in scene.rooms:
            for name, cat in CATEGORIES.items():
                child = cat.extra.get("room_name") == room.name
                world = cfg.p_child_item if child else cat.rooms.get(room.type, 0.0)
                for b, cs in beliefs.items():
                    cols[b].append(cs.room_prior(name, room.name))
                cols["world catalog"].append(world)
                cols["house's own"].append(np.nan if own is None else
                                           cfg.p_child_item if child else own[name].get(room.type, 0.0))
                labels.append(int((name, room.id) in held))
    return {k: np.array(v) for k, v in cols.items()}, np.array(labels), replayed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=40, help="houses of the default test split (seed 0)")
    ap.add_argument("--high", type=float, default=0.3, help="a belief 'rates a pair high' from this chance")
    ap.add_argument("--bench", type=int, default=0, help="also run coneqsa bench on this many scenes")
    args = ap.parse_args()

    beliefs = {"agent (MiniLM)": Commonsense.default(), "old hand-written": handwritten()}
    world = world_pairs()
    print(f"{len(CATEGORIES)} categories x {len(ROOM_TYPES)} room types; the world has {int((world > 0).sum())} "
          f"non-zero pairs")
    print(f"{'belief':<20} {'pearson r':>9} {'spearman':>9} {'support':>9} {'high@0':>7}")
    for name, cs in {**beliefs, "world (bound)": world_commonsense()}.items():
        a = type_pairs(cs)
        r, rho = pearsonr(a, world)[0], spearmanr(a, world)[0]
        support = int(((world > 0) & (a > cs.unlisted)).sum())
        high0 = int(((world == 0) & (a >= args.high)).sum())
        print(f"{name:<20} {r:9.3f} {rho:9.3f} {support:5d}/{int((world > 0).sum()):<3d} {high0:7d}")
    print(f"support: world non-zero pairs rated above the belief's unlisted level; high@0: pairs rated >= "
          f"{args.high} that the world never draws")

    cols, labels, replayed = house_rows(args.scenes, beliefs)
    print(f"\nAUC at predicting the contents of {args.scenes} test houses ({len(labels)} category x room pairs, "
          f"{int(labels.sum())} held; {replayed} houses' own priors replayed)")
    for name, scores in cols.items():
        ok = ~np.isnan(scores)
        print(f"  {name:<20} {auc(scores[ok], labels[ok]):.3f}")

    if args.bench:
        import coneqsa.cli as cli

        out = Path(tempfile.mkdtemp(prefix="prior-agreement-"))
        print(f"\nconeqsa bench --scenes {args.bench} (out: {out})")
        cli.main(["bench", "--scenes", str(args.bench), "--methods", "coneqsa,coneqsa-world-priors,prior-only",
                  "--out", str(out), "--force"])


if __name__ == "__main__":
    main()
