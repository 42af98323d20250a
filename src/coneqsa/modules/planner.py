"""The Planner: which question to serve, and the step loop that explores for it (paper Fig. 2).

Selection follows the Question Pool's ranking (highest priority, or FIFO), with preemption when a
selectable question beats the current one by more than a margin. A selected question first goes to
the Finishing Module (memory may settle it); otherwise each step is: evidence from Group Memory, the
next target (``exploration.py``), a move, the observation integrated into the agent's own occupancy
map (which the Planner alone owns, with its frontiers and dead ends), a map summary published, and
the Stopping Module asked. The look-around (turn in place before giving up) is the Planner's too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from coneqsa.memory.agent_map import AgentMap
from coneqsa.modules.base import Module, Outbox
from coneqsa.modules.exploration import ExplorationPolicy, ExplorationTarget, Explorer, near_any
from coneqsa.protocol.blobs import BlobStore, get_array
from coneqsa.protocol.evidence import FrontierView, MapSummary
from coneqsa.protocol.messages import (
    Answered,
    EpisodeClosing,
    EpisodeDrained,
    EpisodeStart,
    EvidenceProvided,
    MapPublished,
    MemoryReset,
    MoveCommand,
    NotSettled,
    Observed,
    PoolEntry,
    PoolUpdated,
    Preempted,
    QuestionParsed,
    Selected,
    SettleRequested,
    StepTaken,
    StopRequested,
    Tick,
)
from coneqsa.reasoning.port import Reasoner
from coneqsa.types import CameraIntrinsics, Observation, Pose

__all__ = ["PLANNER_SETTINGS", "Planner", "PlannerConfig"]

_NO_INSTANCE = np.zeros((0, 0), dtype=np.int32)
_PROBE_NEAR = ((0.0, 0.0), (0.3, 0.0), (-0.3, 0.0), (0.0, 0.3), (0.0, -0.3))
_PROBE_AROUND = ((0.0, 0.0), (0.4, 0.0), (-0.4, 0.0), (0.0, 0.4), (0.0, -0.4))
_PROBES = np.array((*_PROBE_NEAR, *_PROBE_AROUND), dtype=np.float64)


@dataclass(frozen=True, slots=True)
class PlannerConfig:
    """The Planner's own settings (a method file's ``[planner]`` section holds them beside its
    exploration policy's parameters).

    ``shared_memory``: False starts every question with empty memory (Explore-EQA). ``preempt``: switch
    to a question whose score beats the current one by more than ``preempt_margin`` (never while the
    pool ranks by arrival). ``min_one_step``: a question explores at least one step (the sequential
    baselines).
    """

    shared_memory: bool = True
    preempt: bool = True
    preempt_margin: float = 0.25
    min_one_step: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.preempt_margin) and self.preempt_margin >= 0):
            raise ValueError(f"preempt_margin must be a finite number >= 0, got {self.preempt_margin!r}")


#: The keys of a ``[planner]`` section that are the Planner's, not its exploration policy's.
PLANNER_SETTINGS: tuple[str, ...] = ("shared_memory", "preempt", "preempt_margin", "min_one_step")


class _Mode(Enum):
    IDLE = "idle"          # between steps (or nothing to do): the next Tick decides
    SETTLING = "settling"  # a selected question is with the Finishing Module
    PLANNING = "planning"  # waiting for evidence to choose the next target
    MOVING = "moving"      # a move is under way
    STOPPING = "stopping"  # nothing left to explore: waiting for the answer


class Planner(Module):
    name = "planner"
    subscribes = (EpisodeStart, QuestionParsed, PoolUpdated, Tick, NotSettled, Answered, EvidenceProvided,
                  Observed, EpisodeDrained)

    def __init__(self, reasoner: Reasoner, blobs: BlobStore, config: PlannerConfig = PlannerConfig(),
                 explorer: ExplorationPolicy | None = None) -> None:
        """``explorer``: the exploration policy (None: the built-in ``Explorer`` with its defaults)."""
        super().__init__()
        self.config, self.blobs, self.reasoner = config, blobs, reasoner
        self.explorer: ExplorationPolicy = explorer if explorer is not None else Explorer()
        self.map = AgentMap()
        self.dead_ends: list[tuple[float, float]] = []
        self._scenario, self._max_steps = "", 1
        self._questions: dict[str, QuestionParsed] = {}
        self._pool: PoolUpdated = PoolUpdated()
        self._mode = _Mode.IDLE
        self._current: str | None = None
        self._settling: str | None = None
        self._used: dict[str, int] = {}
        self._steps = 0
        self._pose: Pose | None = None
        self._last_obs: Observed | None = None
        self._target: ExplorationTarget | None = None
        self._looked_around = False
        self._tick_at: float | None = None
        self._summary = MapSummary()
        # Frontier views built at earlier steps: most frontiers are unchanged by one more view.
        self._frontier_views: dict[tuple, FrontierView] = {}
        # Per frontier centroid: how many dead ends were checked, and whether one was near. Dead ends
        # are only appended (or all cleared), so only the new ones need a look.
        self._blocked: dict[tuple[float, float], tuple[int, bool]] = {}

    def state(self) -> tuple:
        return (self._scenario, tuple(self._questions), self._pool, self._mode, self._current, self._settling,
                tuple(sorted(self._used.items())), self._steps, self._pose, self._target, self._looked_around,
                self._tick_at, tuple(self.dead_ends), self.explorer.state(), self._summary,
                self.map.explored.tobytes())

    # ------------------------------------------------------------------------------- what it hears
    def on_episode_start(self, msg: EpisodeStart) -> Outbox:
        self._scenario, self._max_steps = msg.scenario, msg.max_steps
        return []

    def on_question_parsed(self, msg: QuestionParsed) -> Outbox:
        self._questions[msg.qid] = msg
        return []

    def on_pool_updated(self, msg: PoolUpdated) -> Outbox:
        self._pool = msg
        return self._tick(msg.t) if self._mode is _Mode.IDLE and self._current is None else []

    def on_answered(self, msg: Answered) -> Outbox:
        if self._settling == msg.qid:
            self._settling, self._mode = None, _Mode.IDLE
            return self._tick(msg.t)
        if self._current == msg.qid:
            self._current = None
            if self._mode is _Mode.STOPPING:
                self._mode = _Mode.IDLE
                return self._tick(msg.t)
        return []

    def on_not_settled(self, msg: NotSettled) -> Outbox:
        if self._mode is not _Mode.SETTLING or self._settling != msg.qid:
            return []
        self._settling, self._current = None, msg.qid
        return self._plan(msg.t)

    # ---------------------------------------------------------------------------------- selection
    def on_tick(self, msg: Tick) -> Outbox:
        self._tick_at = None
        if self._mode is not _Mode.IDLE:
            return []
        out: Outbox = []
        if self._current is not None and self.config.preempt:
            better = self._should_preempt(self._current)
            if better is not None:
                out.append(Preempted(t=msg.t, qid=self._current, by=better))
                self._current = None
        if self._current is not None:
            return out + self._plan(msg.t)
        top = self._top()
        if top is None:
            return out
        qid = top.qid
        out.append(Selected(t=msg.t, qid=qid, priorities={e.qid: round(e.priority, 6) for e in self._pool.entries}))
        if self._used.get(qid, 0) == 0:
            self.explorer.reset()
            if not self.config.shared_memory:
                out += self._restart_memory(msg.t, qid)
        self._mode, self._settling = _Mode.SETTLING, qid
        out.append(SettleRequested(t=msg.t, qid=qid, used_steps=self._used.get(qid, 0)))
        return out

    def _top(self) -> PoolEntry | None:
        for e in self._pool.entries:
            if not self._pool.gate or e.status == "ready":
                return e
        return None

    def _should_preempt(self, current: str) -> str | None:
        """The question to switch to: the best selectable one, when it beats ``current`` by the margin."""
        if self._pool.fifo:
            return None
        best = self._top()
        mine = next((e for e in self._pool.entries if e.qid == current), None)
        if best is None or mine is None or best.qid == current:
            return None
        return best.qid if best.priority - mine.priority > self.config.preempt_margin else None

    def _restart_memory(self, t: float, qid: str) -> Outbox:
        """Explore-EQA: the question starts from empty memory and an empty map, but for the latest view."""
        self.map.reset()
        self.dead_ends.clear()
        self._blocked.clear()
        if self._last_obs is not None:
            self._integrate(self._last_obs)
        return [MemoryReset(t=t, qid=qid), MapPublished(t=t, summary=self._publish())]

    # ---------------------------------------------------------------------------------- the steps
    def _plan(self, t: float) -> Outbox:
        self._mode = _Mode.PLANNING
        q = self._questions[self._current]  # type: ignore[index]
        return [self.ask_evidence(t, f"plan:{self._steps}", q)]

    def on_evidence_provided(self, msg: EvidenceProvided) -> Outbox:
        if self._mode is not _Mode.PLANNING or self._current is None or self._pose is None:
            return []
        qid = self._current
        q = self.question_view(self._questions[qid])
        pose = self._pose
        target = self.explorer.next_target(q, pose, self.map, self._summary.frontiers, msg.snapshots[0],
                                            self.reasoner)
        if target is None and (not self._looked_around or (self._used.get(qid, 0) == 0 and self.config.min_one_step)):
            target = self.explorer.look_around(pose)
        if target is None:
            self._mode = _Mode.STOPPING
            return [StopRequested(t=msg.t, qid=qid, used_steps=self._used.get(qid, 0), max_steps=self._max_steps,
                                  exhausted=True, reason=self.explorer.done_reason)]
        self._mode, self._target = _Mode.MOVING, target
        p = target.pose
        return [MoveCommand(t=msg.t, qid=qid, target=(p.x, p.y, p.yaw), reason=target.reason)]

    def on_observed(self, msg: Observed) -> Outbox:
        before = self._pose
        self._integrate(msg)
        self._pose, self._last_obs = Pose(*msg.pose), msg
        if msg.step == 0 or self._mode is not _Mode.MOVING or self._current is None:
            return [MapPublished(t=msg.t, summary=self._publish())]
        qid, target = self._current, self._target
        assert target is not None and before is not None
        dead = self.explorer.reached_or_stuck(before, self._pose)
        if dead is not None:
            self.dead_ends.append(dead)
        self._looked_around = target.reason == "look around"
        self._used[qid] = self._used.get(qid, 0) + 1
        self._steps += 1
        self._mode, self._target = _Mode.IDLE, None
        summary = self._publish()
        p = self._pose
        frontiers = tuple((round(f.centroid[0], 2), round(f.centroid[1], 2)) for f in summary.frontiers
                          if f.gain_m2 >= self.explorer.min_gain_m2)
        return [
            StepTaken(t=msg.t, qid=qid, step=self._steps, pose=(round(p.x, 3), round(p.y, 3), round(p.yaw, 4)),
                      target=(round(target.pose.x, 3), round(target.pose.y, 3)), frontiers=frontiers),
            MapPublished(t=msg.t, summary=summary),
            StopRequested(t=msg.t, qid=qid, used_steps=self._used[qid], max_steps=self._max_steps),
            *self._tick(msg.t),
        ]

    def on_episode_drained(self, msg: EpisodeDrained) -> Outbox:
        return [EpisodeClosing(t=msg.t, scenario=self._scenario, steps=self._steps)]

    def _tick(self, t: float) -> Outbox:
        if self._tick_at == t:
            return []
        self._tick_at = t
        return [Tick(t=t)]

    # ------------------------------------------------------------------------------------- the map
    def _integrate(self, msg: Observed) -> None:
        intr = CameraIntrinsics(**{k: (int(v) if k in ("width", "height") else v) for k, v in msg.intrinsics.items()})
        obs = Observation(step=msg.step, pose=Pose(*msg.pose), depth=get_array(self.blobs, msg.depth),
                          instance=_NO_INSTANCE, intrinsics=intr)
        self.map.integrate(obs, msg.record.room or None, view_key=msg.depth.sha256)

    def _near_dead_end(self, xy: tuple[float, float]) -> bool:
        """``near_any(xy, self.dead_ends)``, looking only at the dead ends added since last asked."""
        checked, hit = self._blocked.get(xy, (0, False))
        n = len(self.dead_ends)
        if not hit and checked < n:
            hit = near_any(xy, self.dead_ends[checked:])
        if len(self._blocked) > 4096:
            self._blocked.clear()
        self._blocked[xy] = (n, hit)
        return hit

    def _publish(self) -> MapSummary:
        """The map summary others may see: rooms seen, frontiers with the rooms around them, dead ends."""
        amap = self.map
        frontiers = amap.frontiers()
        centroids = np.array([f.centroid for f in frontiers], dtype=np.float64).reshape(-1, 1, 2)
        pts = (centroids + _PROBES).reshape(-1, 2)  # each frontier's near probes, then those around it
        labels = amap.rooms_at(pts) if len(frontiers) else []
        n = len(_PROBE_NEAR) + len(_PROBE_AROUND)
        views = []
        open_m2: dict[str, float] = {}
        for i, f in enumerate(frontiers):
            near = labels[i * n:i * n + len(_PROBE_NEAR)]
            around = labels[i * n + len(_PROBE_NEAR):(i + 1) * n]
            room = next((lab for lab in near if lab is not None), None)
            blocked = self._near_dead_end(f.centroid)
            probe_rooms = tuple(lab for lab in around if lab is not None)
            # A frontier's centroid is a function of its cell and the map's origin, and its gain is
            # never -0.0 (a count of cells times the cell area), so equal keys give equal views.
            key = (amap.origin, f.cell, f.unexplored_gain, room, probe_rooms, blocked)
            view = self._frontier_views.get(key)
            if view is None:
                if len(self._frontier_views) > 4096:
                    self._frontier_views.clear()
                view = self._frontier_views[key] = FrontierView(
                    centroid=f.centroid, gain_m2=f.unexplored_gain, cell=f.cell, room=room,
                    probe_rooms=probe_rooms, blocked=blocked)
            views.append(view)
            if room is not None and not blocked:
                open_m2[room] = open_m2.get(room, 0.0) + f.unexplored_gain
        self._summary = MapSummary(
            step=self._steps, rooms_seen=tuple(sorted(amap.rooms_seen())), frontiers=tuple(views),
            open_frontier_m2={k: round(v, 3) for k, v in sorted(open_m2.items())},
            dead_ends=tuple(self.dead_ends), explored_m2=round(math.fsum([amap.explored_area_m2]), 3),
            room_explored_m2={k: round(v, 3) for k, v in amap.room_areas_m2().items()})
        return self._summary
