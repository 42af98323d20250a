"""The object-level map: one track per object instance, merged from its detections across views.

Counting questions depend on the merge rule, so it is explicit.

1. A detection may join a track when the floor-plane distance between the two centres is within

       gate(d, label) = min(max_merge_radius_m,
                            merge_radius_m + merge_radius_per_m * d + size_gain * extent(label))

   where ``d`` is the detection's distance from the camera (position noise grows with range) and
   ``extent`` the label's largest footprint side (a partly seen object's centroid moves with what is
   visible); the height difference must be within the gate plus half the label's height. Sizes are the
   agent's beliefs (``reasoning.object_beliefs``), never the world's.
2. Labels must be compatible: the same label, or one the track has already been voted as; or, inside
   ``similar_gate_scale`` times the gate and at a cost of ``similar_penalty``, a label the agent's
   commonsense lists as a look-alike of the track's winning label (``similar``; never the world's
   detector confusions).
3. All detections of one record are assigned at once (minimum total of distance / gate over feasible
   pairs, each track used at most once); unassigned ones start new tracks. Two instances seen together
   therefore never merge, while two same-label objects closer than the gate that are only ever seen in
   separate views do.

The defaults were chosen on simulated houses: they gave the smallest total counting error there.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping

import numpy as np
from scipy.optimize import linear_sum_assignment

from coneqsa.errors import Problem, ValidationError
from coneqsa.memory.growing_array import GrowingArray
from coneqsa.reasoning.commonsense import shipped_similar_labels
from coneqsa.reasoning.object_beliefs import ObjectBeliefs
from coneqsa.types import Detection, SemanticRecord

__all__ = ["ObjectMap", "ObjectTrack"]

_MAX_CONF = 0.999
_MIN_WEIGHT = 1e-3
_INFEASIBLE = 1e6


def _argmax(votes: Mapping[str, float]) -> str | None:
    """The key with the largest vote; ties go to the alphabetically first key.

    The loop picks what ``min(votes, key=lambda k: (-votes[k], k))`` picks for votes that are not NaN;
    with a NaN vote that expression itself decides."""
    best, top = None, 0.0
    for k, v in votes.items():
        if v != v:  # NaN: tuple comparison's own rules
            return min(votes, key=lambda k: (-votes[k], k))
        if best is None or v > top or (v == top and k < best):
            best, top = k, v
    return best


def _view_weight(det: Detection) -> float:
    """Evidence weight of one detection: its confidence, discounted by its distance from the camera."""
    return max(float(det.confidence), _MIN_WEIGHT) / (1.0 + max(float(det.distance_m), 0.0))


class ObjectTrack:
    """One object instance as the agent believes it to be, accumulated from every view of it.

    Read-only to callers; only ObjectMap feeds it. ``confidence`` is the noisy-OR of the confidences of
    the views that voted for the winning label, times that label's share of the label votes: it grows
    with repeated consistent views and shrinks when views disagree on what the object is.
    """

    __slots__ = (
        "_attr_votes", "_conf", "_label", "_label_logit", "_label_miss_log", "_label_n", "_label_votes", "_pos",
        "_pos_sum", "_pos_weight",
        "_room_votes", "first_step", "item_ids", "last_step", "max_confidence", "n_views", "track_id",
    )

    def __init__(self, track_id: int) -> None:
        self.track_id = track_id
        self._label_votes: dict[str, float] = {}
        self._label_miss_log: dict[str, float] = {}
        self._label_logit: dict[str, float] = {}
        self._label_n: dict[str, int] = {}
        self._attr_votes: dict[str, dict[str, float]] = {}
        self._room_votes: dict[str, float] = {}
        self._pos_sum = [0.0, 0.0, 0.0]  # Python floats: the same IEEE sums as a float64 array, cheaper
        self._pos_weight = 0.0
        self.n_views = 0
        self.max_confidence = 0.0
        self.item_ids: list[int] = []
        self.first_step: int | None = None
        self.last_step: int | None = None
        # Worked out from the votes on first use after each absorb (the votes change nowhere else).
        self._label: str | None = None
        self._conf: float | None = None
        self._pos: tuple[float, float, float] | None = None

    def _absorb(self, det: Detection, position: np.ndarray, record: SemanticRecord, item_id: int) -> None:
        conf = min(max(float(det.confidence), 0.0), _MAX_CONF)
        self._label_votes[det.label] = self._label_votes.get(det.label, 0.0) + max(conf, _MIN_WEIGHT)
        self._label_miss_log[det.label] = self._label_miss_log.get(det.label, 0.0) + math.log1p(-conf)
        c = min(max(conf, _MIN_WEIGHT), _MAX_CONF)
        self._label_logit[det.label] = self._label_logit.get(det.label, 0.0) + math.log(c / (1.0 - c))
        self._label_n[det.label] = self._label_n.get(det.label, 0) + 1
        w = _view_weight(det)
        for key, value in det.attributes.items():
            votes = self._attr_votes.setdefault(key, {})
            votes[value] = votes.get(value, 0.0) + w
        if record.room:
            self._room_votes[record.room] = self._room_votes.get(record.room, 0.0) + w
        s, (x, y, z) = self._pos_sum, position.tolist()
        s[0] += w * x
        s[1] += w * y
        s[2] += w * z
        self._pos_weight += w
        self.n_views += 1
        self.max_confidence = max(self.max_confidence, conf)
        if not self.item_ids or self.item_ids[-1] != item_id:
            self.item_ids.append(item_id)
        if self.first_step is None:
            self.first_step = record.step
        self.last_step = record.step
        self._label = self._conf = self._pos = None

    @property
    def label(self) -> str:
        if self._label is None:
            self._label = _argmax(self._label_votes) or ""
        return self._label

    @property
    def label_votes(self) -> dict[str, float]:
        return dict(self._label_votes)

    @property
    def confidence(self) -> float:
        if self._conf is None:
            label = self.label
            total = sum(self._label_votes.values())
            if not label or total <= 0:
                self._conf = 0.0
            else:
                self._conf = (1.0 - math.exp(self._label_miss_log[label])) * self._label_votes[label] / total
        return self._conf

    @property
    def label_views(self) -> int:
        """How many views gave the winning label."""
        return self._label_n.get(self.label, 0)

    @property
    def mean_logit(self) -> float:
        """Mean confidence logit of the views that gave the winning label (0 when none): what a
        reasoner compares with its detector's confidence for real and for spurious detections."""
        n = self._label_n.get(self.label, 0)
        return self._label_logit[self.label] / n if n else 0.0

    @property
    def position(self) -> tuple[float, float, float]:
        """Weighted mean of the detections' estimated positions (weights: confidence / (1 + distance))."""
        if self._pos is None:
            s, w = self._pos_sum, self._pos_weight
            if w:
                self._pos = s[0] / w, s[1] / w, s[2] / w
            else:  # numpy's 0 / 0 (nan, with a warning), not Python's ZeroDivisionError
                p = np.array(s) / w
                self._pos = float(p[0]), float(p[1]), float(p[2])
        return self._pos

    @property
    def room(self) -> str | None:
        return _argmax(self._room_votes)

    def attribute(self, key: str) -> tuple[str | None, float]:
        """The best-supported value of an attribute and its share of that attribute's votes, in [0, 1].

        Votes are weighted by detection confidence and inversely by distance, so close, confident views
        dominate. ``(None, 0.0)`` when no view reported the attribute.
        """
        votes = self._attr_votes.get(key)
        if not votes:
            return None, 0.0
        best = _argmax(votes)
        return best, votes[best] / sum(votes.values())

    def attribute_votes(self, key: str) -> dict[str, float]:
        return dict(self._attr_votes.get(key, {}))

    def attribute_keys(self) -> tuple[str, ...]:
        return tuple(sorted(self._attr_votes))

    def __repr__(self) -> str:
        x, y, z = self.position
        return (f"ObjectTrack(id={self.track_id}, label={self.label!r}, conf={self.confidence:.2f}, "
                f"pos=({x:.2f}, {y:.2f}, {z:.2f}), views={self.n_views}, room={self.room!r})")


