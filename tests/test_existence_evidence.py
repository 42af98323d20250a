"""Existence from evidence and calibrated fusion: the coverage posterior and the correlated views.

Hand-made evidence only: the posterior must fall back to the prior where nothing was seen, fall when a
room was looked at closely without a detection, rise more with a confident many-view track than with one
weak detection; views sharing a persistent error must count for less than independent ones.
"""

from __future__ import annotations

import dataclasses

import pytest

from coneqsa.protocol.evidence import EvidenceSnapshot, MapSummary, QuestionView, TrackView
from coneqsa.reasoning.checker import check_reasoner
from coneqsa.reasoning.commonsense import Commonsense
from coneqsa.reasoning.coverage import Coverage, coverage, existence_posterior, posterior
from coneqsa.reasoning.object_beliefs import ObjectBeliefs
from coneqsa.reasoning.perception_model import PerceptionModel
from coneqsa.reasoning.symbolic import SymbolicReasoner

MODEL = PerceptionModel.for_profile("realistic")
SEEN = Coverage(views=12, explored_m2=14.0, open_m2=0.0, rooms=1)  # a small room, looked round well
UNSEEN = Coverage(views=0, explored_m2=0.0, open_m2=0.0, rooms=1)
#: Sizes stated here, so the reasoning is tested apart from the shipped (MiniLM) beliefs.
SIZES = ObjectBeliefs.from_tables({"stove": (0.75, 0.9), "bathtub": (1.7, 0.6)}, {})


def _track(n: int, logit: float, tid: int = 0, label: str = "stove", room: str = "kitchen") -> TrackView:
    return TrackView(track_id=tid, label=label, confidence=0.5, position=(1.0, 1.0, 0.5), room=room, n_views=n,
                     label_views=n, mean_logit=logit)


def test_unseen_room_keeps_the_prior():
    for prior in (0.07, 0.4, 0.9):
        assert existence_posterior(prior, UNSEEN, [], MODEL, 0.6, 0.05) == pytest.approx(prior, abs=1e-3)


def test_room_seen_closely_without_a_detection_says_absent():
    post = existence_posterior(0.65, SEEN, [], MODEL, 0.8, 0.05)
    # Absence takes most of the prior's odds, but never below what the things no view shows leave.
    assert posterior(0.65, MODEL.hidden_share) <= post < 0.45
    # Half the room still unknown: the absence says less.
    half = dataclasses.replace(SEEN, open_m2=14.0)
    assert post < existence_posterior(0.65, half, [], MODEL, 0.8, 0.05) < 0.65
    # A small thing is missed more often than a large one from the same views.
    assert existence_posterior(0.65, SEEN, [], MODEL, 0.1, 0.05) > post


def test_one_weak_detection_says_less_than_many_confident_views():
    weak = existence_posterior(0.2, SEEN, [_track(1, -1.0)], MODEL, 0.8, 0.05)
    strong = existence_posterior(0.2, SEEN, [_track(6, 1.5)], MODEL, 0.8, 0.05)
    assert weak < strong
    assert strong > 0.8 and strong > weak + 0.3
    assert weak < 0.6


def test_a_blind_sheet_learns_nothing_from_not_seeing():
    blind = PerceptionModel.blind()
    assert existence_posterior(0.65, SEEN, [], blind, 0.8, 0.05) == pytest.approx(0.65, abs=1e-3)


def test_views_sharing_a_persistent_miss_all_miss_more_often_than_independent_ones():
    independent = dataclasses.replace(MODEL, persistent_miss_sd=0.0)
    one = MODEL.all_missed(1, 3.0, 0.4)
    assert MODEL.all_missed(8, 3.0, 0.4) > independent.all_missed(8, 3.0, 0.4)
    assert MODEL.all_missed(8, 3.0, 0.4) <= one


def test_correlated_views_give_lower_confidence_than_independent_ones():
    independent = dataclasses.replace(MODEL, persistent_attribute_error=0.0)
    for n in (3, 6, 12):
        corr = MODEL.attribute_posterior(n, n, 1, prior=0.5)
        ind = independent.attribute_posterior(n, n, 1, prior=0.5)
        assert corr < ind
    # Ever more agreeing views cannot beat the persistent error's share: no 0.99 from repetition.
    assert MODEL.attribute_posterior(12, 12, 1, prior=0.5) < 0.95
    assert independent.attribute_posterior(12, 12, 1, prior=0.5) > 0.99


