"""The sweep of a mapped room before an existence or counting answer (``Explorer._sweep``).

A mapped room with no frontier left is not a room looked at: a small thing is seen only from nearby. The
sweep walks into the part of the room no view was taken near, a bounded number of steps, and only for
the kinds whose answer rests on not having seen something.
"""

from __future__ import annotations

import math

import numpy as np

from coneqsa.modules.exploration import ExplorationConfig, Explorer
from coneqsa.protocol.evidence import EvidenceSnapshot, MapSummary, QuestionView
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.types import Pose

RES = 0.1


class _Map:
    """The part of ``AgentMap`` the sweep reads: a 6 x 4 m kitchen at the origin, and the view cells."""

    resolution = RES

    def __init__(self, views: list[tuple[float, float]]) -> None:
        self.mask = np.zeros((100, 100), dtype=bool)
        self.mask[:60, :40] = True
        self.views = np.array([(round(x / RES), round(y / RES)) for x, y in views], dtype=np.int64).reshape(-1, 2)

    def rooms_seen(self) -> set[str]:
        return {"kitchen"}

    def room_mask(self, labels: tuple[str, ...]) -> np.ndarray | None:
        return self.mask if "kitchen" in labels else None

    def view_cells(self) -> np.ndarray:
        return self.views

    def cell_to_world(self, ix: int, iy: int) -> tuple[float, float]:
        return (ix + 0.5) * RES, (iy + 0.5) * RES


def _q(kind: str = "existence") -> QuestionView:
    return QuestionView(qid="q1", text="Is there a cup in the kitchen?", choices=("Yes", "No", "-", "-"), kind=kind,
                        object="cup", room="kitchen", room_type="kitchen", targets=("cup",))


SEEN = EvidenceSnapshot(qid="q1", memory_version=1, views_per_room={"kitchen": 4},
                        map=MapSummary(rooms_seen=("kitchen",)))


def test_the_sweep_walks_into_the_part_of_the_room_no_view_was_near():
    amap = _Map([(0.5, 0.5), (1.0, 0.8)])  # views in one corner only
    target = Explorer()._sweep(_q(), Pose(0.5, 0.5), amap, SEEN)
    assert target is not None and target.reason == "sweep kitchen"
    x, y = target.pose.x, target.pose.y
    assert 0 <= x <= 6.0 and 0 <= y <= 4.0  # inside the room
    reach = ExplorationConfig().sweep_radius_m
    assert min(math.hypot(x - vx, y - vy) for vx, vy in ((0.5, 0.5), (1.0, 0.8))) > reach


def test_a_room_looked_at_from_everywhere_needs_no_sweep_and_the_search_ends_there():
    views = [(x, y) for x in (0.8, 2.2, 3.6, 5.2) for y in (0.8, 2.0, 3.2)]  # every cell within 1.2 m of one
    e = Explorer()
    assert e._sweep(_q(), Pose(1.0, 1.0), _Map(views), SEEN) is None
    assert e.next_target(_q(), Pose(1.0, 1.0), _Map(views), (), SEEN, SymbolicReasoner()) is None
    assert "kitchen" in e.done_reason


def test_only_existence_and_counting_sweep_and_only_for_a_few_steps():
    amap = _Map([(0.5, 0.5)])
    assert Explorer()._sweep(_q("state"), Pose(0.5, 0.5), amap, SEEN) is None
    assert Explorer()._sweep(_q("counting"), Pose(0.5, 0.5), amap, SEEN) is not None
    e = Explorer(ExplorationConfig(sweep_steps=2))
    assert [e._sweep(_q(), Pose(0.5, 0.5), amap, SEEN) is not None for _ in range(3)] == [True, True, False]
    e.reset()
    assert e._sweep(_q(), Pose(0.5, 0.5), amap, SEEN) is not None  # a question taken up again sweeps again
    assert Explorer(ExplorationConfig(sweep_steps=0))._sweep(_q(), Pose(0.5, 0.5), amap, SEEN) is None
