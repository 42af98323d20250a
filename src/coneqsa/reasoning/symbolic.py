"""The embedded symbolic reasoner: the offline stand-in for the paper's LLM/VLM calls.

It implements the reasoner port (``coneqsa.reasoning.port``) and reads only evidence snapshots: the
object tracks Group Memory merged from noisy detections (all of them: the snapshot says so), the views
taken per room, and the Planner's map summary (rooms seen, frontiers and the rooms around them, dead
ends), plus the question's text, reading and choices. It answers two calls:

- ``assess``: for each question, the best answer now and how confident it is (Finishing, Stopping and
  Answering Modules), batched;
- ``advise``: how promising each frontier is for the question, from the room it lies in and the
  objects seen near it (the Planner's semantic-value map), and whether the question's room needs a
  visit. Commonsense room priors come from the reasoner's own table
  (``coneqsa.reasoning.commonsense``), sizes and usual supports from its own object beliefs
  (``coneqsa.reasoning.object_beliefs``), both written apart from the world's, never from this scene.

Confidence rules (what makes a "yes", a "no" or a count trustworthy) are spelled out in ``assess``:
each confidence is meant as the chance the answer is right, from the agent's datasheet of its own
perception (``coneqsa.reasoning.perception_model``): existence by Bayes over coverage and detections
(``coneqsa.reasoning.coverage``), attributes with the persistent error that repeated views share.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS
from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView, TrackView
from coneqsa.reasoning.commonsense import Commonsense
from coneqsa.reasoning.coverage import (
    Coverage,
    coverage,
    evidence_ratio,
    existence_posterior,
    posterior,
    undetected_share,
)
from coneqsa.reasoning.lexicon import lexicon
from coneqsa.reasoning.object_beliefs import ObjectBeliefs
from coneqsa.reasoning.perception_model import PerceptionModel
from coneqsa.reasoning.port import Assessment, AssessRequest, ExplorationAdvice, FreeCalls, FrontierCandidate
from coneqsa.reasoning.recalibration import Recalibration
from coneqsa.rooms import room_matches, room_type_of
from coneqsa.text import number_value

__all__ = ["ReasonerConfig", "SymbolicReasoner"]

#: Rooms nearly every home has: while the house is not explored, the ones not seen yet may hold the thing.
_USUAL_ROOMS = ("kitchen", "living room", "bedroom", "bathroom")

_STATE_WORDS = {"on": "on", "off": "off", "open": "open", "closed": "closed", "running": "on",
                "door open": "open", "door closed": "closed", "shut": "closed", "lit": "on", "working": "on"}


@dataclass(frozen=True, slots=True)
class ReasonerConfig:
    """Evidence thresholds.

    ``min_track_conf``: a track counts as seen when its confidence reaches this. ``unexplored_conf``:
    half of it is the confidence of a count around a landmark not seen yet.
    ``min_frontier_gain_m2``: frontiers opening less unknown area than this do not keep an area unexplored.
    ``count_track_conf``: counts include tracks from this confidence (lower than ``min_track_conf``: a
    count misses every object seen only once; chosen on the validation split among 0.3-0.45).
    Objects no larger than ``small_object_m`` are only seen from nearby: the Planner visits the room
    for them until ``min_room_views`` views were taken inside it (``needs_visit``).
    Two factors the datasheet does not give, chosen on the validation split (``benchmarks/existence.py``
    prints the reliability they give): ``count_merge_reliability``, the chance the object map's merge
    rule turned the real instances into exactly as many tracks, and ``room_reliability``, the chance a
    real track's room is the object's room (a mislabelled view, an object by a door). And
    ``min_room_m2``: a room is believed at least this large when the share of it seen is reckoned, so
    a corner of it mapped from its door is not taken for all of it (6.5 m², the smallest habitable room
    the International Residential Code allows, R304.1: 70 sq ft).
    ``prior_temperature``: existence priors enter with their logit scaled by it (1: as the commonsense
    states them). With the MiniLM commonsense on the 266-category world, the map's room segments
    (``memory/room_segments.py``) and the look at an asked thing's supports, 0.3 and ``room_reliability``
    0.9 were chosen on 60 validation scenes (among 0.5, 0.3, 0.15 and 0.95, 0.9, 0.8; by ECE, keeping
    existence accuracy: 0.15 left "No" answers right 78 % of the time at a mean confidence of 0.65, 0.5
    lost 5 points of existence accuracy): a language model's room belief is weak evidence (r = 0.47 with
    the world's priors), and held near full strength it answered too firmly from priors alone.
    """

    min_track_conf: float = 0.6
    unexplored_conf: float = 0.2
    near_radius_m: float = 1.6
    on_radius_m: float = 0.9
    min_frontier_gain_m2: float = 1.0
    count_track_conf: float = 0.45
    small_object_m: float = 0.35
    min_room_views: int = 2
    count_merge_reliability: float = 0.5
    room_reliability: float = 0.9
    prior_temperature: float = 0.3
    min_room_m2: float = 6.5


class _Choices:
    """The four choices, read as values: yes/no, numbers, rooms, categories, colours or states."""

    def __init__(self, choices: Sequence[str]) -> None:
        self.raw = tuple(choices)
        self.valid = [i for i, c in enumerate(self.raw) if c.strip() != DUMMY_CHOICE]

    def index_of(self, pred) -> int | None:
        for i in self.valid:
            if pred(self.raw[i].strip().lower()):
                return i
        return None

    def yes(self) -> int | None:
        return self.index_of(lambda c: c in ("yes", "yes.") or c.startswith("yes"))

    def no(self) -> int | None:
        return self.index_of(lambda c: c in ("no", "no.") or c.startswith("no"))

    def number(self, i: int) -> int | None:
        c = self.raw[i].strip().lower()
        m = re.search(r"\d+", c)
        if m:
            return int(m.group())
        return number_value(c.split()[0]) if c else None

    def nearest_number(self, n: int) -> int | None:
        vals = [(abs(v - n), v, i) for i in self.valid if (v := self.number(i)) is not None]
        return min(vals)[2] if vals else None

    def containing(self, word: str) -> int | None:
        w = word.lower()
        exact = self.index_of(lambda c: c == w or c == f"the {w}")
        return exact if exact is not None else self.index_of(lambda c: re.search(rf"\b{re.escape(w)}\b", c))

    def first(self) -> int:
        return self.valid[0] if self.valid else 0


class SymbolicReasoner(FreeCalls):
    """The offline reasoner over evidence snapshots; see the module docstring."""

    def __init__(self, config: ReasonerConfig | None = None, commonsense: Commonsense | None = None,
                 perception: PerceptionModel | None = None, objects: ObjectBeliefs | None = None,
                 recalibration: Recalibration | None = None) -> None:
        self.config = config or ReasonerConfig()
        # The held-out curves of this setting (``reasoning/recalibration.py``); none: the posteriors as stated.
        self.recalibration = recalibration if recalibration is not None else Recalibration.identity()
        self.commonsense = commonsense if commonsense is not None else Commonsense.default()
        self.perception = perception if perception is not None else PerceptionModel.for_profile("realistic")
        self.objects = objects if objects is not None else ObjectBeliefs.default()
        self._room_mass: dict[str, float] = {}
        # room_relevance and label_relevance by everything they read: ``advise`` asks them for every
        # frontier and every remembered track at every step.
        self._relevance: dict[tuple, float] = {}
        self._memo_for = self.commonsense

    # ---------------------------------------------------------------------------------- the port
    def assess(self, requests: Sequence[AssessRequest]) -> list[Assessment]:
        return [self.assess_one(r.question, r.evidence) for r in requests]

    def advise(self, question: QuestionView, frontiers: Sequence[FrontierCandidate],
               evidence: EvidenceSnapshot) -> ExplorationAdvice:
        """Relevance of each frontier: the room it lies in, an unknown room it may open, objects near it.

        A frontier opens unknown space, which may be a room not seen yet: the larger the opening, the
        more it is worth the prior of an unknown room, whatever the room it is seen from. A relevant
        object seen within 4 m makes the frontier as promising as the object, fading with distance.
        """
        by_label: dict[str, float] = {}
        for t in evidence.tracks:
            if t.confidence >= 0.4 and t.label not in by_label:
                by_label[t.label] = self._memo(("label", question.object, question.landmark, question.room_type,
                                                t.label), self.label_relevance, question, t.label)
        tracks = [(t.position[0], t.position[1], by_label[t.label]) for t in evidence.tracks
                  if t.confidence >= 0.4 and by_label[t.label] > 0]
        unknown = self._memo(("room", question.room, question.object, question.landmark, None),
                             self.room_relevance, question, None)
        out = []
        for f in frontiers:
            fx, fy = f.centroid
            rel = max(self._memo(("room", question.room, question.object, question.landmark, f.room),
                                 self.room_relevance, question, f.room), f.opening * unknown)
            for tx, ty, r in tracks:
                d = math.hypot(tx - fx, ty - fy)
                if d <= 4.0:
                    v = r * math.exp(-d / 2.5)
                    if v > rel:  # max(rel, v): the first unless the second is larger
                        rel = v
            out.append(rel)
        visit = question.room is not None and self.needs_visit(question.object, question.room, evidence)
        return ExplorationAdvice(tuple(out), visit)

    # ------------------------------------------------------------------------------------- queries
    def assess_one(self, q: QuestionView, ev: EvidenceSnapshot) -> Assessment:
        """The best letter now and its confidence.

        Each confidence is meant as the chance the answer is right (module docstring).

        - existence: Yes iff P(exists | coverage, tracks) > 0.5 (``existence_probability``), with the
          posterior of the chosen answer.
        - counting: the number of seen tracks (around the landmark, in the room or in the house), with
          the chance that number is right (``_counting``).
        - state / color: the best-supported attribute of the object's best track, with the posterior of
          that value under persistent and per-view errors, times the chance the track is real.
        - location: the room of the object's best track, with the chance the track is real and its room
          right; unseen, the commonsense's likeliest choice with its share of the choices' priors.
        - relation: what stands on (or next to) the landmark's track, among the choices, with the
          chance both tracks are real.
        - a question with no object (the Parser could not ground the asked thing): the same rules, the
          confidence at most a uniform guess's (``_ungrounded``): what was seen says nothing of the thing.
        """
        ch = _Choices(q.choices)
        kind = q.kind
        alternatives: dict[int, float] = {}
        if kind == "existence":
            i, conf, why = self._existence(q, ch, ev)
        elif kind == "counting":
            i, conf, why = self._counting(q, ch, ev)
        elif kind in ("state", "color"):
            i, conf, why = self._attribute(q, ch, ev)
        elif kind == "location":
            i, conf, why = self._location(q, ch, ev, alternatives)
        else:
            i, conf, why = self._relation(q, ch, ev, alternatives)
        if i is None:  # nothing to go by: a uniform guess among the real choices, as likely right as that
            i, conf = ch.first(), 1.0 / max(len(ch.valid), 1)
        conf = float(min(max(conf, 0.0), 1.0))
        conf = self.recalibration(kind, conf)
        if q.object is None:
            conf, why = _ungrounded(conf, why, len(ch.valid))
        return Assessment(LETTERS[i], conf, why, _scores(len(ch.raw), i, conf, alternatives))

    def room_relevance(self, q: QuestionView, room_label: str | None) -> float:
        """How likely exploring a room labelled so helps the question, in [0, 1] (unknown room: 0.3)."""
        if room_label is None:
            return 0.3
        if q.room is not None:
            return 1.0 if room_matches(room_label, q.room) else 0.05
        rtype = room_type_of(room_label)
        obj = q.object or q.landmark
        if obj is None or not self.commonsense.knows(obj) or rtype is None:
            return 0.3
        return max(0.05, self.commonsense.room_prior(obj, room_label))

    def _memo(self, key: tuple, fn, q: QuestionView, label: str | None) -> float:
        """``fn(q, label)``, remembered under ``key``: every field of ``q`` that ``fn`` reads, and the
        label (the config and the commonsense table never change; a new table clears the memo)."""
        if self._memo_for is not self.commonsense:
            self._relevance.clear()
            self._memo_for = self.commonsense
        found = self._relevance.get(key)
        if found is None:
            if len(self._relevance) > 65536:
                self._relevance.clear()
            found = self._relevance[key] = fn(q, label)
        return found

    def label_relevance(self, q: QuestionView, label: str) -> float:
        """How much a seen object labelled so points towards the answer, in [0, 1].

        The target itself scores 1; a support of it 0.6 times the chance the target usually stands on
        it (the agent's object beliefs). Any other object scores by how much its room priors overlap
        the target's (a refrigerator seen through a door suggests the room where a microwave would be),
        or by its prior for the room the question names; the largest of these counts.
        """
        if label in (q.object, q.landmark):
            return 1.0
        words = lexicon()
        if label not in words:
            return 0.0
        obj = q.object or q.landmark
        rel = 0.6 * self.objects.support(obj, label) if obj is not None else 0.0
        if obj in words:
            rel = max(rel, 0.8 * self.commonsense.cooccurrence(obj, label))
        if q.room_type is not None and self.commonsense.knows(label):
            rel = max(rel, 0.8 * self.commonsense.room_prior(label, q.room_type))
        return rel

    def needs_visit(self, obj: str | None, room: str | None, ev: EvidenceSnapshot) -> bool:
        """True when ``obj`` is small (its believed largest side) and the agent has not taken
        ``min_room_views`` views inside ``room``."""
        if room is None or not self.objects.knows_size(obj):
            return False
        if self.objects.largest(obj, math.inf) > self.config.small_object_m:
            return False
        views = sum(n for lab, n in ev.views_per_room.items() if room_matches(lab, room))
        return views < self.config.min_room_views

    # ------------------------------------------------------------------------------------ helpers
    def _seen(self, ev: EvidenceSnapshot, label: str | None, min_conf: float | None = None) -> list[TrackView]:
        if label is None:
            return []
        floor = self.config.min_track_conf if min_conf is None else min_conf
        tracks = [t for t in ev.tracks if t.label == label and t.confidence >= floor]
        return sorted(tracks, key=lambda t: (-t.confidence, t.track_id))

    @staticmethod
    def _in_room(tracks: list[TrackView], room: str | None) -> list[TrackView]:
        """The tracks whose views place them in ``room`` (an object's room is that of the views that saw it)."""
        if room is None:
            return tracks
        return [t for t in tracks if room_matches(t.room, room)]

    def _area_explored(self, room: str | None, ev: EvidenceSnapshot) -> bool:
        """No significant frontier left in a named room (or, for the whole house, anywhere).

        A frontier is significant when it opens at least ``min_frontier_gain_m2`` of unknown area and
        the agent has not already stood at it in vain (a dead end); smaller ones are the slivers behind
        furniture that no step would reveal. A frontier belongs to a room when the map labels the
        cells around its centroid with that room.
        """
        frontiers = [f for f in ev.map.frontiers if f.gain_m2 >= self.config.min_frontier_gain_m2 and not f.blocked]
        if room is None:
            return not frontiers
        if not any(room_matches(lab, room) for lab in ev.map.rooms_seen):
            return False
        return not any(room_matches(lab, room) for f in frontiers for lab in f.probe_rooms)

    # --------------------------------------------------------------------------------------- kinds
    def _existence(self, q: QuestionView, ch: _Choices, ev: EvidenceSnapshot):
        """Yes iff P(exists | coverage, detections) > 0.5, with that posterior (or its complement)."""
        post = self.existence_probability(q.object, q.room, ev)
        seen = self._in_room(self._seen(ev, q.object), q.room)
        why = f"saw {q.object}" if seen else "not seen"
        if post > 0.5:
            return ch.yes(), post, f"{why}; P(exists) {post:.2f}"
        return ch.no(), 1.0 - post, f"{why}; P(exists) {post:.2f}"

    def existence_probability(self, obj: str | None, room: str | None, ev: EvidenceSnapshot) -> float:
        """P(``obj`` is in ``room`` (None: anywhere in the house) | the evidence): Bayes over the
        commonsense prior, tempered (``prior_temperature``), with the evidence ratio of the region's
        coverage and tracks. For the house the prior is that of any of its rooms (those seen, and the
        usual ones not seen yet while frontiers remain) and the ratio is the rooms' ratios weighted by
        where the thing would be. A thing the commonsense does not know has prior 0.5."""
        if obj is None:
            return 0.5
        size = self._size(obj)
        tracks = [t for t in ev.tracks if t.label == obj]
        known = self.commonsense.knows(obj)
        if room is not None:
            prior = self._tempered(self.commonsense.room_prior(obj, room)) if known else 0.5
            return existence_posterior(prior, self._coverage(ev, room), self._in_room(tracks, room), self.perception,
                                       size, self._share(obj, room))
        if not known:
            return existence_posterior(0.5, self._coverage(ev, None), tracks, self.perception, size, 0.02)
        labels = sorted(set(ev.map.rooms_seen) | set(ev.views_per_room) | {t.room for t in tracks if t.room})
        parts = []  # (prior of the room, evidence ratio of the room)
        for lab in labels:
            in_room = [t for t in tracks if t.room == lab]
            ratio = evidence_ratio(self._coverage(ev, lab), in_room, self.perception, size, self._share(obj, lab))
            parts.append((self.commonsense.room_prior(obj, lab), ratio))
        if not self._area_explored(None, ev):
            for rtype in _USUAL_ROOMS:
                if not any(room_matches(lab, rtype) for lab in labels):
                    parts.append((self.commonsense.room_prior(obj, rtype), 1.0))
        if not parts:
            return 0.5
        absent = 1.0
        for p, _ in parts:
            absent *= 1.0 - p
        mass = sum(p for p, _ in parts)
        if any(math.isinf(r) for _, r in parts):
            return 1.0
        ratio = sum(p * r for p, r in parts) / mass if mass > 0 else 1.0
        return posterior(self._tempered(1.0 - absent), ratio)

    def _coverage(self, ev: EvidenceSnapshot, room: str | None) -> Coverage:
        """The region's coverage as evidence of absence: a room counts as at least ``min_room_m2`` large
        (a seen track's own spot was looked at, so ``track_probability`` and counts use the plain one)."""
        return coverage(ev, room, self.config.min_room_m2)

    def _tempered(self, p: float) -> float:
        """The commonsense prior with its logit scaled by ``prior_temperature``: the agent's belief was
        written apart from the world, so it is held less firmly than it is stated."""
        p = min(max(p, 1e-4), 1 - 1e-4)
        return 1.0 / (1.0 + math.exp(-self.config.prior_temperature * math.log(p / (1 - p))))

    def _size(self, obj: str | None) -> float:
        """The object's believed largest side (m; 0.5 m for a thing the beliefs do not know)."""
        return self.objects.largest(obj, 0.5)

    def _share(self, obj: str, room: str) -> float:
        """The share of ``obj`` among the things the commonsense expects in ``room``: how often a
        spurious detection there would carry its label."""
        mass = self._room_mass.get(room)
        if mass is None:
            table = getattr(self.commonsense, "table", {}) or {}
            mass = sum(self.commonsense.room_prior(t, room) for t in table) or 1.0
            if len(self._room_mass) > 4096:
                self._room_mass.clear()
            self._room_mass[room] = mass
        return min(1.0, self.commonsense.room_prior(obj, room) / mass) if self.commonsense.knows(obj) else 0.02

    def track_probability(self, t: TrackView, ev: EvidenceSnapshot, prior: float = 0.9) -> float:
        """P(track ``t`` is a real ``t.label``), the question presupposing one exists (``prior``)."""
        return existence_posterior(prior, coverage(ev, t.room), [t], self.perception, self._size(t.label),
                                   self._share(t.label, t.room) if t.room else 0.02)

    def _counting(self, q: QuestionView, ch: _Choices, ev: EvidenceSnapshot):
        """The choice nearest the number of tracks. Its confidence is that number's probability when each
        counted track is real with its own chance and instances not seen yet come as Poisson(missed
        share x (expected real + 0.5)), trusted as far as the merge rule is (``count_merge_reliability``;
        else a uniform guess). (Choosing the likeliest number instead, or adding instances merged into a
        seen one's track, counted worse on the validation split: the merge rule already undercounts.)"""
        tracks = self._seen(ev, q.object, self.config.count_track_conf)
        region: str | None = q.room
        if q.landmark is not None and q.landmark != q.object:
            anchors = self._in_room(self._seen(ev, q.landmark), q.room)
            if not anchors:
                return ch.nearest_number(0), self.config.unexplored_conf * 0.5, "landmark not seen"
            ax, ay, _ = anchors[0].position
            tracks = [t for t in tracks if _dist(t, ax, ay) <= self.config.near_radius_m + 0.4]
            region = anchors[0].room
        else:
            tracks = self._in_room(tracks, q.room)
        reals = [self.track_probability(t, ev, 0.7) for t in tracks]
        missed = undetected_share(coverage(ev, region), self.perception, self._size(q.object))
        dist = _count_distribution(reals, missed * (sum(reals) + 0.5))
        best = ch.nearest_number(len(tracks))
        n = ch.number(best) if best is not None else None
        if n is None:
            return best, 0.0, f"counted {len(tracks)}"
        # The answer is right when the true number's nearest choice is this one (choices are spaced: "Two,
        # Four, Six"), so its chance is the mass of every number that rounds to it, not of ``n`` alone.
        p_best = sum(v for k, v in enumerate(dist) if v and ch.nearest_number(k) == best)
        r = self.config.count_merge_reliability
        conf = r * p_best + (1.0 - r) / max(len(ch.valid), 1)
        return best, conf, f"counted {len(tracks)}, P(nearest {n}) {p_best:.2f}"

    def _best_object(self, q: QuestionView, ev: EvidenceSnapshot) -> TrackView | None:
        tracks = self._in_room(self._seen(ev, q.object), q.room)
        return tracks[0] if tracks else None

    def _attribute(self, q: QuestionView, ch: _Choices, ev: EvidenceSnapshot):
        track = self._best_object(q, ev)
        key = "color" if q.kind == "color" else "state"
        if track is None:
            return self._attribute_prior(q, ch), self._prior_conf(q), "object not seen"
        value, support = track.attributes.get(key, (None, 0.0))
        if value is None:
            return self._attribute_prior(q, ch), self._prior_conf(q), "attribute not seen"
        # The truth is one of the real choices, each as likely: the colours a thing comes in are the
        # world's, not the agent's to know.
        others = max(len(ch.valid) - 1, 1) if key == "color" else 1
        n = max(track.n_views, 1)
        right = self.perception.attribute_posterior(support * n, n, others, prior=None)
        real = self.track_probability(track, ev)
        conf = real * right + (1.0 - real) / (others + 1)
        if key == "color":
            return ch.containing(value), conf, f"colour {value}"
        asked = _STATE_WORDS.get(q.attribute or "", q.attribute)
        if asked is None:
            return ch.containing(value), conf, f"state {value}"
        i = ch.yes() if value == asked else ch.no()
        if i is None:
            i = ch.containing(value)
        return i, conf, f"state {value}"

    @staticmethod
    def _prior_conf(q: QuestionView) -> float:
        """A state guessed unseen is one of two (a coin); no colour is guessed."""
        return 0.5 if q.kind == "state" else 0.0

    def _attribute_prior(self, q: QuestionView, ch: _Choices) -> int | None:
        return ch.no() if q.kind == "state" else None

    def _location(self, q: QuestionView, ch: _Choices, ev: EvidenceSnapshot, alternatives: dict[int, float]):
        for t in self._in_room(self._seen(ev, q.object), q.room)[1:]:  # other rooms the object was seen in
            j = self._room_choice(ch, t.room) if t.room is not None else None
            if j is not None:
                alternatives[j] = max(alternatives.get(j, 0.0), t.confidence)
        track = self._best_object(q, ev)
        if track is None:
            i, share = self._likely_room(q, ch)
            return i, share, "object not seen"
        room = track.room
        if room is None:
            return None, 0.0, "room unknown"
        i = self._room_choice(ch, room)
        conf = self.track_probability(track, ev) * self.config.room_reliability
        return i, (conf if i is not None else 0.0), f"in {room}"

    @staticmethod
    def _room_choice(ch: _Choices, room: str) -> int | None:
        """The choice that names ``room`` (exactly, or its words, or its type)."""
        i = ch.index_of(lambda c: c == room.lower() or c == f"the {room.lower()}")
        if i is None:
            rtype = room_type_of(room)
            i = ch.containing(room) or (ch.containing(rtype) if rtype else None)
        return i

    def _likely_room(self, q: QuestionView, ch: _Choices) -> tuple[int | None, float]:
        """Best guess for an unseen object: the choice whose room type usually holds it (commonsense),
        and its share of the choices' priors (the chance it is the one, as far as priors tell)."""
        if not self.commonsense.knows(q.object):
            return None, 0.0
        scored = []
        for i in ch.valid:
            prior = self.commonsense.room_prior(q.object or "", ch.raw[i])
            scored.append((-prior, i))
        if not scored:
            return None, 0.0
        best, i = min(scored)
        total = -sum(p for p, _ in scored)
        return i, (-best / total if total > 0 else 0.0)

    def _relation(self, q: QuestionView, ch: _Choices, ev: EvidenceSnapshot, alternatives: dict[int, float]):
        """What stands on / next to the anchor, or (``asks == "reference"``) what the anchor stands on."""
        anchor_label = q.landmark or q.object
        anchors = self._in_room(self._seen(ev, anchor_label), q.room)
        if not anchors:
            return None, 0.0, "anchor not seen"
        anchor = anchors[0]
        rel = q.relation or "on"
        below = q.asks == "reference"
        on_like = rel in ("on", "on top of", "above") or below
        radius = self.config.on_radius_m if on_like else self.config.near_radius_m
        near = _nearby(ev.tracks, anchor.position, radius, above=on_like and not below,
                       exclude=anchor.track_id, min_confidence=self.config.min_track_conf * 0.8)
        if below:
            near = [t for t in near if t.position[2] < anchor.position[2]]
        found = None
        for t in near:
            i = ch.containing(t.label)
            if i is None:
                continue
            if found is None:
                conf = self.track_probability(t, ev, 0.5) * self.track_probability(anchor, ev)
                found = i, conf, f"{t.label} {rel} {anchor.label}"
            elif i != found[0]:  # other choices by the anchor, farther away
                alternatives[i] = max(alternatives.get(i, 0.0), min(t.confidence, anchor.confidence))
        return found or (None, 0.3 * anchor.confidence, "nothing among the choices by the anchor")


def _ungrounded(conf: float, why: str, n_choices: int) -> tuple[float, str]:
    """A question whose asked thing maps to no category (the Parser's ``object`` is None, ``grounded``
    False): the evidence of the kind's rule is about nothing the perception labels, so the answer is a
    guess and claims no more than a uniform guess among the real choices (never a direct or confident one)."""
    return min(conf, 1.0 / max(n_choices, 1)), f"ungrounded: {why}"


def _count_distribution(reals: Sequence[float], missed_mean: float, top: int = 40) -> list[float]:
    """P(N = n) for n = 0..top: a Poisson-binomial of the tracks' chances of being real plus a Poisson
    of the instances missed."""
    dist = [1.0] + [0.0] * top
    for p in reals:
        nxt = [0.0] * (top + 1)
        for n, v in enumerate(dist):
            if v:
                nxt[n] += v * (1.0 - p)
                if n < top:
                    nxt[n + 1] += v * p
        dist = nxt
    lam = max(missed_mean, 0.0)
    pois = [math.exp(-lam)]
    for k in range(1, top + 1):
        pois.append(pois[-1] * lam / k)
    return [sum(dist[j] * pois[n - j] for j in range(n + 1)) for n in range(top + 1)]


def _at(dist: list[float], n: int) -> float:
    return dist[n] if 0 <= n < len(dist) else 0.0


def _scores(n: int, best: int, conf: float, alternatives: dict[int, float]) -> tuple[float, ...]:
    """Each choice's support: the best one's confidence, an alternative's own evidence (at most the
    best's, so the best stays first), 0 for the rest."""
    return tuple(conf if j == best else min(float(alternatives.get(j, 0.0)), conf) for j in range(n))


def _nearby(tracks: Sequence[TrackView], position: tuple[float, float, float], radius: float, *,
            above: bool, exclude: int, min_confidence: float) -> list[TrackView]:
    """Tracks within ``radius`` of ``position`` in the floor plane, nearest first (then by track id);
    with ``above`` only those higher than the position (what stands on an object)."""
    if not tracks:
        return []
    px, py, pz = position
    pos = np.array([t.position for t in tracks], dtype=np.float64)
    d = np.hypot(pos[:, 0] - px, pos[:, 1] - py)
    hits = []
    for j in np.flatnonzero(d <= radius):
        t = tracks[j]
        if t.track_id == exclude or t.confidence < min_confidence or (above and pos[j, 2] <= pz):
            continue
        hits.append((float(d[j]), t.track_id, int(j)))
    return [tracks[j] for _, _, j in sorted(hits)]


def _dist(t: TrackView, x: float, y: float) -> float:
    px, py, _ = t.position
    return ((px - x) ** 2 + (py - y) ** 2) ** 0.5