def _snapshot(views: int, open_m2: float, tracks: tuple[TrackView, ...] = ()) -> EvidenceSnapshot:
    summary = MapSummary(step=5, rooms_seen=("kitchen",), explored_m2=14.0, room_explored_m2={"kitchen": 14.0},
                         open_frontier_m2={"kitchen": open_m2} if open_m2 else {})
    return EvidenceSnapshot(qid="q", memory_version=1, tracks=tracks, views_per_room={"kitchen": views}, map=summary)


def _ask(reasoner: SymbolicReasoner, ev: EvidenceSnapshot, thing: str = "stove") -> tuple[str, float]:
    q = QuestionView(qid="q", text=f"Is there a {thing} in the kitchen?", choices=("Yes", "No", "-", "-"),
                     kind="existence", targets=(thing,), object=thing, room="kitchen", room_type="kitchen")
    a = reasoner.assess_one(q, ev)
    return a.letter, a.confidence


def _p_yes(letter: str, confidence: float) -> float:
    """The reasoner's P(yes) from its answer ("A" is Yes in ``_ask``'s choices)."""
    return confidence if letter == "A" else 1.0 - confidence


def test_the_reasoner_says_no_only_once_the_room_was_looked_at():
    r = SymbolicReasoner(objects=SIZES)
    # Before any view: the commonsense prior, held less firmly than stated, on its side of 0.5 (a
    # kitchen has a stove, hardly ever a bathtub).
    letter, arrival = _ask(r, EvidenceSnapshot(qid="q", memory_version=0))
    assert letter == "A" and 0.5 < arrival <= Commonsense.default().room_prior("stove", "kitchen")
    letter, no_tub = _ask(r, EvidenceSnapshot(qid="q", memory_version=0), "bathtub")
    assert letter == "B" and 0.5 < no_tub <= 1.0 - Commonsense.default().room_prior("bathtub", "kitchen")
    # The kitchen looked round at close range, no stove: the "yes" loses most of its odds (not all: a
    # detector misses some objects from every view, and some are hidden), and more views take more.
    looked = _p_yes(*_ask(r, _snapshot(12, 0.0)))
    assert looked < arrival - 0.2
    assert _p_yes(*_ask(r, _snapshot(36, 0.0))) <= looked
    # Half the kitchen still behind frontiers: less taken away.
    assert looked < _p_yes(*_ask(r, _snapshot(12, 14.0))) < arrival
    # A confident stove seen there: Yes.
    letter, conf = _ask(r, _snapshot(12, 0.0, (_track(5, 1.5),)))
    assert letter == "A" and conf > 0.9


def test_the_blind_agent_answers_from_the_prior_alone():
    r = SymbolicReasoner(perception=PerceptionModel.blind())
    assert _ask(r, _snapshot(12, 0.0))[0] == "A"


def test_coverage_reads_views_area_and_frontiers_of_the_room():
    cov = coverage(_snapshot(7, 6.0), "kitchen")
    assert (cov.views, cov.explored_m2, cov.rooms) == (7, 14.0, 1)
    assert coverage(_snapshot(7, 0.0), "bedroom").views == 0


def test_the_symbolic_reasoner_still_conforms():
    check_reasoner(SymbolicReasoner())
    check_reasoner(SymbolicReasoner(perception=PerceptionModel.blind()))


def test_a_count_is_as_likely_as_its_tracks_are_real_and_nothing_was_missed():
    from coneqsa.reasoning.symbolic import _count_distribution

    sure = _count_distribution([1.0, 1.0, 1.0], 0.0)
    assert sure[3] == pytest.approx(1.0)
    doubtful = _count_distribution([0.9, 0.9, 0.6], 0.0)
    assert doubtful[3] < sure[3] and sum(doubtful) == pytest.approx(1.0)
    unexplored = _count_distribution([1.0, 1.0, 1.0], 1.0)
    assert unexplored[3] < sure[3] and unexplored[4] > 0.0


def test_objects_no_view_can_show_keep_absence_from_being_proof():
    seeing_all = dataclasses.replace(MODEL, hidden_share=0.0)
    some_hidden = dataclasses.replace(MODEL, hidden_share=0.3)
    assert (existence_posterior(0.65, SEEN, [], seeing_all, 0.8, 0.05)
            < existence_posterior(0.65, SEEN, [], some_hidden, 0.8, 0.05))
