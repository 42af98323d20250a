"""Choose the priority weights on a validation split (the paper: "selected once on a validation split").

A small grid over (w_u, w_s, w_r) with the readiness gate on (w_d = 1); the objective is
NUWL + NS of the ``coneqsa`` method, lower is better, ties broken by the grid order. The test split
is never used here, and the shipped defaults in ``coneqsa.modules.priority`` are this command's output.
``best_method`` makes the winner a method (``coneqsa`` with those weights), which ``coneqsa tune
--write-method FILE`` writes as a method file for ``bench`` and ``run``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import MethodLike, MethodSpec, resolve
from coneqsa.metrics import summarize

__all__ = ["COST_GRID", "GRID", "best_method", "tune_cost_weight", "tune_weights"]

GRID: dict[str, tuple[float, ...]] = {
    "w_u": (0.5, 1.0, 2.0),
    "w_s": (0.0, 0.3, 0.6),
    "w_r": (0.0, 0.3, 0.6),
}


def tune_weights(*, split: str = "val", n_scenes: int = 40, seed: int = 0, workers: int = 1,
                 on_candidate: Callable[[str], None] | None = None, base: MethodLike = "coneqsa",
                 ) -> tuple[tuple[float, float, float, float], list[str]]:
    """The best (w_u, w_s, w_r, w_d) of ``base``'s pool on the split, and a ranked text table of every
    candidate. ``on_candidate`` receives one line per candidate as it is scored (progress)."""
    from coneqsa.bench import runner

    if split == "test":
        raise ValueError("the test split is never used to choose weights")
    ds = generate_dataset(split=split, n_scenes=n_scenes, seed=seed)
    scored = []
    combos = list(itertools.product(GRID["w_u"], GRID["w_s"], GRID["w_r"]))
    for n, (wu, ws, wr) in enumerate(combos):
        candidate = _base(base).renamed(f"tune-{n}").with_component("pool", w_u=wu, w_s=ws, w_r=wr, w_d=1.0)
        run = runner.run_episodes(ds, [candidate], workers=workers, seed=seed)
        res = [r for e in run.episodes for r in e.question_results()]
        s = summarize(res)
        scored.append((s.nuwl + s.ns, n, (wu, ws, wr, 1.0), s))
        if on_candidate is not None:
            on_candidate(f"w=({wu}, {ws}, {wr}, 1.0): NUWL {s.nuwl:.3f} NS {s.ns:.3f} Acc {s.acc:.3f}")
    scored.sort(key=lambda r: (r[0], r[1]))
    table = [f"{obj:.4f}  w={w}  nuwl={s.nuwl:.3f} ns={s.ns:.3f} acc={s.acc:.3f}" for obj, _, w, s in scored]
    return scored[0][2], table


#: Candidates for the cost weight w_c (ours, beyond the paper), tried with the four tuned weights fixed.
COST_GRID: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0)


def tune_cost_weight(*, split: str = "val", n_scenes: int = 40, seed: int = 0, workers: int = 1,
                     on_candidate: Callable[[str], None] | None = None,
                     base: MethodLike = "coneqsa") -> tuple[float, list[str]]:
    """The best w_c of ``COST_GRID`` on the split (objective NUWL-exact + NS of ``coneqsa``, lower is better,
    ties to the smaller weight), and a ranked text table. Never the test split."""
    from coneqsa.bench import runner

    if split == "test":
        raise ValueError("the test split is never used to choose weights")
    ds = generate_dataset(split=split, n_scenes=n_scenes, seed=seed)
    scored = []
    for wc in COST_GRID:
        candidate = _base(base).renamed(f"tune-c{wc}").with_component("pool", w_c=wc)
        run = runner.run_episodes(ds, [candidate], workers=workers, seed=seed)
        s = summarize([r for e in run.episodes for r in e.question_results()])
        scored.append((s.nuwl_exact + s.ns, wc, s))
        if on_candidate is not None:
            on_candidate(f"w_c={wc}: NUWL-exact {s.nuwl_exact:.3f} NS {s.ns:.3f} Acc {s.acc:.3f}")
    scored.sort(key=lambda r: (r[0], r[1]))
    table = [f"{obj:.4f}  w_c={wc}  nuwl_exact={s.nuwl_exact:.3f} ns={s.ns:.3f} acc={s.acc:.3f}"
             for obj, wc, s in scored]
    return scored[0][1], table


def best_method(weights: dict[str, float], split: str, base: MethodLike = "coneqsa") -> MethodSpec:
    """``base`` with the tuned ``weights`` (any of w_u, w_s, w_r, w_d, w_c) as a method of its own,
    ``<base>-tuned``."""
    chosen = ", ".join(f"{k} = {v}" for k, v in weights.items())
    spec = _base(base)
    return spec.renamed(f"{spec.name}-tuned", f"{spec.name} with the weights tuned on the {split} split ({chosen})"
                        ).with_component("pool", **weights)


def _base(base: MethodLike) -> MethodSpec:
    """The spec whose pool weights are tuned: a name, a method file, or a spec (its pool must take w_u ...)."""
    return resolve(base).spec
