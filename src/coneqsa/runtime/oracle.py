"""The ``oracle`` bounds' scheduler: urgency-weighted shortest job first, on ground truth.

It is the one scheduler allowed to read the scene and the annotations: the annotated urgency, and
the true positions of the objects (or rooms) a question is about, from which it estimates the steps
a question needs as the geodesic distance from the agent to its nearest target over the step length.
It declares ``reads_ground_truth``, so the registry hands it a ``GroundTruth`` and every method using
it is reported as a bound, never as a method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from coneqsa.dataset.schema import Scenario
from coneqsa.errors import DatasetError, Problem
from coneqsa.modules.scheduling import PooledQuestion, PoolView
from coneqsa.sim.navgrid import NavGrid
from coneqsa.types import Pose

__all__ = ["GroundTruth", "OracleScheduler"]


@dataclass(frozen=True)
class GroundTruth:
    """What a bound may read of its episode: the scenario with its annotations, the scene, and the
    environment (for the built-in simulator's free space); ``max_step_m`` is the body's reach."""

    scenario: Scenario
    scene: Any
    environment: Any
    max_step_m: float

    def navgrid(self, who: str) -> NavGrid:
        """The built-in scene's navigation grid; any other environment is refused, naming ``who``."""
        if not hasattr(self.environment, "navgrid_for"):
            raise DatasetError(f"{who} needs the built-in scene", [Problem(
                who, "environment", "the oracle reads the built-in scene's free space; run it with environment "
                "'builtin'")])
        return self.environment.navgrid_for(self.scene)


class OracleScheduler:
    """Urgency per estimated step, ready questions before pending ones (the pool's ``oracle``)."""

    Params: ClassVar[type | None] = None
    reads_ground_truth: ClassVar[bool] = True
    gate = True
    uses_costs = False
    order: Literal["score", "arrival"] = "score"

    def __init__(self, params: object, truth: GroundTruth) -> None:
        scenario, scene = truth.scenario, truth.scene
        self.navgrid, self.max_step_m = truth.navgrid(f"method using pool 'oracle' on {scenario.id}"), truth.max_step_m
        self.init = Pose(scenario.init_pose.x, scenario.init_pose.y, scenario.init_pose.yaw)
        self.urgency = {q.id: q.urgency for q in scenario.questions}
        objects = {o.id: o.position for o in scene.objects}
        rooms = {r.id: ((r.rect[0] + r.rect[2]) / 2, (r.rect[1] + r.rect[3]) / 2) for r in scene.rooms}
        self.targets: dict[str, list[tuple[float, float]]] = {}
        for q in scenario.questions:
            pts = [objects[i] for i in q.meta.get("object_ids", []) if i in objects]
            pts += [rooms[r] for r in q.meta.get("rooms", []) if r in rooms and not pts]
            self.targets[q.id] = pts

    def job_steps(self, qid: str, position: tuple[float, float]) -> float:
        """Estimated steps to reach the question's nearest target from ``position``."""
        pts = self.targets.get(qid) or []
        if not pts:
            return 1.0
        grid = self.navgrid
        px, py = position
        field = grid.distance_field(grid.nearest_free(px, py))
        best = math.inf
        for x, y in pts:
            r, c = grid.world_to_cell(*grid.nearest_free(x, y))
            if grid.in_grid(r, c):
                best = min(best, float(field[r, c]))
        if not math.isfinite(best):
            best = math.hypot(pts[0][0] - px, pts[0][1] - py)
        return 1.0 + best / self.max_step_m

    def score(self, q: PooledQuestion, position: tuple[float, float]) -> float:
        """Urgency per estimated step; a question waiting for a prerequisite comes after the ready ones."""
        u = max(self.urgency.get(q.qid, q.urgency), 0.01)
        return (u / self.job_steps(q.qid, position)) + (10.0 if q.status == "ready" else 0.0)

    def scores(self, view: PoolView) -> dict[str, float]:
        position = view.position if view.position is not None else (self.init.x, self.init.y)
        return {q.qid: self.score(q, position) for q in view.questions}
