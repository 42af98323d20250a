"""Question-conditioned exploration: where the Planner goes next for a question (after Explore-EQA).

A semantic-value map over the agent's own map scores frontiers by the unexplored area they open,
their relevance to the question (one batched reasoner call per step: the room they lie in, the
objects seen near them) and their distance. When the question's object is already remembered but
not seen closely, the agent first walks up to it (and, up to ``max_looks`` times, looks at it again
from another spot, inside the room the question names when that room is mapped: one view through a
door can misplace or mislabel an object); when its room is mapped but small things in it need a
closer look, it walks into the room. A question that names a room is done exploring once that room
is mapped, seen from inside and has no frontier left (the rest of the house cannot answer it), so a
missed or mislabelled object costs a room, not the whole budget. Before an existence question about a
named room is answered "No", the agent looks from close by at the things in that room the asked thing
usually stands on (its own beliefs, ``reasoning/object_beliefs.py``). Everything here reads the agent's
own map, the evidence snapshot and the agent's own look-alikes (``reasoning/commonsense.py``) only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from coneqsa.memory.agent_map import AgentMap
from coneqsa.protocol.evidence import EvidenceSnapshot, FrontierView, QuestionView
from coneqsa.reasoning.commonsense import shipped_lookalikes
from coneqsa.reasoning.object_beliefs import shipped_object_beliefs
from coneqsa.reasoning.port import FrontierCandidate, Reasoner
from coneqsa.rooms import room_matches, room_type_of
from coneqsa.types import Pose

__all__ = ["ExplorationConfig", "ExplorationPolicy", "ExplorationTarget", "Explorer", "significant"]


@dataclass(frozen=True, slots=True)
class ExplorationConfig:
    """Weights of the frontier score (unexplored gain, question relevance, path distance); frontiers
    opening less than ``frontier_min_gain_m2`` of unknown area are not visited; the committed frontier
    is kept unless another scores ``frontier_switch`` more; a frontier opening ``frontier_opening_m2``
    of unknown area is worth as much as an unseen room. The question's object is looked at up to
    ``max_looks`` times; a named room counts as explored after ``room_min_views`` views inside it. For
    a question naming a room, a frontier inside another known room (not a hallway) opens mostly more of
    that room: its unexplored gain counts ``elsewhere_share`` as much; while that room is not mapped
    yet, distance counts ``search_distance_share`` as much (a large opening a few metres away is a
    better bet for an unseen room than a sliver next to the agent). Before saying a thing is absent from
    a named room, the agent looks ``support_looks`` times from close by at each thing there it believes
    the asked thing stands on with a chance of at least ``support_min``. When such a room (for an
    existence or counting question) is mapped with no frontier left, the agent sweeps it: for up to
    ``sweep_steps`` steps it walks into the part of the room farther than ``sweep_radius_m`` from every
    view taken so far (while at least ``sweep_min_m2`` of it is), since a small thing is seen only from
    nearby and a mapped room is not a room looked at (0 steps: no sweep)."""

    frontier_gain: float = 1.0
    frontier_relevance: float = 3.0
    frontier_distance: float = 0.25
    frontier_min_gain_m2: float = 0.5
    frontier_switch: float = 0.5
    frontier_opening_m2: float = 3.0
    max_looks: int = 3
    room_min_views: int = 3
    elsewhere_share: float = 0.25
    search_distance_share: float = 0.5
    support_min: float = 0.5
    support_looks: int = 1
    sweep_steps: int = 4
    sweep_radius_m: float = 1.2
    sweep_min_m2: float = 1.0


@dataclass(frozen=True, slots=True)
class ExplorationTarget:
    pose: Pose
    reason: str


class ExplorationPolicy(Protocol):
    """Where the Planner goes next for the question it serves (made once per episode; the Planner resets
    it when a question is taken up; deterministic). It reads only the agent's own map, the Planner's
    frontiers, the evidence snapshot and what its reasoner advises."""

    #: Frontiers opening less unknown area than this are not worth a step (the log lists the others).
    min_gain_m2: float
    #: Why ``next_target`` returned None the last time ("" otherwise).
    done_reason: str

    def reset(self) -> None:
        """Forget the previous question's navigation state."""
        ...

    def state(self) -> tuple:
        """The navigation state as plain data (for replay checks)."""
        ...

    def next_target(self, q: QuestionView, pose: Pose, amap: AgentMap, frontiers: tuple[FrontierView, ...],
                    evidence: EvidenceSnapshot, reasoner: Reasoner) -> ExplorationTarget | None:
        """The next pose to step towards, or None when nothing is left to explore (say why in ``done_reason``)."""
        ...

    def reached_or_stuck(self, before: Pose, after: Pose) -> tuple[float, float] | None:
        """The last target, once reached or when the step towards it did not move the agent: the Planner
        records it as a dead end."""
        ...

    def look_around(self, pose: Pose) -> ExplorationTarget:
        """A step that turns in place (taken once before giving up)."""
        ...