class ObjectMap:
    """All object tracks of one memory, with the merge rule of the module docstring and simple queries."""

    def __init__(
        self,
        merge_radius_m: float = 0.25,
        *,
        merge_radius_per_m: float = 0.04,
        size_gain: float = 1.0,
        max_merge_radius_m: float = 2.0,
        similar: Mapping[str, Iterable[str]] | None = None,
        similar_gate_scale: float = 0.5,
        similar_penalty: float = 0.5,
        sizes: ObjectBeliefs | None = None,
    ) -> None:
        problems = []
        if not merge_radius_m > 0:
            problems.append(Problem("ObjectMap", "merge_radius_m", f"must be > 0, got {merge_radius_m}"))
        if merge_radius_per_m < 0:
            problems.append(Problem("ObjectMap", "merge_radius_per_m",
                                    f"must be >= 0, got {merge_radius_per_m}"))
        if max_merge_radius_m < merge_radius_m:
            problems.append(Problem("ObjectMap", "max_merge_radius_m",
                                    f"must be >= merge_radius_m={merge_radius_m}, got {max_merge_radius_m}"))
        if problems:
            raise ValidationError("invalid ObjectMap settings", problems)
        self.merge_radius_m = float(merge_radius_m)
        self.merge_radius_per_m = float(merge_radius_per_m)
        self.max_merge_radius_m = float(max_merge_radius_m)
        self.size_gain = float(size_gain)
        beliefs = sizes if sizes is not None else ObjectBeliefs.default()
        self._extent = {t: beliefs.footprint(t, 0.0) for t in beliefs.sizes}
        self._height = {t: beliefs.height(t, 0.0) for t in beliefs.sizes}
        source = shipped_similar_labels() if similar is None else similar
        self._similar = {k: frozenset(v) for k, v in source.items()}
        self.similar_gate_scale = float(similar_gate_scale)
        self.similar_penalty = float(similar_penalty)
        self.reset()

    def reset(self) -> None:
        self._tracks: list[ObjectTrack] = []
        self._centres = GrowingArray(np.float64, (3,))  # each track's centre, by track id

    def gate(self, distance_m: float, label: str = "") -> float:
        """The merge radius for a ``label`` detection made ``distance_m`` metres from the camera."""
        grown = (self.merge_radius_m + self.merge_radius_per_m * max(distance_m, 0.0)
                 + self.size_gain * self._extent.get(label, 0.0))
        return min(self.max_merge_radius_m, grown)

    # ------------------------------------------------------------------------------------------ add
    def add(self, record: SemanticRecord, item_id: int) -> list[int]:
        """Merges a record's detections into the map; returns the track id given to each detection."""
        dets = [d for d in record.detections if d.label]
        if not dets:
            return []
        pos = np.array([d.position for d in dets], dtype=np.float64)
        cost, pairs = self._cost(dets, pos)
        assigned: list[int | None] = [None] * len(dets)
        if len({i for i, _ in pairs}) == len(pairs) == len({j for _, j in pairs}):
            # Every detection has at most one feasible track and no two share one: the minimum assignment
            # takes exactly those pairs (leaving one out costs the infeasible penalty, and nothing competes).
            for i, j in pairs:
                assigned[i] = j
        elif cost.size:
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols, strict=True):
                if cost[r, c] < _INFEASIBLE:
                    assigned[r] = int(c)
        out: list[int] = []
        for i, (det, tid) in enumerate(zip(dets, assigned, strict=True)):
            if tid is None:
                tid = self._new_track()
            track = self._tracks[tid]
            track._absorb(det, pos[i], record, item_id)
            self._centres.filled[tid] = track.position
            out.append(tid)
        return out

    def _new_track(self) -> int:
        tid = self._centres.append((0.0, 0.0, 0.0))
        self._tracks.append(ObjectTrack(tid))
        return tid

    @property
    def _positions(self) -> np.ndarray:
        return self._centres.filled

    def _cost(self, dets: list[Detection], pos: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
        """Floor-plane distance / gate (plus a penalty for a merely similar label), or infeasible; and the
        feasible (detection, track) pairs.

        The height difference must stay within the gate plus half the label's height, since a partly
        seen object's centroid moves up and down with what is visible."""
        n_t = len(self._tracks)
        cost = np.full((len(dets), n_t), _INFEASIBLE)
        pairs: list[tuple[int, int]] = []
        if n_t == 0:
            return cost, pairs
        delta = pos[:, None, :] - self._positions[None, :, :]
        dist = np.hypot(delta[..., 0], delta[..., 1])
        rise = np.abs(delta[..., 2])
        gates = [self.gate(d.distance_m, d.label) for d in dets]
        z_gates = [g + 0.5 * self._height.get(d.label, 0.0) for g, d in zip(gates, dets, strict=True)]
        rows, cols = np.nonzero((dist <= np.array(gates)[:, None]) & (rise <= np.array(z_gates)[:, None]))
        for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
            label, gate, d = dets[i].label, gates[i], float(dist[i, j])
            track = self._tracks[j]
            if label in track._label_votes:
                cost[i, j] = d / gate
            elif label in self._similar.get(track.label, ()) and d <= gate * self.similar_gate_scale:
                cost[i, j] = d / gate + self.similar_penalty
            else:
                continue
            pairs.append((i, j))
        return cost, pairs

    # -------------------------------------------------------------------------------------- queries
    def __len__(self) -> int:
        return len(self._tracks)

    def __iter__(self) -> Iterator[ObjectTrack]:
        return iter(self._tracks)

    def track(self, track_id: int) -> ObjectTrack:
        if not 0 <= track_id < len(self._tracks):
            raise ValidationError("no such track", [Problem("ObjectMap.track", "track_id",
                                                            f"{track_id} not in [0, {len(self._tracks)})")])
        return self._tracks[track_id]

    def tracks(self, label: str | None = None, room: str | None = None,
               min_confidence: float = 0.0) -> list[ObjectTrack]:
        """Tracks whose winning label (and room, when given) match, in creation order."""
        return [t for t in self._tracks
                if (label is None or t.label == label)
                and (room is None or t.room == room)
                and t.confidence >= min_confidence]

    def count(self, label: str, room: str | None = None, min_confidence: float = 0.6) -> int:
        """How many tracks of ``label`` (optionally in ``room``) reach ``min_confidence``."""
        return len(self.tracks(label, room, min_confidence))

    def nearby(self, position: tuple[float, ...], radius: float, *, above: bool = False,
               exclude: int | None = None, min_confidence: float = 0.0) -> list[ObjectTrack]:
        """Tracks whose centre lies within ``radius`` of ``position`` in the floor plane, nearest first.

        With ``above`` only tracks higher than the position's z are kept (what stands on an object).
        """
        if not self._tracks:
            return []
        px, py = float(position[0]), float(position[1])
        pz = float(position[2]) if len(position) > 2 else 0.0
        d = np.hypot(self._positions[:, 0] - px, self._positions[:, 1] - py)
        hits = []
        for j in np.flatnonzero(d <= radius):
            t = self._tracks[j]
            if j == exclude or t.confidence < min_confidence:
                continue
            if above and self._positions[j, 2] <= pz:
                continue
            hits.append((float(d[j]), int(j)))
        return [self._tracks[j] for _, j in sorted(hits)]
