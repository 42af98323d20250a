"""The built-in methods of docs/design.md §7: baselines, ConEQsA, its ablations, bounds and floors, as specs.

Every method is the same agent with other implementations or parameters in some roles; comparisons are
of scheduling and memory only. Each is a ``MethodSpec`` exactly as a method file would say it
(``coneqsa methods show NAME --toml`` prints it normalized, every parameter written out).
"""

from __future__ import annotations

from typing import Any, Final

from coneqsa.methods.spec import MethodSpec

__all__ = ["BOUNDS", "FLOORS", "TABLE_I", "TABLE_II", "TABLE_II_PAPER", "TEAM", "TEAM_BOUNDS", "builtin_methods",
           "known_methods", "team_methods"]

#: (w_u, w_s, w_r, w_d, w_c) of the authors' configs (``modules/priority.py:PAPER_WEIGHTS``).
_PAPER: Final[dict[str, float]] = {"w_u": 1.0, "w_s": 1.0, "w_r": 1.0, "w_d": 3.0, "w_c": 0.0}
_TERMS: Final[tuple[str, ...]] = ("urgency", "scope", "reward", "dependency")
_SEQUENTIAL: Final[dict[str, Any]] = {"pool": {"use": "fifo"}, "finishing": {"use": "off"}}


def _spec(name: str, description: str, **roles: Any) -> MethodSpec:
    return MethodSpec.model_validate({"name": name, "description": description, **roles})


def _ablation(term: str, *, paper: bool = False) -> MethodSpec:
    which = "the paper's weights (1, 1, 1, 3)" if paper else "the tuned weights"
    weights = {**(_PAPER if paper else {}), f"w_{term[0]}": 0.0}
    return _spec(f"wo-{term}{'-paper' if paper else ''}",
                 f"ConEQsA with {which} and the {term} term of the priority switched off (w = 0)",
                 pool={"use": "priority", **weights})


def _all() -> tuple[MethodSpec, ...]:
    return (
        _spec("coneqsa", "shared Group Memory, Finishing Module, preemptive priority with all four terms (tuned) and"
                         " our cost term"),
        _spec("explore-eqa", "sequential FIFO; each question starts with empty memory; no Finishing Module",
              **_SEQUENTIAL, planner={"use": "frontier", "shared_memory": False, "min_one_step": True,
                                      "preempt": False}),
        _spec("memory-eqa", "sequential FIFO over a shared memory; no Finishing Module (explores at least one step)",
              **_SEQUENTIAL, planner={"use": "frontier", "min_one_step": True, "preempt": False}),
        _spec("wo-priority", "ConEQsA with FIFO scheduling instead of the priority score",
              pool={"use": "fifo"}, planner={"use": "frontier", "preempt": False}),
        *(_ablation(t) for t in (*_TERMS, "cost")),
        _spec("coneqsa-paper-weights", "ConEQsA with the paper's weights (1, 1, 1, 3) instead of the tuned ones",
              pool={"use": "priority", **_PAPER}),
        *(_ablation(t, paper=True) for t in _TERMS),
        _spec("coneqsa-reference", "what the authors' code runs: memory cleared for every question, no preemption, "
                                   "1/1/1/3",
              pool={"use": "priority", **_PAPER}, planner={"use": "frontier", "shared_memory": False,
                                                           "preempt": False}),
        _spec("oracle", "bound, not a method: perfect perception, true urgency, urgency-weighted shortest job first",
              pool={"use": "oracle"}, agent={"perception": "perfect"}),
        _spec("oracle-scheduler", "bound on scheduling alone: true urgency and true costs, with the run's perception",
              pool={"use": "oracle"}),
        _spec("coneqsa-world-priors", "bound on commonsense: coneqsa given the world's catalog room priors instead "
                                      "of its own belief",
              agent={"commonsense": "world"}),
        _spec("blind", "floor: the annotator sees nothing and the reasoner knows nothing of homes (chance)",
              agent={"perception": "none", "commonsense": False}),
        _spec("prior-only", "floor: the annotator sees nothing; answers are commonsense guesses",
              agent={"perception": "none"}),
    )


def builtin_methods() -> dict[str, MethodSpec]:
    """The built-in methods by name, in the order of the tables (``--methods all``)."""
    return {m.name: m for m in _all()}


def team_methods() -> dict[str, MethodSpec]:
    """The team's baselines and bound: ``coneqsa`` with another allocation (each is ``coneqsa`` itself for a
    single robot, which asks no allocation). Not in ``--methods all``: a team bench names them."""
    return {m.name: m for m in (
        _spec("team-nearest", "team baseline: shared memory without allocation, each next question of the pool to "
                              "the nearest free robot", allocation={"use": "nearest"}),
        _spec("team-independent", "team baseline: independent robots, each with its own memory, map and pool, the "
                                  "questions dealt round-robin", allocation={"use": "independent"}),
        _spec("team-oracle", "bound, not a method: the allocation weighs annotated urgency by true geodesic steps",
              allocation={"use": "oracle"}),
    )}


def known_methods() -> dict[str, MethodSpec]:
    """Every built-in method a name may give: ``builtin_methods`` and ``team_methods``."""
    return {**builtin_methods(), **team_methods()}


TABLE_I: Final[tuple[str, ...]] = ("coneqsa", "explore-eqa", "memory-eqa")
#: The ablations; the first name of each is the full method the others are compared with (paired bootstrap).
TABLE_II: Final[tuple[str, ...]] = ("coneqsa", "wo-priority", "wo-urgency", "wo-scope", "wo-reward", "wo-dependency",
                                    "wo-cost")
TABLE_II_PAPER: Final[tuple[str, ...]] = ("coneqsa-paper-weights", "wo-priority", "wo-urgency-paper", "wo-scope-paper",
                                          "wo-reward-paper", "wo-dependency-paper", "coneqsa-reference")
#: Bounds, not methods: they read ground truth. ``oracle-scheduler`` sees as coneqsa does, so the two
#: differ only in how questions are ordered; ``oracle`` also perceives perfectly. ``coneqsa-world-priors``
#: is coneqsa reasoning with the world's room priors: what the agent's own commonsense costs.
BOUNDS: Final[tuple[str, ...]] = ("oracle", "oracle-scheduler", "coneqsa-world-priors")
#: Floor methods, reported under the tables: what answering without perception scores.
FLOORS: Final[tuple[str, ...]] = ("blind", "prior-only")
#: The team table's methods (``coneqsa bench --agents``), full method first: what each allocation gives.
TEAM: Final[tuple[str, ...]] = ("coneqsa", "team-nearest", "team-independent")
#: The team's bound: the allocation on ground truth.
TEAM_BOUNDS: Final[tuple[str, ...]] = ("team-oracle",)