def significant(frontiers: tuple[FrontierView, ...], min_gain_m2: float) -> list[FrontierView]:
    """The frontiers worth a step: opening at least ``min_gain_m2`` and not a known dead end."""
    return [f for f in frontiers if f.gain_m2 >= min_gain_m2 and not f.blocked]


class Explorer:
    """The built-in exploration policy (``frontier``): the navigation state for the question being served
    and the rules of the module docstring."""

    Params: ClassVar[type] = ExplorationConfig

    def __init__(self, params: ExplorationConfig = ExplorationConfig()) -> None:
        self.config = params
        self.min_gain_m2 = params.frontier_min_gain_m2
        self.reset()

    def reset(self) -> None:
        self.approached: set[int] = set()
        self.last_target: tuple[float, float] | None = None
        self.committed: tuple[str, tuple[float, float]] | None = None
        self.looks: dict[int, int] = {}
        self.spots: list[tuple[float, float]] = []
        self.sweeps = 0
        self.done_reason = ""

    def state(self) -> tuple:
        return (tuple(sorted(self.approached)), self.last_target, self.committed,
                tuple(sorted(self.looks.items())), tuple(self.spots), self.sweeps, self.done_reason)

    def reached_or_stuck(self, before: Pose, after: Pose) -> tuple[float, float] | None:
        """The last target, once reached or when a step towards it did not move the agent: a dead end.

        A frontier that is still there after the agent stood on it cannot be opened from there (a
        sliver behind furniture), so it is not worth another visit.
        """
        if self.last_target is None:
            return None
        tx, ty = self.last_target
        if math.hypot(after.x - tx, after.y - ty) < 0.3 or (
                before.distance_to(after) < 0.05 and abs(before.yaw - after.yaw) < 1e-3):
            return self.last_target
        return None

    def next_target(self, q: QuestionView, pose: Pose, amap: AgentMap, frontiers: tuple[FrontierView, ...],
                    evidence: EvidenceSnapshot, reasoner: Reasoner) -> ExplorationTarget | None:
        """The next pose to step towards, or None when nothing is left to explore or approach (then
        ``done_reason`` says why)."""
        self.done_reason = ""
        target = self._approach(q, pose, amap, frontiers, evidence)
        if target is None and self._room_done(q, frontiers, evidence):
            target = self._sweep(q, pose, amap, evidence)
            if target is None:
                self.done_reason = f"the {q.room} is explored: no frontier left in it"
        elif target is None:
            target = self._frontier_or_room(q, pose, amap, frontiers, evidence, reasoner)
            if target is None:
                self.done_reason = "no frontier left"
        self.last_target = None if target is None else (target.pose.x, target.pose.y)
        return target

    @staticmethod
    def look_around(pose: Pose) -> ExplorationTarget:
        """Turn in place to face the other way: a step that moves nothing but the view."""
        return ExplorationTarget(Pose(pose.x, pose.y, pose.yaw + math.pi), "look around")

    # ------------------------------------------------------------------------------------ approach
    def _approach(self, q: QuestionView, pose: Pose, amap: AgentMap, frontiers: tuple[FrontierView, ...],
                  evidence: EvidenceSnapshot) -> ExplorationTarget | None:
        """Walk up to a remembered track of the question's object (or landmark) to see it closely, and
        look at it again from other spots (in the named room) until ``max_looks`` views are taken."""
        if q.kind == "existence":
            return self._approach_supports(q, pose, amap, evidence)
        wanted = _wanted_labels(q)
        if not wanted:
            return None
        tracks = [t for t in evidence.tracks if t.label in wanted and t.confidence >= 0.3
                  and t.track_id not in self.approached]
        tracks.sort(key=lambda t: (t.label not in (q.object, q.landmark),
                                   math.hypot(t.position[0] - pose.x, t.position[1] - pose.y), t.track_id))
        inside = _room_mask(amap, q.room)
        for track in tracks:
            target = self._look(track.track_id, track.label, track.position, pose, amap, inside, evidence)
            if target is not None:
                return target
        return None

    def _approach_supports(self, q: QuestionView, pose: Pose, amap: AgentMap,
                           evidence: EvidenceSnapshot) -> ExplorationTarget | None:
        """For "is there an X in room R": walk up to the remembered things in R that X usually stands on
        (the agent's own beliefs), since a small thing on a table is missed from across the room."""
        if q.object is None or q.room is None:
            return None
        beliefs = shipped_object_beliefs()
        if any(t.label == q.object and t.confidence >= 0.3 and room_matches(t.room, q.room) for t in evidence.tracks):
            return None
        cfg = self.config
        tracks = [(beliefs.support(q.object, t.label), t) for t in evidence.tracks
                  if t.confidence >= 0.3 and t.track_id not in self.approached and room_matches(t.room, q.room)]
        tracks = [(p, t) for p, t in tracks if p >= cfg.support_min]
        tracks.sort(key=lambda pt: (-pt[0], math.hypot(pt[1].position[0] - pose.x, pt[1].position[1] - pose.y),
                                    pt[1].track_id))
        inside = _room_mask(amap, q.room)
        for _, track in tracks:
            target = self._look(track.track_id, track.label, track.position, pose, amap, inside, evidence,
                                cfg.support_looks)
            if target is not None:
                return target
        return None

    def _look(self, tid: int, label: str, position: tuple[float, float, float], pose: Pose, amap: AgentMap,
              inside: np.ndarray | None, evidence: EvidenceSnapshot,
              max_looks: int | None = None) -> ExplorationTarget | None:
        """The next spot to look at track ``tid`` from, or None once it has had its looks (``max_looks``,
        the config's by default)."""
        ox, oy, _ = position
        if math.hypot(ox - pose.x, oy - pose.y) <= 1.8 and (pose.x, pose.y) not in self.spots:
            self.looks[tid] = self.looks.get(tid, 0) + 1  # a view from close by: one look
            self.spots.append((pose.x, pose.y))
        if self.looks.get(tid, 0) >= (self.config.max_looks if max_looks is None else max_looks):
            self.approached.add(tid)
            return None
        spot = _look_spot(amap, ox, oy, pose, inside, self.spots)
        if spot is None or _blocked(spot, evidence):
            self.approached.add(tid)
            return None
        yaw = math.atan2(oy - spot[1], ox - spot[0])
        return ExplorationTarget(Pose(spot[0], spot[1], yaw), f"approach {label}")

    def _room_done(self, q: QuestionView, frontiers: tuple[FrontierView, ...], evidence: EvidenceSnapshot) -> bool:
        """The question's named room is mapped, seen from inside ``room_min_views`` times, and no
        significant frontier lies in it: nothing elsewhere can answer a question about that room."""
        room = q.room
        if room is None:
            return False
        views = sum(n for lab, n in evidence.views_per_room.items() if room_matches(lab, room))
        if views < self.config.room_min_views:
            return False
        open_ = significant(frontiers, self.config.frontier_min_gain_m2)
        return not any(room_matches(lab, room) for f in open_ for lab in (f.room, *f.probe_rooms) if lab)

    def _sweep(self, q: QuestionView, pose: Pose, amap: AgentMap,
               evidence: EvidenceSnapshot) -> ExplorationTarget | None:
        """The next spot of a sweep of the question's mapped room (``ExplorationConfig``): the free cell of
        the room's part farther than ``sweep_radius_m`` from every view that lies nearest that part's
        centre, or None once the sweep is done or that part is under ``sweep_min_m2``."""
        cfg = self.config
        if q.kind not in ("existence", "counting") or self.sweeps >= cfg.sweep_steps or cfg.sweep_radius_m <= 0:
            return None
        inside = _room_mask(amap, q.room)
        views = amap.view_cells()
        if inside is None or views.size == 0:
            return None
        gx, gy = np.nonzero(inside)
        reach = (cfg.sweep_radius_m / amap.resolution) ** 2
        d2 = (gx[:, None] - views[None, :, 0]) ** 2 + (gy[:, None] - views[None, :, 1]) ** 2
        far = d2.min(axis=1) > reach  # room cells (thousands) by views (tens to hundreds)
        if np.count_nonzero(far) * amap.resolution ** 2 < cfg.sweep_min_m2:
            return None
        fx, fy = gx[far], gy[far]
        k = int(np.argmin((fx - fx.mean()) ** 2 + (fy - fy.mean()) ** 2))
        x, y = amap.cell_to_world(int(fx[k]), int(fy[k]))
        if _blocked((x, y), evidence):
            return None
        self.sweeps += 1
        return ExplorationTarget(Pose(x, y, math.atan2(y - pose.y, x - pose.x)), f"sweep {q.room}")

    # ----------------------------------------------------------------------------------- frontiers
    def _frontier_or_room(self, q: QuestionView, pose: Pose, amap: AgentMap, frontiers: tuple[FrontierView, ...],
                          evidence: EvidenceSnapshot, reasoner: Reasoner) -> ExplorationTarget | None:
        """The best frontier by gain, relevance and distance (the last one is kept while still open),
        else the question's room when it needs a visit.

        Keeping the committed frontier (unless another scores ``frontier_switch`` higher) stops the
        agent from zig-zagging between equally good frontiers on opposite sides.
        """
        cfg = self.config
        open_ = significant(frontiers, cfg.frontier_min_gain_m2)
        shares = [cfg.elsewhere_share if _elsewhere(f, q.room, evidence.views_per_room) else 1.0 for f in open_]
        cands = [FrontierCandidate(f.centroid, f.room, share * min(1.0, f.gain_m2 / cfg.frontier_opening_m2))
                 for f, share in zip(open_, shares, strict=True)]
        advice = reasoner.advise(q, cands, evidence)
        if not open_:
            return self._visit_room(q, pose, amap, evidence) if advice.visit_room else None
        max_gain = max(f.gain_m2 for f in open_) or 1.0
        searching = q.room is not None and _room_mask(amap, q.room) is None
        w_dist = cfg.frontier_distance * (cfg.search_distance_share if searching else 1.0)
        scored = []
        for f, rel, share in zip(open_, advice.relevance, shares, strict=True):
            fx, fy = f.centroid
            dist = math.hypot(fx - pose.x, fy - pose.y)
            score = (cfg.frontier_gain * share * f.gain_m2 / max_gain + cfg.frontier_relevance * rel
                     - w_dist * dist)
            scored.append((score, f.cell, f, share < 1.0))
        scored.sort(key=lambda s: (-s[0], s[1]))
        best_score, _, best, _ = scored[0]
        if self.committed is not None and self.committed[0] == q.qid:
            cx, cy = self.committed[1]
            for score, _, f, elsewhere in scored:
                if math.hypot(f.centroid[0] - cx, f.centroid[1] - cy) < 1.0:
                    if not elsewhere and score + cfg.frontier_switch >= best_score:
                        best = f
                    break
        self.committed = (q.qid, best.centroid)
        fx, fy = best.centroid
        return ExplorationTarget(Pose(fx, fy, _facing_unknown(amap, fx, fy, pose)), "frontier")

    def _visit_room(self, q: QuestionView, pose: Pose, amap: AgentMap,
                    evidence: EvidenceSnapshot) -> ExplorationTarget | None:
        """Walk into the question's room when it is mapped but small things in it need a closer look."""
        room = q.room
        cells = _room_mask(amap, room)
        if room is None or cells is None:
            return None
        gx, gy = np.nonzero(cells)
        mx, my = gx.mean(), gy.mean()
        k = int(np.argmin((gx - mx) ** 2 + (gy - my) ** 2))
        x, y = amap.cell_to_world(int(gx[k]), int(gy[k]))
        if _blocked((x, y), evidence):
            return None
        return ExplorationTarget(Pose(x, y, math.atan2(y - pose.y, x - pose.x)), f"visit {room}")


