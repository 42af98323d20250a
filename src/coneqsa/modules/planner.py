"""The Planner: which question to serve, and where to go next for it (question-conditioned exploration).

Selection follows the Question Pool (highest priority, or FIFO), with preemption when another ready
question beats the current one by more than a margin. Exploration follows Explore-EQA: a
semantic-value map over the agent's own map scores frontier clusters by the unexplored area they
open, their relevance to the question (the room they lie in and the objects seen near them) and
their distance. When the question's object is already remembered but not yet seen well enough,
the Planner first walks up to it. Everything here reads the agent's own map and memory only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coneqsa.memory.group_memory import GroupMemory
from coneqsa.methods import AgentConfig
from coneqsa.modules.messages import QuestionParsed
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.types import Pose

__all__ = ["ExplorationTarget", "Planner"]


@dataclass(frozen=True, slots=True)
class ExplorationTarget:
    pose: Pose
    reason: str


class Planner:
    """Chooses exploration targets for the question being served; see the module docstring."""

    def __init__(self, reasoner: SymbolicReasoner, memory: GroupMemory, config: AgentConfig) -> None:
        self.reasoner, self.memory, self.config = reasoner, memory, config
        self._approached: set[int] = set()
        self._last_target: tuple[float, float] | None = None
        self._committed: tuple[str, tuple[float, float]] | None = None

    def reset(self) -> None:
        self._approached.clear()
        self._last_target = None
        self._committed = None

    def note_moved(self, before: Pose, after: Pose) -> None:
        """Blacklist the last target once reached, or when a step towards it did not move the agent.

        A frontier that is still there after the agent stood on it cannot be opened from there (a
        sliver behind furniture), so it is not worth another visit.
        """
        if self._last_target is None:
            return
        tx, ty = self._last_target
        if math.hypot(after.x - tx, after.y - ty) < 0.3 or (
                before.distance_to(after) < 0.05 and abs(before.yaw - after.yaw) < 1e-3):
            self.memory.dead_ends.append(self._last_target)

    def next_target(self, q: QuestionParsed, pose: Pose) -> ExplorationTarget | None:
        """The next pose to step towards, or None when nothing is left to explore or approach."""
        target = self._approach(q, pose) or self._frontier(q, pose) or self._visit_room(q, pose)
        self._last_target = None if target is None else (target.pose.x, target.pose.y)
        return target

    def look_around(self, pose: Pose) -> ExplorationTarget:
        """Turn in place to face the other way: a step that moves nothing but the view."""
        return ExplorationTarget(Pose(pose.x, pose.y, pose.yaw + math.pi), "look around")

    # ------------------------------------------------------------------------------------ approach
    def _approach(self, q: QuestionParsed, pose: Pose) -> ExplorationTarget | None:
        """Walk up to a remembered track of the question's object (or landmark) to see it closely."""
        wanted = [n for n in (q.parsed.object, q.parsed.landmark) if n is not None]
        if not wanted or q.parsed.kind == "existence":
            return None
        tracks = [t for name in wanted for t in self.memory.objects.tracks(label=name, min_confidence=0.3)]
        tracks = [t for t in tracks if t.track_id not in self._approached]
        if not tracks:
            return None
        track = min(tracks, key=lambda t: (math.hypot(t.position[0] - pose.x, t.position[1] - pose.y), t.track_id))
        ox, oy, _ = track.position
        if math.hypot(ox - pose.x, oy - pose.y) <= 1.8:
            self._approached.add(track.track_id)
            return None
        spot = self._free_cell_near(ox, oy, pose, 0.7, 1.5)
        if spot is None or self._is_blocked(spot):
            self._approached.add(track.track_id)
            return None
        yaw = math.atan2(oy - spot[1], ox - spot[0])
        return ExplorationTarget(Pose(spot[0], spot[1], yaw), f"approach {track.label}")

    def _free_cell_near(self, x: float, y: float, pose: Pose, r_in: float, r_out: float):
        amap = self.memory.map
        ix, iy = amap.world_to_cell(x, y)
        r = math.ceil(r_out / amap.resolution)
        x0, x1 = max(0, ix - r), min(amap.shape[0], ix + r + 1)
        y0, y1 = max(0, iy - r), min(amap.shape[1], iy + r + 1)
        if x0 >= x1 or y0 >= y1:
            return None
        free = amap.free[x0:x1, y0:y1]
        gx, gy = np.nonzero(free)
        if gx.size == 0:
            return None
        wx = amap.origin[0] + (gx + x0 + 0.5) * amap.resolution
        wy = amap.origin[1] + (gy + y0 + 0.5) * amap.resolution
        d_obj = np.hypot(wx - x, wy - y)
        ok = (d_obj >= r_in) & (d_obj <= r_out)
        if not ok.any():
            return None
        d_agent = np.hypot(wx - pose.x, wy - pose.y)
        d_agent[~ok] = np.inf
        k = int(np.argmin(d_agent))
        return float(wx[k]), float(wy[k])

    def _visit_room(self, q: QuestionParsed, pose: Pose) -> ExplorationTarget | None:
        """Walk into the question's room when it is mapped but small things in it need a closer look."""
        room = q.parsed.room
        if room is None or not self.reasoner.needs_visit(q.parsed.object, room, self.memory):
            return None
        amap = self.memory.map
        labels = [lab for lab in sorted(amap.rooms_seen()) if self.reasoner.room_matches(lab, room)]
        cells = np.zeros(amap.shape, dtype=bool)
        for lab in labels:
            cells |= amap.room_cells(lab)
        cells &= amap.free
        gx, gy = np.nonzero(cells)
        if gx.size == 0:
            return None
        mx, my = gx.mean(), gy.mean()
        k = int(np.argmin((gx - mx) ** 2 + (gy - my) ** 2))
        x, y = amap.cell_to_world(int(gx[k]), int(gy[k]))
        if self._is_blocked((x, y)):
            return None
        return ExplorationTarget(Pose(x, y, math.atan2(y - pose.y, x - pose.x)), f"visit {room}")

    # ----------------------------------------------------------------------------------- frontiers
    def _frontier(self, q: QuestionParsed, pose: Pose) -> ExplorationTarget | None:
        """The best frontier by gain, relevance and distance; the last one is kept while it is still open.

        Keeping the committed frontier (unless another scores ``frontier_switch`` higher) stops the
        agent from zig-zagging between equally good frontiers on opposite sides.
        """
        frontiers = [f for f in self.memory.map.frontiers()
                     if not self._is_blocked(f.centroid) and f.unexplored_gain >= self.config.frontier_min_gain_m2]
        if not frontiers:
            return None
        cfg = self.config
        max_gain = max(f.unexplored_gain for f in frontiers) or 1.0
        tracks = [(t, r) for t in self.memory.objects.tracks(min_confidence=0.4)
                  if (r := self.reasoner.label_relevance(q.parsed, t.label)) > 0]
        scored = []
        for f in frontiers:
            fx, fy = f.centroid
            # A frontier opens unknown space, which may be a room not seen yet: the larger the opening,
            # the more it is worth the prior of an unknown room, whatever the room it is seen from.
            opening = min(1.0, f.unexplored_gain / cfg.frontier_opening_m2)
            rel = max(self.reasoner.room_relevance(q.parsed, self._room_near(fx, fy)),
                      opening * self.reasoner.room_relevance(q.parsed, None))
            for t, r in tracks:
                d = math.hypot(t.position[0] - fx, t.position[1] - fy)
                if d <= 4.0:
                    rel = max(rel, r * math.exp(-d / 2.5))
            dist = math.hypot(fx - pose.x, fy - pose.y)
            score = (cfg.frontier_gain * f.unexplored_gain / max_gain + cfg.frontier_relevance * rel
                     - cfg.frontier_distance * dist)
            scored.append((score, f.cell, f))
        scored.sort(key=lambda s: (-s[0], s[1]))
        best_score, _, best = scored[0]
        if self._committed is not None and self._committed[0] == q.qid:
            cx, cy = self._committed[1]
            for score, _, f in scored:
                if math.hypot(f.centroid[0] - cx, f.centroid[1] - cy) < 1.0:
                    if score + cfg.frontier_switch >= best_score:
                        best = f
                    break
        self._committed = (q.qid, best.centroid)
        fx, fy = best.centroid
        return ExplorationTarget(Pose(fx, fy, self._facing_unknown(fx, fy, pose)), "frontier")

    def _facing_unknown(self, fx: float, fy: float, pose: Pose) -> float:
        """The heading from a frontier towards the unknown cells around it (else the travel direction)."""
        amap = self.memory.map
        ix, iy = amap.world_to_cell(fx, fy)
        r = max(1, round(1.5 / amap.resolution))
        x0, x1 = max(0, ix - r), min(amap.shape[0], ix + r + 1)
        y0, y1 = max(0, iy - r), min(amap.shape[1], iy + r + 1)
        gx, gy = np.nonzero(~amap.explored[x0:x1, y0:y1])
        if gx.size == 0:
            return math.atan2(fy - pose.y, fx - pose.x)
        ux = float(np.mean(gx)) + x0 - ix
        uy = float(np.mean(gy)) + y0 - iy
        if abs(ux) + abs(uy) < 1e-6:
            return math.atan2(fy - pose.y, fx - pose.x)
        return math.atan2(uy, ux)

    def _room_near(self, x: float, y: float) -> str | None:
        amap = self.memory.map
        for dx, dy in ((0.0, 0.0), (0.3, 0.0), (-0.3, 0.0), (0.0, 0.3), (0.0, -0.3)):
            lab = amap.room_at(x + dx, y + dy)
            if lab is not None:
                return lab
        return None

    def _is_blocked(self, xy: tuple[float, float]) -> bool:
        return self.memory.near_dead_end(xy)
