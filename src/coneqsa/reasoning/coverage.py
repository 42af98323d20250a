"""Existence from evidence: absence is evidence once the place has been looked at.

For a room (or the whole house), ``coverage`` gathers what the agent did there: the views taken in it,
the area the map labels with it and the unknown area its frontiers still open. ``existence_posterior``
is Bayes over the agent's prior that the thing is there:

    odds(exists | tracks) = odds(prior) * (P(undetected) + P(detected) * sum_t g_real(t) / (lambda * g_spur(t)))

where P(undetected) = 1 - explored * (1 - hidden) * (1 - E_z[miss(d, size, z) ** k]) is the chance the views so far
missed it (``k`` views with the spot in their field, the per-object miss logit ``z`` shared by them:
``PerceptionModel.all_missed``), each track ``t`` of the label either is the object (density
``g_real`` of its views' mean confidence logit) or one of ``lambda`` expected spurious tracks (false
positives, phantoms, confusions; density ``g_spur``). With no track it is the familiar
prior * P(undetected) / (prior * P(undetected) + 1 - prior).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from coneqsa.protocol.evidence import EvidenceSnapshot, TrackView
from coneqsa.reasoning.perception_model import PerceptionModel
from coneqsa.rooms import room_matches

__all__ = ["Coverage", "coverage", "evidence_ratio", "existence_posterior", "posterior", "track_real_ratio",
           "undetected_share"]

#: Spread of a real detection's mean logit around the datasheet's mean (distances and sizes vary).
_REAL_SPREAD = 0.7
_SPUR_SPREAD = 0.5


@dataclass(frozen=True, slots=True)
class Coverage:
    """What the agent did in a region: ``views`` taken in it, ``explored_m2`` of it mapped,
    ``open_m2`` still opened by its frontiers, ``rooms`` its room labels seen; a room is believed to be
    at least ``min_room_m2`` large (its mapped part may be a corner seen from its door)."""

    views: int
    explored_m2: float
    open_m2: float
    rooms: int
    min_room_m2: float = 0.0

    @property
    def explored(self) -> float:
        """Share of the region seen (0 before any of it is mapped)."""
        total = max(self.explored_m2 + self.open_m2, self.min_room_m2 * self.rooms)
        return self.explored_m2 / total if total > 0 else 0.0

    def distance_m(self, max_range_m: float) -> float:
        """Typical distance from a view to a spot of the region (half the side of a room's area)."""
        per_room = self.explored_m2 / max(self.rooms, 1)
        return min(max(0.5 * math.sqrt(max(per_room, 1.0)) + 0.5, 1.0), max_range_m)


def coverage(ev: EvidenceSnapshot, room: str | None, min_room_m2: float = 0.0) -> Coverage:
    """The coverage of a named room (every label matching it) or, with None, of the whole house
    (``min_room_m2``: see ``Coverage``)."""
    def hit(label: str) -> bool:
        return room is None or room_matches(label, room)

    views = sum(n for lab, n in ev.views_per_room.items() if hit(lab))
    area = sum(a for lab, a in ev.map.room_explored_m2.items() if hit(lab))
    if room is None:
        area = max(area, ev.map.explored_m2)
    if room is None:
        open_m2 = sum(f.gain_m2 for f in ev.map.frontiers if not f.blocked)
    else:
        open_m2 = sum(a for lab, a in ev.map.open_frontier_m2.items() if hit(lab))
    rooms = sum(1 for lab in ev.map.rooms_seen if hit(lab))
    return Coverage(views, area, open_m2, max(rooms, 1), min_room_m2)


def _normal(x: float, mu: float, sd: float) -> float:
    return math.exp(-0.5 * ((x - mu) / sd) ** 2) / sd


def track_real_ratio(t: TrackView, model: PerceptionModel, distance_m: float, size_m: float,
                     spur_fp: float, spur_confused: float) -> float:
    """g_real(t) / (lambda * g_spur(t)): how much better a real object explains the track than the
    expected spurious tracks (``spur_fp`` false positives and phantoms, ``spur_confused`` confusions)."""
    n = max(t.label_views, 1)
    x = t.mean_logit
    if not math.isfinite(model.confidence_bias):  # a noiseless detector: every track is what it says
        return math.inf
    noise = model.confidence_noise ** 2 / n
    mu_real = model.real_logit(distance_m, size_m)
    g_real = _normal(x, mu_real, math.sqrt(noise + _REAL_SPREAD ** 2))
    g_fp = _normal(x, model.fp_confidence_logit, math.sqrt(noise + _SPUR_SPREAD ** 2))
    g_conf = _normal(x, mu_real - 0.4, math.sqrt(noise + _REAL_SPREAD ** 2))
    # A per-view false positive is rarely seen again at one place: tracks of several views come
    # from phantoms and confusions.
    spur = spur_fp * g_fp * (1.0 if n == 1 else 0.3) + spur_confused * g_conf
    return g_real / spur if spur > 0 else math.inf


def undetected_share(cov: Coverage, model: PerceptionModel, size_m: float) -> float:
    """Chance the views so far missed an object of ``size_m`` that is in the region."""
    d = cov.distance_m(model.max_range_m)
    k = model.views_in_field(cov.views) / max(cov.rooms, 1)
    return 1.0 - cov.explored * (1.0 - model.hidden_share) * (1.0 - model.all_missed(k, d, size_m))


def evidence_ratio(cov: Coverage, tracks: Sequence[TrackView], model: PerceptionModel, size_m: float,
                   label_share: float) -> float:
    """P(evidence | the thing is in the region) / P(evidence | it is not): ``undetected_share`` without a
    track, else P(undetected) + P(detected) * sum_t g_real(t) / (lambda * g_spur(t)) (inf: certain)."""
    undetected = undetected_share(cov, model, size_m)
    if not tracks:
        return undetected
    d = cov.distance_m(model.max_range_m)
    lam = model.spurious_tracks(max(cov.views // max(cov.rooms, 1), 1), label_share)
    confused = model.persistent_confusion * model.stickiness * min(1.0, 4.0 * label_share)
    fp = max(lam - confused, 0.0)
    detected = max(1.0 - undetected, 0.1)
    total = sum(track_real_ratio(t, model, d, size_m, fp * cov.rooms, confused * cov.rooms) for t in tracks)
    return math.inf if math.isinf(total) else undetected + detected * total


def posterior(prior: float, ratio: float) -> float:
    """Bayes in odds: the prior times the evidence ratio."""
    if math.isinf(ratio):
        return 1.0
    prior = min(max(prior, 1e-4), 1 - 1e-4)
    odds = prior / (1 - prior) * ratio
    return odds / (1 + odds)


def existence_posterior(prior: float, cov: Coverage, tracks: Sequence[TrackView], model: PerceptionModel,
                        size_m: float, label_share: float) -> float:
    """P(the thing is in the region | coverage and tracks); see the module docstring."""
    return posterior(prior, evidence_ratio(cov, tracks, model, size_m, label_share))
