"""SymbolicReasoner.advise (label relevance asked once per label, track positions unpacked once) gives
the relevances of the plain rule of its docstring, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView, TrackView
from coneqsa.reasoning.port import FrontierCandidate
from coneqsa.reasoning.symbolic import SymbolicReasoner

LABELS = ("mug", "kitchen counter", "sofa", "bed", "refrigerator", "lamp")


def _all_pairs(r: SymbolicReasoner, q: QuestionView, frontiers: list[FrontierCandidate],
               ev: EvidenceSnapshot) -> list[float]:
    """The rule with every pair tried: room relevance or opening, raised by each relevant track near by."""
    tracks = [(t, rel) for t in ev.tracks if t.confidence >= 0.4 and (rel := r.label_relevance(q, t.label)) > 0]
    out = []
    for f in frontiers:
        fx, fy = f.centroid
        rel = max(r.room_relevance(q, f.room), f.opening * r.room_relevance(q, None))
        for t, tr in tracks:
            d = math.hypot(t.position[0] - fx, t.position[1] - fy)
            if d <= 4.0:
                rel = max(rel, tr * math.exp(-d / 2.5))
        out.append(rel)
    return out


@pytest.mark.parametrize("seed", range(6))
def test_advise_equals_the_all_pairs_rule(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = QuestionView(qid="q", text="Is there a mug?", choices=("yes", "no"), kind="existence", object="mug",
                     room=None if seed % 2 else "kitchen")
    tracks = []
    for i in range(int(rng.integers(0, 40))):
        x, y = rng.uniform(0, 12, 2)
        if i % 7 == 3:  # exactly 4 m from the first frontier: on the edge, counted
            x, y = 2.0 + 4.0, 3.0
        tracks.append(TrackView(track_id=i, label=str(rng.choice(LABELS)), confidence=float(rng.uniform(0.2, 1)),
                                position=(float(x), float(y), 0.5)))
    ev = EvidenceSnapshot(qid="q", memory_version=1, tracks=tuple(tracks))
    frontiers = [FrontierCandidate((2.0, 3.0), "kitchen", 0.5)] + [
        FrontierCandidate((float(a), float(b)), str(rng.choice(["kitchen", "bedroom", "hall"])), float(o))
        for a, b, o in rng.uniform(0, 12, (int(rng.integers(0, 25)), 3)) / np.array([1, 1, 12])]
    reasoner = SymbolicReasoner()
    got = reasoner.advise(q, frontiers, ev).relevance
    assert list(got) == _all_pairs(SymbolicReasoner(), q, frontiers, ev)
    assert reasoner.advise(q, [], ev).relevance == ()
