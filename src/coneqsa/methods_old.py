"""The methods of docs/design.md §7: baselines, ConEQsA, its ablations and an oracle, as plain configurations.

Every method is the same agent; a method only says whether memory is shared across questions,
whether the Finishing Module may answer from memory, how the pool orders questions and with which
priority weights. Exploration, stopping, answering and the step budget are shared (``AgentConfig``),
so comparisons are of scheduling and memory only.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

from coneqsa.errors import UnknownNameError
from coneqsa.modules.body import BodyConfig
from coneqsa.modules.exploration import ExplorationConfig
from coneqsa.modules.finishing import FinishingConfig
from coneqsa.modules.group_memory import GroupMemoryConfig
from coneqsa.modules.planner import PlannerConfig
from coneqsa.modules.priority import DEFAULT_WEIGHTS, PAPER_WEIGHTS, PriorityWeights
from coneqsa.modules.question_pool import PoolConfig
from coneqsa.modules.stopping import StoppingConfig

__all__ = ["FLOORS", "METHODS", "TABLE_I", "TABLE_II", "TABLE_II_PAPER", "AgentConfig", "MethodConfig",
           "identical_by_construction", "method", "method_names"]


@dataclass(frozen=True, slots=True)
class AgentConfig:
    """What every method shares, composed from the settings beside each module: exploration
    (``modules/exploration.py``), the Finishing and Stopping Modules' thresholds, Group Memory's
    retrieval and the body's step (``modules/body.py``)."""

    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    tau_direct: float = 0.8
    stopping: StoppingConfig = field(default_factory=StoppingConfig)
    memory: GroupMemoryConfig = field(default_factory=GroupMemoryConfig)
    body: BodyConfig = field(default_factory=BodyConfig)

    @property
    def max_step_m(self) -> float:
        return self.body.max_step_m


@dataclass(frozen=True, slots=True)
class MethodConfig:
    """A named method. ``oracle`` methods may read ground truth and are reported as bounds only.

    ``perception``: the annotator profile it always uses ("realistic", "clean", "perfect"), "none" for
    an annotator that sees nothing, or None for the run's profile. ``commonsense``: whether the reasoner
    knows where things usually are (off: every room equally likely). ``preempt``: False runs each selected
    question to its answer even under priority scheduling (the authors' code).
    """

    name: str
    description: str
    shared_memory: bool = True
    finishing: bool = True
    scheduling: Literal["priority", "fifo"] = "priority"
    weights: PriorityWeights = DEFAULT_WEIGHTS
    preempt_margin: float = 0.25
    preempt: bool = True
    min_one_step: bool = False
    oracle: bool = False
    perception: str | None = None
    commonsense: bool = True
    agent: AgentConfig = field(default_factory=AgentConfig)

    def perception_profile(self, run_profile: str) -> str:
        """The profile this method runs with when the run asks for ``run_profile``."""
        return self.perception or run_profile

    @property
    def preemptive(self) -> bool:
        return self.scheduling == "priority" and self.preempt

    def planner(self) -> PlannerConfig:
        return PlannerConfig(shared_memory=self.shared_memory, preemptive=self.preemptive,
                             preempt_margin=self.preempt_margin, min_one_step=self.min_one_step,
                             exploration=self.agent.exploration)

    def pool(self) -> PoolConfig:
        return PoolConfig(weights=self.weights, fifo=self.scheduling == "fifo")

    def finishing_config(self) -> FinishingConfig:
        return FinishingConfig(enabled=self.finishing, tau_direct=self.agent.tau_direct)


def _ablation(term: str, weights: PriorityWeights = DEFAULT_WEIGHTS, suffix: str = "") -> MethodConfig:
    which = "the paper's weights (1, 1, 1, 3)" if suffix else "the tuned weights"
    return MethodConfig(
        name=f"wo-{term}{suffix}",
        description=f"ConEQsA with {which} and the {term} term of the priority switched off (w = 0)",
        weights=weights.without(term),
    )


