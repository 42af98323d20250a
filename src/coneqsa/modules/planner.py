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
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from coneqsa.memory.agent_map import AgentMap
from coneqsa.modules.allocation import Allocation, check_decision
from coneqsa.modules.base import Module, Outbox
from coneqsa.modules.exploration import ExplorationPolicy, ExplorationTarget, Explorer, near_any
from coneqsa.modules.team import allocation_view, claimed, help_choice, unclaimed
from coneqsa.protocol.blobs import BlobStore, get_array
from coneqsa.protocol.evidence import FrontierView, MapSummary
from coneqsa.protocol.messages import (
    Allocated,
    Answered,
    Assignment,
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
    Released,
    Selected,
    SettleRequested,
    StepTaken,
    StopRequested,
    Tick,
    body_name,
)
from coneqsa.protocol.room_grid import RoomGrid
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


@dataclass(slots=True)
class _Robot:
    """One robot's part of the Planner's state: what it does, for which question, where it is, and its
    exploration policy's navigation state."""

    index: int
    explorer: ExplorationPolicy
    mode: _Mode = _Mode.IDLE
    current: str | None = None
    settling: str | None = None
    pose: Pose | None = None
    last_obs: Observed | None = None
    target: ExplorationTarget | None = None
    looked_around: bool = False
    served: str | None = None  # the question it explored for last (a team's: a new one resets the explorer)

    def state(self) -> tuple:
        return (self.index, self.mode, self.current, self.settling, self.pose, self.target, self.looked_around,
                self.served, self.explorer.state())


