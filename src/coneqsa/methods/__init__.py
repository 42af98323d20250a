"""Methods: what each module role runs, as one value (``MethodSpec``), found by name (docs/design.md §7).

``method(name)`` is a built-in or installed plugin's method, or a method file (a path ending in
``.toml``); ``resolve`` loads its implementations and checks their parameters. The seams a method fills
(the Protocols of each role and the data they see) are re-exported here for plugin authors:
docs/extending.md is their guide.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from coneqsa.methods.builtin import (
    BOUNDS,
    FLOORS,
    TABLE_I,
    TABLE_II,
    TABLE_II_PAPER,
    TEAM,
    TEAM_BOUNDS,
    builtin_methods,
    team_methods,
)
from coneqsa.methods.registry import (
    BUILTIN,
    ENTRY_POINT_GROUPS,
    Implementation,
    ImplementationError,
    Registry,
    ResolvedMethod,
)
from coneqsa.methods.spec import DEFAULTS, ROLES, AgentSettings, Component, MethodError, MethodSpec

#: The seams a plugin implements (its role's Protocol) and the data each sees, by the module defining them;
#: loaded when first asked for (PEP 562), so that ``import coneqsa.methods`` stays light.
SEAMS: dict[str, str] = {
    **dict.fromkeys(("Scheduler", "PoolView", "PooledQuestion", "PriorityScheduler", "FifoScheduler"),
                    "coneqsa.modules.scheduling"),
    **dict.fromkeys(("StopRule", "StopCase", "Progress", "ConfidenceStop"), "coneqsa.modules.stopping"),
    **dict.fromkeys(("AnswerRule", "AnswerCase", "BestChoice"), "coneqsa.modules.answering"),
    **dict.fromkeys(("SettleRule", "ThresholdSettle", "NoFinishing"), "coneqsa.modules.finishing"),
    **dict.fromkeys(("ExplorationPolicy", "ExplorationTarget", "Explorer"), "coneqsa.modules.exploration"),
    **dict.fromkeys(("Allocation", "AllocationView", "Candidate", "Decision", "RobotView", "AssignmentAllocation",
                     "NearestAllocation", "IndependentAllocation"), "coneqsa.modules.allocation"),
    **dict.fromkeys(("Assessment", "QuestionParser", "DependencyInferer", "Reasoner", "FrontierCandidate",
                     "ExplorationAdvice"), "coneqsa.reasoning.port"),
    "ParsedQuestion": "coneqsa.reasoning.parsing",
    **dict.fromkeys(("QuestionView", "EvidenceSnapshot", "TrackView", "FrontierView", "MapSummary"),
                    "coneqsa.protocol.evidence"),
    "GroundTruth": "coneqsa.runtime.oracle",
}

__all__ = ["BOUNDS", "BUILTIN", "DEFAULTS", "ENTRY_POINT_GROUPS", "FLOORS", "METHODS", "ROLES", "TABLE_I", "TABLE_II",
           "TABLE_II_PAPER", "TEAM", "TEAM_BOUNDS", "AgentSettings", "Component", "Implementation",
           "ImplementationError",
           "MethodError", "MethodLike", "MethodSpec", "Registry", "ResolvedMethod", "identical_by_construction",
           "is_method_file", "builtin_methods", "method", "method_names", "resolve", "team_methods", *sorted(SEAMS)]

#: The built-in methods by name (specs as written; ``resolve`` normalizes them): ``--methods all``. The team's
#: baselines (``team_methods``) are known by name too.
METHODS: dict[str, MethodSpec] = builtin_methods()

MethodLike = str | Path | MethodSpec | ResolvedMethod


def is_method_file(ref: str | Path) -> bool:
    """Whether a ``--methods`` entry names a method file rather than a method."""
    return str(ref).endswith(".toml")


def method(ref: str | Path, registry: Registry | None = None) -> MethodSpec:
    """The method ``ref`` names: a built-in or plugin method, or a method file (``*.toml``); an unknown
    name lists the known ones."""
    if is_method_file(ref):
        return MethodSpec.read(ref)
    return (registry or Registry.installed()).method(str(ref))


def resolve(ref: MethodLike, registry: Registry | None = None) -> ResolvedMethod:
    """``ref`` with every role loaded and its parameters checked (a ``MethodError`` lists every problem)."""
    if isinstance(ref, ResolvedMethod):
        return ref
    reg = registry or Registry.installed()
    spec = ref if isinstance(ref, MethodSpec) else method(ref, reg)
    where = str(ref) if isinstance(ref, str | Path) and is_method_file(ref) else None
    return reg.resolve(spec, where)


def method_names(registry: Registry | None = None) -> tuple[str, ...]:
    """Every known method: the built-in ones, then the installed plugins'."""
    return tuple((registry or Registry.installed()).methods())


def identical_by_construction(a: MethodLike, b: MethodLike) -> bool:
    """Whether ``a`` and ``b`` configure the same agent (only name and description differ): an ablation
    of a term whose weight is already 0 is ``b`` itself, so its numbers say nothing."""
    return resolve(a).same_agent(resolve(b))


def __getattr__(name: str) -> object:
    module = SEAMS.get(name)
    if module is None:
        raise AttributeError(f"module 'coneqsa.methods' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
