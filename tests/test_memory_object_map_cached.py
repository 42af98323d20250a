"""ObjectMap's cheaper bookkeeping: the vote winner, a track's cached summary and its growing centre
buffer give what the plain formulas give."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coneqsa.memory.object_map import ObjectMap, _argmax
from coneqsa.types import Box, Detection, Pose, SemanticRecord

BOX = Box(10, 10, 40, 40)


def _record(step: int, *dets: Detection) -> SemanticRecord:
    return SemanticRecord(step=step, pose=Pose(0.0, 0.0, 0.0), room="kitchen", caption="", detections=dets)


def _det(label: str, pos: tuple[float, float, float], conf: float, dist: float = 2.0) -> Detection:
    return Detection(label=label, confidence=conf, position=pos, box=BOX, distance_m=dist)


def test_argmax_picks_what_the_min_expression_picks_ties_included() -> None:
    rng = np.random.default_rng(5)
    for _ in range(500):
        keys = rng.choice(list("abcdef"), size=rng.integers(1, 6), replace=False)
        # few distinct values, so ties between keys are common
        votes = {str(k): float(rng.integers(0, 3)) * 0.5 for k in keys}
        assert _argmax(votes) == min(votes, key=lambda k: (-votes[k], k))
    assert _argmax({}) is None
    assert _argmax({"b": 1.0, "a": 1.0}) == "a"
    nan_votes = {"a": math.nan, "b": 1.0}
    assert _argmax(nan_votes) == min(nan_votes, key=lambda k: (-nan_votes[k], k))


def test_cached_label_confidence_and_position_follow_new_views() -> None:
    om = ObjectMap()
    om.add(_record(0, _det("stove", (1.0, 1.0, 0.4), 0.6)), 0)
    (track,) = om.tracks()
    first = (track.label, track.confidence, track.position)
    assert first[0] == "stove"
    # two confident "oven" views (a confusable label) at the same place outvote the first one
    om.add(_record(1, _det("oven", (1.02, 1.0, 0.4), 0.9)), 1)
    om.add(_record(2, _det("oven", (1.04, 1.0, 0.4), 0.9)), 2)
    assert len(om) == 1 and track.n_views == 3
    assert track.label == "oven" and track.position != first[2]
    votes = track.label_votes
    assert track.confidence == (1.0 - math.exp(2 * math.log1p(-0.9))) * votes["oven"] / sum(votes.values())
    assert track.confidence != first[1]


def test_position_is_the_weighted_mean_and_the_buffer_grows() -> None:
    om = ObjectMap()
    n = 40  # past the initial buffer of 16 rows, twice
    for step in range(n):
        om.add(_record(step, _det("chair", (3.0 * step, 0.0, 0.5), 0.9)), step)
    assert len(om) == n
    for j, t in enumerate(om):
        assert t.position == pytest.approx((3.0 * j, 0.0, 0.5))
    near = om.nearby((3.0 * 17, 0.0, 0.5), 0.5)
    assert [t.track_id for t in near] == [17]
    # a second view of track 20 moves its centre to the weighted mean of both views
    om.add(_record(n, _det("chair", (60.1, 0.0, 0.5), 0.5, dist=1.0)), n)
    t = om.track(20)
    w0, w1 = 0.9 / 3.0, 0.5 / 2.0
    assert t.n_views == 2
    assert t.position == pytest.approx(((w0 * 60.0 + w1 * 60.1) / (w0 + w1), 0.0, 0.5))
    assert [u.track_id for u in om.nearby(t.position, 0.01)] == [20]


def test_assignment_shortcut_equals_the_full_minimum_assignment() -> None:
    """When each detection has at most one feasible track and none share one, add() skips the solver;
    the track ids it gives are the solver's on the same cost matrix, in either case."""
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(11)
    om = ObjectMap()
    shortcut = solver = 0
    for step in range(300):
        dets = tuple(_det(str(rng.choice(["chair", "stove", "oven", "cup"])),
                          (float(rng.uniform(0, 4)), float(rng.uniform(0, 4)), 0.5), float(rng.uniform(0.3, 1)))
                     for _ in range(int(rng.integers(1, 5))))
        rec = _record(step, *dets)
        n_before = len(om)
        cost, pairs = om._cost(list(dets), np.array([d.position for d in dets]))
        want: list[int | None] = [None] * len(dets)
        if cost.size:
            for r, c in zip(*linear_sum_assignment(cost), strict=True):
                if cost[r, c] < 1e6:
                    want[r] = int(c)
        unique = len({i for i, _ in pairs}) == len(pairs) == len({j for _, j in pairs})
        shortcut, solver = shortcut + unique, solver + (not unique)
        got = om.add(rec, step)
        fresh = iter(range(n_before, len(om)))
        assert got == [w if w is not None else next(fresh) for w in want]
    assert shortcut > 20 and solver > 20  # both paths were taken