_ALL: tuple[MethodConfig, ...] = (
    MethodConfig(
        name="coneqsa",
        description="shared Group Memory, Finishing Module, preemptive priority with all four terms (tuned) and"
                    " our cost term",
    ),
    MethodConfig(
        name="explore-eqa",
        description="sequential FIFO; each question starts with empty memory; no Finishing Module",
        shared_memory=False,
        finishing=False,
        scheduling="fifo",
        min_one_step=True,
    ),
    MethodConfig(
        name="memory-eqa",
        description="sequential FIFO over a shared memory; no Finishing Module (explores at least one step)",
        finishing=False,
        scheduling="fifo",
        min_one_step=True,
    ),
    MethodConfig(
        name="wo-priority",
        description="ConEQsA with FIFO scheduling instead of the priority score",
        scheduling="fifo",
    ),
    _ablation("urgency"),
    _ablation("scope"),
    _ablation("reward"),
    _ablation("dependency"),
    _ablation("cost"),
    MethodConfig(
        name="coneqsa-paper-weights",
        description="ConEQsA with the paper's weights (1, 1, 1, 3) instead of the tuned ones",
        weights=PAPER_WEIGHTS,
    ),
    _ablation("urgency", PAPER_WEIGHTS, "-paper"),
    _ablation("scope", PAPER_WEIGHTS, "-paper"),
    _ablation("reward", PAPER_WEIGHTS, "-paper"),
    _ablation("dependency", PAPER_WEIGHTS, "-paper"),
    MethodConfig(
        name="coneqsa-reference",
        description="what the authors' code runs: memory cleared for every question, no preemption, 1/1/1/3",
        shared_memory=False,
        preempt=False,
        weights=PAPER_WEIGHTS,
    ),
    MethodConfig(
        name="oracle",
        description="bound, not a method: perfect perception, true urgency, urgency-weighted shortest job first",
        oracle=True,
        perception="perfect",
    ),
    MethodConfig(
        name="oracle-scheduler",
        description="bound on scheduling alone: true urgency and true costs, with the run's perception",
        oracle=True,
    ),
    MethodConfig(
        name="blind",
        description="floor: the annotator sees nothing and the reasoner knows nothing of homes (chance)",
        perception="none",
        commonsense=False,
    ),
    MethodConfig(
        name="prior-only",
        description="floor: the annotator sees nothing; answers are commonsense guesses",
        perception="none",
    ),
)

METHODS: dict[str, MethodConfig] = {m.name: m for m in _ALL}
TABLE_I: tuple[str, ...] = ("coneqsa", "explore-eqa", "memory-eqa")
#: The ablations; the first name of each is the full method the others are compared with (paired bootstrap).
TABLE_II: tuple[str, ...] = ("coneqsa", "wo-priority", "wo-urgency", "wo-scope", "wo-reward", "wo-dependency",
                             "wo-cost")
TABLE_II_PAPER: tuple[str, ...] = ("coneqsa-paper-weights", "wo-priority", "wo-urgency-paper", "wo-scope-paper",
                                   "wo-reward-paper", "wo-dependency-paper", "coneqsa-reference")
#: Bounds, not methods: they read ground truth. ``oracle-scheduler`` sees as coneqsa does, so the two
#: differ only in how questions are ordered; ``oracle`` also perceives perfectly.
BOUNDS: tuple[str, ...] = ("oracle", "oracle-scheduler")
#: Floor methods, reported under the tables: what answering without perception scores.
FLOORS: tuple[str, ...] = ("blind", "prior-only")


def method(name: str, **overrides: object) -> MethodConfig:
    """The method called ``name``, optionally with fields replaced; an unknown name lists the known ones."""
    try:
        m = METHODS[name]
    except KeyError:
        raise UnknownNameError("method", name, METHODS) from None
    return replace(m, **overrides) if overrides else m  # type: ignore[arg-type]


def same_agent(a: MethodConfig, b: MethodConfig) -> bool:
    """Whether ``a`` and ``b`` configure the same agent: only their name and description differ."""
    return replace(a, name=b.name, description=b.description) == b


def identical_by_construction(a: str, b: str) -> bool:
    """Whether methods ``a`` and ``b`` configure the same agent (only name and description differ): an
    ablation of a term whose weight is already 0 is ``b`` itself, so its numbers say nothing."""
    return same_agent(method(a), method(b))


def method_names() -> tuple[str, ...]:
    return tuple(METHODS)
