"""The ``team-oracle`` bound's allocation: the team's linear assignment on ground truth.

It weighs each question by its annotated urgency and each robot's cost by the true geodesic steps from
where it stands to the question's nearest target (``OracleScheduler.job_steps``), and solves the same
assignment as ``assignment`` (``modules/allocation.py``). It declares ``reads_ground_truth``: a method
using it is a bound, never a method.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from scipy.optimize import linear_sum_assignment

from coneqsa.modules.allocation import AllocationView, Decision, smith_value
from coneqsa.runtime.oracle import GroundTruth, OracleScheduler

__all__ = ["OracleAllocation"]


class OracleAllocation:
    """Annotated urgency per true step (Smith's rule), assigned over the standing robots; a robot keeps its
    question unless another is worth the preemption margin more (as ``assignment``)."""

    Params: ClassVar[type | None] = None
    reads_ground_truth: ClassVar[bool] = True

    def __init__(self, params: object, truth: GroundTruth) -> None:
        self._jobs = OracleScheduler(None, truth)

    def allocate(self, view: AllocationView) -> Decision:
        robots, qs = list(view.robots), list(view.questions)
        keep = not view.preempt or view.fifo
        fixed = {r.robot: r.current for r in robots if keep and r.current is not None}
        held = set(fixed.values())
        free = [r for r in robots if r.robot not in fixed]
        open_ = [q for q in qs if q.qid not in held]
        if view.fifo:
            open_ = open_[:len(free)]
        out: dict[int, str] = dict(fixed)  # type: ignore[arg-type]
        why = {r: f"keeps {q}" for r, q in fixed.items()}
        if not free or not open_:
            return Decision(out, why)
        value = np.empty((len(free), len(open_)))
        steps = np.empty_like(value)
        for i, r in enumerate(free):
            for j, q in enumerate(open_):
                steps[i, j] = self._jobs.job_steps(q.qid, r.position)
                u = max(self._jobs.urgency.get(q.qid, 0.0), 0.01)
                value[i, j] = -steps[i, j] if view.fifo else smith_value(u, steps[i, j])
                if r.current == q.qid and not view.fifo:
                    value[i, j] *= math.exp(view.margin)
        rows, cols = linear_sum_assignment(value, maximize=True)
        for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
            r, q = free[i], open_[j]
            out[r.robot] = q.qid
            u = self._jobs.urgency.get(q.qid, 0.0)
            why[r.robot] = f"{q.qid}: true urgency {u:.2f}, {steps[i, j]:.1f} true steps"
        return Decision(out, why)
