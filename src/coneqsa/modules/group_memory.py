"""Group Memory as a module: it owns the memory items, the object map and the retriever of a scenario.

It is written by observations, every robot's of a team (once each: a redelivered observation of a step
already applied is ignored, so a track's confidence never grows from a duplicate), and it answers evidence requests with
snapshots: the top-K items its retriever finds for each question, the object tracks, the views per
room, and the latest map summary the Planner published. A track's room is that of the Planner's room
segment holding it, where the map has one there, else the room its views were taken in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from coneqsa.memory.group_memory import GroupMemory
from coneqsa.modules.base import Module, Outbox
from coneqsa.protocol.evidence import EvidenceSnapshot, MapSummary, TrackView
from coneqsa.protocol.messages import (
    EpisodeClosing,
    EvidenceProvided,
    EvidenceRequested,
    MapPublished,
    MemoryChanged,
    MemoryReset,
    Observed,
    RecordView,
    ScenarioFinished,
)
from coneqsa.protocol.room_grid import RoomGrid, rooms_at
from coneqsa.types import Box, Detection, Pose, SemanticRecord

__all__ = ["GroupMemoryConfig", "GroupMemoryModule", "record_from_view", "record_view"]


@dataclass(frozen=True, slots=True)
class GroupMemoryConfig:
    """``retrieve_k`` items per snapshot; tracks from ``track_floor`` confidence (every track a reasoner
    or the Planner may use: the symbolic reasoner reads the whole object map, so snapshots carry it all)."""

    retrieve_k: int = 8
    track_floor: float = 0.3
    remembered_floor: float = 0.6


class GroupMemoryModule(Module):
    """The built-in Group Memory (``group-memory``); a method's ``[memory]`` sets its ``Params``."""

    Params: ClassVar[type] = GroupMemoryConfig
    name = "memory"
    subscribes = (Observed, MapPublished, MemoryReset, EvidenceRequested, EpisodeClosing)

    def __init__(self, config: GroupMemoryConfig = GroupMemoryConfig(), memory: GroupMemory | None = None) -> None:
        super().__init__()
        self.config = config
        self.memory = memory if memory is not None else GroupMemory()  # an empty one is falsy (len 0)
        self._map = MapSummary()
        self._rooms: tuple[RoomGrid, np.ndarray] | None = None
        self._refiled: dict[int, tuple[TrackView, str, TrackView]] = {}
        self._last: SemanticRecord | None = None
        self._last_ref: str | None = None
        self._applied: set[tuple[int, int]] = set()  # (robot, step) of every observation written
        self._version = 0
        self._tracks: tuple[tuple[int, RoomGrid | None], tuple[TrackView, ...], dict[str, int]] | None = None
        self._retrieved: dict[tuple[int, str], tuple] = {}

    def state(self) -> tuple:
        items = tuple((i.item_id, i.step, i.text, i.track_ids) for i in self.memory.items)
        rooms = None if self._rooms is None else self._rooms[0]
        return (items, self.memory.track_views(), self._map, rooms, tuple(sorted(self._applied)), self._version)

    def on_observed(self, msg: Observed) -> Outbox:
        key = (msg.robot, msg.step)
        if key in self._applied:
            return []
        self._applied.add(key)
        self._last = record_from_view(msg.record)
        # A view with RGB names its image blob ("<sha256>:HxWxC") so that reasoners can show it.
        self._last_ref = None if msg.rgb is None else f"{msg.rgb.sha256}:{'x'.join(map(str, msg.rgb.shape))}"
        self.memory.add(self._last, ref=self._last_ref)
        self._version += 1
        return [MemoryChanged(t=msg.t, version=self._version)]

    def on_map_published(self, msg: MapPublished) -> Outbox:
        self._map = msg.summary
        if msg.rooms is None:
            self._rooms = None
        elif self._rooms is None or self._rooms[0] != msg.rooms:
            self._rooms = (msg.rooms, msg.rooms.decode())
        return []

    def on_memory_reset(self, msg: MemoryReset) -> Outbox:
        self.memory.reset()
        self._refiled.clear()
        if self._last is not None:
            self.memory.add(self._last, ref=self._last_ref)
        self._version += 1
        return []

    def on_evidence_requested(self, msg: EvidenceRequested) -> Outbox:
        tracks, views = self._track_cache()
        snaps = tuple(
            EvidenceSnapshot.model_construct(
                qid=q.qid, memory_version=self._version, items=self._items(q.qid, q.text, q.targets),
                tracks=tracks, track_scope="all", track_floor=self.config.track_floor,
                views_per_room=views, map=self._map)
            for q in msg.questions
        )
        return [EvidenceProvided(t=msg.t, to=msg.requester, purpose=msg.purpose, snapshots=snaps)]

    def on_episode_closing(self, msg: EpisodeClosing) -> Outbox:
        objects = tuple((t.label, round(t.position[0], 2), round(t.position[1], 2), round(t.confidence, 3))
                        for t in self.memory.objects.tracks(min_confidence=self.config.remembered_floor))
        return [ScenarioFinished(t=msg.t, scenario=msg.scenario, steps=msg.steps, objects=objects)]

    def _items(self, qid: str, text: str, targets: tuple[str, ...]) -> tuple:
        """The top-K items for a question, retrieved once per memory version (requests repeat within one)."""
        key = (self._version, qid)
        if key not in self._retrieved:
            if len(self._retrieved) > 64:
                self._retrieved.clear()
            self._retrieved[key] = self.memory.item_views(text, self.config.retrieve_k, targets)
        return self._retrieved[key]

    def _track_cache(self) -> tuple[tuple[TrackView, ...], dict[str, int]]:
        key = (self._version, None if self._rooms is None else self._rooms[0])
        if self._tracks is None or self._tracks[0] != key:
            self._tracks = (key, self._placed(self.memory.track_views(self.config.track_floor)),
                            self.memory.views_per_room())
        return self._tracks[1], self._tracks[2]

    def _placed(self, tracks: tuple[TrackView, ...]) -> tuple[TrackView, ...]:
        """The tracks with the room of the map's segment holding them, where there is one (a re-filed
        view is made once per track view and room: most tracks keep both from step to step)."""
        if self._rooms is None or not tracks:
            return tracks
        grid, cells = self._rooms
        rooms = rooms_at(grid, cells, np.array([t.position[:2] for t in tracks], dtype=np.float64))
        out = []
        for t, room in zip(tracks, rooms, strict=True):
            if room is None or room == t.room:
                out.append(t)
                continue
            hit = self._refiled.get(t.track_id)
            if hit is None or hit[0] is not t or hit[1] != room:
                hit = self._refiled[t.track_id] = (t, room, t.model_copy(update={"room": room}))
            out.append(hit[2])
        return tuple(out)


def record_view(r: SemanticRecord) -> RecordView:
    """A semantic record as it travels."""
    return RecordView(step=r.step, pose=(r.pose.x, r.pose.y, r.pose.yaw), room=r.room, caption=r.caption,
                      detections=tuple(
                          {"label": d.label, "confidence": d.confidence, "position": d.position,
                           "box": (d.box.row0, d.box.col0, d.box.row1, d.box.col1),
                           "attributes": d.attributes, "distance_m": d.distance_m}
                          for d in r.detections))


def record_from_view(v: RecordView) -> SemanticRecord:
    return SemanticRecord(step=v.step, pose=Pose(*v.pose), room=v.room, caption=v.caption, detections=tuple(
        Detection(label=d.label, confidence=d.confidence, position=d.position, box=Box(*d.box),
                  attributes=dict(d.attributes), distance_m=d.distance_m) for d in v.detections))