def _blocked(xy: tuple[float, float], evidence: EvidenceSnapshot, radius: float = 0.3) -> bool:
    return near_any(xy, evidence.map.dead_ends, radius)


def near_any(xy: tuple[float, float], places: tuple[tuple[float, float], ...] | list, radius: float = 0.3) -> bool:
    """Whether ``xy`` lies within ``radius`` of one of ``places`` (a dead end, say)."""
    px, py = xy
    r2 = radius * radius
    for x, y in places:  # noqa: SIM110 - a plain loop: this runs for every frontier at every step
        if (px - x) ** 2 + (py - y) ** 2 < r2:
            return True
    return False


def _elsewhere(f: FrontierView, room: str | None, views: dict[str, int]) -> bool:
    """A frontier inside a known room other than the named one (hallways lead anywhere, so never).

    A room label is known once ``2`` views carry it: a single view's label may be noise."""
    if room is None or f.room is None or room_matches(f.room, room):
        return False
    return room_type_of(f.room) != "hallway" and views.get(f.room, 0) >= 2


def _wanted_labels(q: QuestionView) -> set[str]:
    """Labels worth a closer look: the question's object and landmark and, when the question names a
    room, the object's look-alikes (a stove read as an oven from the door may read right up close): the
    agent's own, from the shipped commonsense, never the world's detector confusions."""
    wanted = {n for n in (q.object, q.landmark) if n is not None}
    if q.room is not None:
        wanted |= set(shipped_lookalikes(q.object))
    return wanted


