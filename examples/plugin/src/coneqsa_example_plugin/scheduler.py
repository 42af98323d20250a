"""Cheapest question first; an urgent question (by the Parser's estimate) overrides.

The Question Pool hands a scheduler its ``PoolView``: the active questions as the agent understood them
(never the annotation) and, because ``uses_costs`` is set, each question's expected exploration in step
budgets, estimated from the agent's own map. Higher scores go first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

from coneqsa.methods import PoolView


@dataclass(frozen=True)
class CheapestFirstParams:
    """``urgent``: an estimated urgency at or above it goes before every other question; ``override``: how
    far ahead (in step budgets) an urgent question is put."""

    urgent: float = 0.8
    override: float = 100.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.urgent <= 1.0:
            raise ValueError(f"urgent must be in [0, 1], got {self.urgent!r}")
        if not (math.isfinite(self.override) and self.override >= 0):
            raise ValueError(f"override must be a finite number >= 0, got {self.override!r}")


class CheapestFirst:
    """score = override * [urgency >= urgent] - expected cost; ties go to the earlier arrival."""

    Params: ClassVar[type] = CheapestFirstParams
    gate = True  # a question waiting for another's answer is not selected before it
    uses_costs = True  # the pool estimates costs and re-scores after every step
    order: Literal["score", "arrival"] = "score"

    def __init__(self, params: CheapestFirstParams) -> None:
        self.params = params

    def scores(self, view: PoolView) -> dict[str, float]:
        p = self.params
        return {q.qid: (p.override if q.urgency >= p.urgent else 0.0) - view.costs.get(q.qid, 0.0)
                for q in view.questions}
