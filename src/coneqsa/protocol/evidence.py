"""What a reasoner may see: an evidence snapshot built by Group Memory and the Planner's map summary.

A reasoner never touches live memory. Group Memory answers an evidence request with a snapshot: the
top-K memory items its retriever finds for the question, the object tracks (all of them, or only the
relevant ones: ``track_scope`` says which, ``track_floor`` the lowest confidence included), the views
taken per room label, and the latest map summary the Planner published. Everything here is plain
data, so a snapshot can be rendered into a prompt, sent over a wire or cached.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel

from coneqsa.protocol.envelope import WIRE_CONFIG

__all__ = ["EvidenceSnapshot", "FrontierView", "MapSummary", "MemoryItemView", "QuestionView", "TrackView"]

_FROZEN = WIRE_CONFIG


class QuestionView(BaseModel):
    """A question as the agent understood it: its text, choices and the Parser's structured reading."""

    model_config = _FROZEN

    qid: str
    text: str
    choices: tuple[str, ...]
    kind: str
    targets: tuple[str, ...] = ()
    object: str | None = None
    room: str | None = None
    room_type: str | None = None
    landmark: str | None = None
    attribute: str | None = None
    relation: str | None = None
    scope: Literal["local", "global"] = "global"
    urgency: float = 0.0
    asks: Literal["subject", "reference"] | None = None


class TrackView(BaseModel):
    """One remembered object: label, confidence, estimated position, the room of the views that saw it.

    ``attributes`` maps an attribute ("color", "state") to its best-supported value and that value's
    share of the votes. ``label_views`` counts the views that gave the winning label and ``mean_logit``
    is their mean confidence logit: with the detector's datasheet they tell a real object from a
    spurious one better than the fused ``confidence`` does.
    """

    model_config = _FROZEN

    track_id: int
    label: str
    confidence: float
    position: tuple[float, float, float]
    room: str | None = None
    n_views: int = 0
    attributes: dict[str, tuple[str, float]] = {}
    label_views: int = 0
    mean_logit: float = 0.0


class FrontierView(BaseModel):
    """A frontier of the agent's map: where it is, how much unknown area it opens, the rooms around it.

    ``room`` is the room label of the map near the centroid (probes 0.3 m apart); ``probe_rooms`` the
    labels at the centroid and 0.4 m around it; ``blocked`` is True when the agent already stood there
    without opening it (a dead end).
    """

    model_config = _FROZEN

    centroid: tuple[float, float]
    gain_m2: float
    cell: tuple[int, int]
    room: str | None = None
    probe_rooms: tuple[str, ...] = ()
    blocked: bool = False


class MapSummary(BaseModel):
    """The Planner's map as others may see it, published with each step.

    ``frontiers`` are the frontiers opening at least the Planner's minimum gain, best first;
    ``open_frontier_m2`` sums their gain per room label; ``dead_ends`` are the places where a frontier
    could not be opened; ``room_explored_m2`` is the explored area the map labels with each room (with
    ``open_frontier_m2``, how much of a room has been seen: the coverage that makes "not seen" evidence).
    """

    model_config = _FROZEN

    step: int = 0
    rooms_seen: tuple[str, ...] = ()
    frontiers: tuple[FrontierView, ...] = ()
    open_frontier_m2: dict[str, float] = {}
    dead_ends: tuple[tuple[float, float], ...] = ()
    explored_m2: float = 0.0
    room_explored_m2: dict[str, float] = {}


class MemoryItemView(BaseModel):
    """One retrieved memory item: the view's place, room, caption, labels, and its retrieval score.

    ``image`` names the stored image of the view (a blob content hash) when the environment gives RGB.
    """

    model_config = _FROZEN

    item_id: int
    step: int
    pose: tuple[float, float, float]
    room: str
    caption: str
    labels: tuple[str, ...] = ()
    score: float = 0.0
    image: str | None = None


class EvidenceSnapshot(BaseModel):
    """Everything a reasoner may use for one question at one moment (see the module docstring)."""

    model_config = _FROZEN

    qid: str
    memory_version: int
    items: tuple[MemoryItemView, ...] = ()
    tracks: tuple[TrackView, ...] = ()
    track_scope: Literal["all", "relevant"] = "all"
    track_floor: float = 0.0
    views_per_room: dict[str, int] = {}
    map: MapSummary = MapSummary()