def _room_mask(amap: AgentMap, room: str | None) -> np.ndarray | None:
    """The free cells the map labels as ``room`` (None when there are none or no room is named)."""
    if room is None:
        return None
    return amap.room_mask(tuple(lab for lab in sorted(amap.rooms_seen()) if room_matches(lab, room)))


def _look_spot(amap: AgentMap, x: float, y: float, pose: Pose, inside: np.ndarray | None,
               spots: list[tuple[float, float]]) -> tuple[float, float] | None:
    """A free cell 0.8-1.8 m from (x, y) to look from: inside the named room when it has one there,
    at least 0.7 m from the spots already looked from, nearest the agent."""
    found = _free_cell_near(amap, x, y, pose, 0.8, 1.8, inside, spots)
    if found is None and inside is not None:
        found = _free_cell_near(amap, x, y, pose, 0.8, 1.8, None, spots)
    return found


def _free_cell_near(amap: AgentMap, x: float, y: float, pose: Pose, r_in: float, r_out: float,
                    inside: np.ndarray | None = None,
                    avoid: list[tuple[float, float]] | None = None) -> tuple[float, float] | None:
    """The free cell between ``r_in`` and ``r_out`` of (x, y) nearest the agent (within ``inside``
    when given, and at least 0.7 m from each of ``avoid``)."""
    ix, iy = amap.world_to_cell(x, y)
    r = math.ceil(r_out / amap.resolution)
    x0, x1 = max(0, ix - r), min(amap.shape[0], ix + r + 1)
    y0, y1 = max(0, iy - r), min(amap.shape[1], iy + r + 1)
    if x0 >= x1 or y0 >= y1:
        return None
    gx, gy = np.nonzero(amap.free_in(x0, x1, y0, y1))
    if gx.size == 0:
        return None
    wx = amap.origin[0] + (gx + x0 + 0.5) * amap.resolution
    wy = amap.origin[1] + (gy + y0 + 0.5) * amap.resolution
    d_obj = np.hypot(wx - x, wy - y)
    ok = (d_obj >= r_in) & (d_obj <= r_out)
    if inside is not None:
        ok &= inside[gx + x0, gy + y0]
    for ax, ay in avoid or ():
        ok &= np.hypot(wx - ax, wy - ay) >= 0.7
    if not ok.any():
        return None
    d_agent = np.hypot(wx - pose.x, wy - pose.y)
    d_agent[~ok] = np.inf
    k = int(np.argmin(d_agent))
    return float(wx[k]), float(wy[k])


def _facing_unknown(amap: AgentMap, fx: float, fy: float, pose: Pose) -> float:
    """The heading from a frontier towards the unknown cells around it (else the travel direction)."""
    ix, iy = amap.world_to_cell(fx, fy)
    r = max(1, round(1.5 / amap.resolution))
    x0, x1 = max(0, ix - r), min(amap.shape[0], ix + r + 1)
    y0, y1 = max(0, iy - r), min(amap.shape[1], iy + r + 1)
    gx, gy = np.nonzero(~amap.explored_in(x0, x1, y0, y1))
    if gx.size == 0:
        return math.atan2(fy - pose.y, fx - pose.x)
    ux = float(np.mean(gx)) + x0 - ix
    uy = float(np.mean(gy)) + y0 - iy
    if abs(ux) + abs(uy) < 1e-6:
        return math.atan2(fy - pose.y, fx - pose.x)
    return math.atan2(uy, ux)