class Planner(Module):
    """The Planner of one robot, or of a team (``team_explorers``, one exploration policy per further
    robot, and an ``allocation``): the map is one, built from every robot's views; each robot has its
    own pose, step loop and navigation state (``modules/team.py`` holds the team's rules)."""

    name = "planner"
    subscribes = (EpisodeStart, QuestionParsed, PoolUpdated, Tick, NotSettled, Answered, EvidenceProvided,
                  Observed, EpisodeDrained)

    def __init__(self, reasoner: Reasoner, blobs: BlobStore, config: PlannerConfig = PlannerConfig(),
                 explorer: ExplorationPolicy | None = None, *, team_explorers: Sequence[ExplorationPolicy] = (),
                 allocation: Allocation | None = None, allocation_name: str = "") -> None:
        """``explorer``: the exploration policy (None: the built-in ``Explorer`` with its defaults).
        ``team_explorers``: the policies of the team's other robots (none: a single agent); ``allocation``
        assigns the team's robots to questions (``allocation_name`` labels its decisions in the log)."""
        super().__init__()
        self.config, self.blobs, self.reasoner = config, blobs, reasoner
        first = explorer if explorer is not None else Explorer()
        self._robots = [_Robot(i, e) for i, e in enumerate((first, *team_explorers))]
        if len(self._robots) > 1 and allocation is None:
            raise ValueError("a team's Planner needs an allocation")
        self.allocation, self.allocation_name = allocation, allocation_name
        self.map = AgentMap()
        self.dead_ends: list[tuple[float, float]] = []
        self._scenario, self._max_steps = "", 1
        self._questions: dict[str, QuestionParsed] = {}
        self._pool: PoolUpdated = PoolUpdated()
        self._used: dict[str, int] = {}
        self._steps = 0
        self._tick_at: float | None = None
        self._summary = MapSummary()
        self._answered: set[str] = set()
        self._released: set[tuple[int, str, float]] = set()  # (robot, qid, t): not to be helped again at t
        self._last_allocation: tuple = ()
        # Frontier views built at earlier steps: most frontiers are unchanged by one more view.
        self._frontier_views: dict[tuple, FrontierView] = {}
        # Per frontier centroid: how many dead ends were checked, and whether one was near. Dead ends
        # are only appended (or all cleared), so only the new ones need a look.
        self._blocked: dict[tuple[float, float], tuple[int, bool]] = {}

    @property
    def explorer(self) -> ExplorationPolicy:
        """The first robot's exploration policy (a single agent's)."""
        return self._robots[0].explorer

    @property
    def team(self) -> bool:
        return len(self._robots) > 1

    def state(self) -> tuple:
        return (self._scenario, tuple(self._questions), self._pool, tuple(r.state() for r in self._robots),
                tuple(sorted(self._used.items())), self._steps, self._tick_at, tuple(self.dead_ends), self._summary,
                tuple(sorted(self._answered)), tuple(sorted(self._released)), self.map.explored.tobytes())

    # ------------------------------------------------------------------------------- what it hears
    def on_episode_start(self, msg: EpisodeStart) -> Outbox:
        self._scenario, self._max_steps = msg.scenario, msg.max_steps
        return []

    def on_question_parsed(self, msg: QuestionParsed) -> Outbox:
        self._questions[msg.qid] = msg
        return []

    def on_pool_updated(self, msg: PoolUpdated) -> Outbox:
        self._pool = msg
        standing = any(r.mode is _Mode.IDLE and r.current is None for r in self._robots)
        return self._tick(msg.t) if standing else []

    def on_answered(self, msg: Answered) -> Outbox:
        if not self.team:
            return self._single_answered(msg)
        self._answered.add(msg.qid)
        out: Outbox = []
        for r in self._robots:
            if r.settling == msg.qid:
                r.settling, r.mode = None, _Mode.IDLE
                out += self._tick(msg.t)
            elif r.current == msg.qid and r.mode is not _Mode.MOVING:  # a moving robot ends its step first
                r.current = None
                if r.mode is not _Mode.IDLE:
                    r.mode = _Mode.IDLE
                out += self._tick(msg.t)
        return out

    def _single_answered(self, msg: Answered) -> Outbox:
        r = self._robots[0]
        if r.settling == msg.qid:
            r.settling, r.mode = None, _Mode.IDLE
            return self._tick(msg.t)
        if r.current == msg.qid:
            r.current = None
            if r.mode is _Mode.STOPPING:
                r.mode = _Mode.IDLE
                return self._tick(msg.t)
        return []

    def on_not_settled(self, msg: NotSettled) -> Outbox:
        r = next((r for r in self._robots if r.mode is _Mode.SETTLING and r.settling == msg.qid), None)
        if r is None:
            return []
        r.settling, r.current = None, msg.qid
        return self._plan(r, msg.t)

    # ---------------------------------------------------------------------------------- selection
    def on_tick(self, msg: Tick) -> Outbox:
        self._tick_at = None
        return self._team_tick(msg.t) if self.team else self._single_tick(msg.t)

    def _single_tick(self, t: float) -> Outbox:
        """A single agent: keep the question (unless a selectable one beats it by the margin), or take the
        pool's first selectable question (the paper's rule)."""
        r = self._robots[0]
        if r.mode is not _Mode.IDLE:
            return []
        out: Outbox = []
        if r.current is not None and self.config.preempt:
            better = self._should_preempt(r.current)
            if better is not None:
                out.append(Preempted(t=t, qid=r.current, by=better))
                r.current = None
        if r.current is not None:
            return out + self._plan(r, t)
        top = self._top()
        if top is None:
            return out
        qid = top.qid
        out.append(Selected(t=t, qid=qid, priorities=self._priorities()))
        if self._used.get(qid, 0) == 0:
            r.explorer.reset()
            if not self.config.shared_memory:
                out += self._restart_memory(r, t, qid)
        r.mode, r.settling = _Mode.SETTLING, qid
        out.append(SettleRequested(t=t, qid=qid, used_steps=self._used.get(qid, 0)))
        return out

    def _priorities(self) -> dict[str, float]:
        return {e.qid: round(e.priority, 6) for e in self._pool.entries}

    def _team_tick(self, t: float) -> Outbox:
        """A team: the allocation assigns the standing robots to the open questions; robots left without
        one help with a question being explored (``team.help_choice``); each robot then settles, plans or
        keeps planning for its question."""
        standing = [r for r in self._robots if r.mode is _Mode.IDLE]
        if not standing:
            return []
        mine = {r.current for r in standing if r.current}
        busy = {q for r in self._robots if r.mode is not _Mode.IDLE for q in (r.current, r.settling) if q} - mine
        candidates = [e for e in self._pool.entries if (not self._pool.gate or e.status == "ready" or e.qid in mine)
                      and e.qid not in busy and e.qid not in self._answered]
        view = allocation_view(standing, candidates, self._questions, self._summary, self._max_steps,
                               fifo=self._pool.fifo, preempt=self.config.preempt, margin=self.config.preempt_margin)
        decision = check_decision(self.allocation, view, self.allocation.allocate(view))  # type: ignore[union-attr]
        leads, reasons = dict(decision.assignments), dict(decision.reasons)
        # What is being explored once these decisions stand: the moving robots' and the kept questions
        # (a question just given to a robot goes to the Finishing Module first: nobody helps with it yet).
        exploring = {r.index: r.current for r in self._robots if r.mode is not _Mode.IDLE and r.current}
        exploring.update({r.index: r.current for r in standing if r.current and leads.get(r.index) == r.current})
        for r in standing:
            if r.index not in leads:
                choice = help_choice(r.index, self._pool.entries, exploring, self._released, t)
                if choice is not None:
                    leads[r.index] = choice
                    reasons[r.index] = f"helps with {choice}: no open question is left for it"
        out: Outbox = []
        if any(leads.get(r.index) != r.current for r in standing):
            out.append(Allocated(t=t, policy=self.allocation_name, assignments=tuple(
                Assignment(robot=r.index, qid=leads.get(r.index), reason=reasons.get(r.index, "nothing open for it"))
                for r in standing)))
        for r in standing:  # robots leaving a question first, so that no module sees a question held twice
            new = leads.get(r.index)
            if r.current is not None and new != r.current:
                out.append(Preempted(t=t, qid=r.current, by=new, robot=r.index) if new is not None else
                           Released(t=t, qid=r.current, robot=r.index, reason="its question went to another robot"))
                r.current = None
        explored = set(exploring.values())
        for r in standing:
            new = leads.get(r.index)
            if new is None:
                continue
            if r.current == new:
                out += self._plan(r, t)
                continue
            out.append(Selected(t=t, qid=new, priorities=self._priorities(), robot=r.index))
            if r.served != new:
                r.explorer.reset()
            if new in explored:  # another robot explores for it: join in, memory was asked already
                r.current = new
                out += self._plan(r, t)
            else:
                r.mode, r.settling = _Mode.SETTLING, new
                out.append(SettleRequested(t=t, qid=new, used_steps=self._used.get(new, 0)))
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

    def _restart_memory(self, r: _Robot, t: float, qid: str) -> Outbox:
        """Explore-EQA: the question starts from empty memory and an empty map, but for the latest view."""
        self.map.reset()
        self.dead_ends.clear()
        self._blocked.clear()
        if r.last_obs is not None:
            self._integrate(r.last_obs)
        return [MemoryReset(t=t, qid=qid), self._map_published(t)]

    # ---------------------------------------------------------------------------------- the steps
    def _plan(self, r: _Robot, t: float) -> Outbox:
        r.mode = _Mode.PLANNING
        q = self._questions[r.current]  # type: ignore[index]
        purpose = f"plan:{self._steps}:{r.index}" if self.team else f"plan:{self._steps}"
        return [self.ask_evidence(t, purpose, q)]

    def _robot_of(self, purpose: str) -> _Robot:
        parts = purpose.split(":")
        return self._robots[int(parts[2]) if len(parts) > 2 else 0]

    def on_evidence_provided(self, msg: EvidenceProvided) -> Outbox:
        r = self._robot_of(msg.purpose)
        if r.mode is not _Mode.PLANNING or r.pose is None:
            return []
        qid = r.current
        if qid is None and not self.team:
            return []
        if qid is None or qid in self._answered:  # a team's robot whose question was answered meanwhile
            r.mode, r.current = _Mode.IDLE, None
            return self._tick(msg.t)
        q = self.question_view(self._questions[qid])
        pose = r.pose
        frontiers = self._summary.frontiers
        others = [x for x in self._robots if x is not r and x.current == qid]
        if others:  # never the frontier another robot walks to for the same question
            frontiers = unclaimed(frontiers, [x.target for x in others if x.target is not None])
            if self._used.get(qid, 0) + sum(x.mode is _Mode.MOVING for x in others) >= self._max_steps:
                return self._release(r, msg.t, "the steps under way take the rest of its budget")
        target = r.explorer.next_target(q, pose, self.map, frontiers, msg.snapshots[0], self.reasoner)
        if target is None and others:
            return self._release(r, msg.t, "nothing left there that another robot is not exploring")
        if target is not None and others and claimed(target, [x.target for x in others if x.target is not None]):
            return self._release(r, msg.t, f"another robot walks there already ({target.reason})")
        if target is None and (not r.looked_around or (self._used.get(qid, 0) == 0 and self.config.min_one_step)):
            target = r.explorer.look_around(pose)
        if target is None:
            r.mode = _Mode.STOPPING
            return [StopRequested(t=msg.t, qid=qid, used_steps=self._used.get(qid, 0), max_steps=self._max_steps,
                                  exhausted=True, reason=r.explorer.done_reason)]
        r.mode, r.target, r.served = _Mode.MOVING, target, qid
        p = target.pose
        return [MoveCommand(t=msg.t, to=body_name(r.index), qid=qid, target=(p.x, p.y, p.yaw), reason=target.reason)]

    def _release(self, r: _Robot, t: float, reason: str) -> Outbox:
        """A team's robot leaves its question to the others exploring for it; it may help elsewhere at once."""
        qid = r.current
        assert qid is not None
        self._released.add((r.index, qid, t))
        r.mode, r.current = _Mode.IDLE, None
        return [Released(t=t, qid=qid, robot=r.index, reason=reason), *self._tick(t)]

    def on_observed(self, msg: Observed) -> Outbox:
        r = self._robots[msg.robot]
        before = r.pose
        self._integrate(msg)
        r.pose, r.last_obs = Pose(*msg.pose), msg
        if msg.step == 0 or r.mode is not _Mode.MOVING or r.current is None:
            return [self._map_published(msg.t)]
        qid, target = r.current, r.target
        assert target is not None and before is not None
        dead = r.explorer.reached_or_stuck(before, r.pose)
        if dead is not None:
            self.dead_ends.append(dead)
        r.looked_around = target.reason == "look around"
        self._used[qid] = self._used.get(qid, 0) + 1
        self._steps += 1
        r.mode, r.target = _Mode.IDLE, None
        published = self._map_published(msg.t)
        summary = published.summary
        p = r.pose
        frontiers = tuple((round(f.centroid[0], 2), round(f.centroid[1], 2)) for f in summary.frontiers
                          if f.gain_m2 >= r.explorer.min_gain_m2)
        step = StepTaken(t=msg.t, qid=qid, step=self._steps, pose=(round(p.x, 3), round(p.y, 3), round(p.yaw, 4)),
                         target=(round(target.pose.x, 3), round(target.pose.y, 3)), frontiers=frontiers,
                         robot=r.index)
        if qid in self._answered:  # answered while this robot was on its way: the step is spent, nothing to stop
            r.current = None
            return [step, published, *self._tick(msg.t)]
        return [
            step,
            published,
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

    def _map_published(self, t: float) -> MapPublished:
        """The map summary after a step and the map's labelled room segments (for Group Memory to place
        the objects it remembers)."""
        summary = self._publish()
        found = self.map.room_grid()
        rooms = None
        if found is not None:
            (i0, j0), grid, labels = found
            ox, oy = self.map.origin or (0.0, 0.0)
            res = self.map.resolution
            rooms = RoomGrid.encode((ox + i0 * res, oy + j0 * res), res, grid, labels)
        return MapPublished(t=t, summary=summary, rooms=rooms)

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
