"""Group Memory's store: the memory items of every observation, the object map and a retriever.

One GroupMemory is shared by all questions of a scenario (ConEQsA, Memory-EQA) or reset for each
question (Explore-EQA). It is written from semantic records only, never from instance images. The
agent's occupancy map is the Planner's (``modules/planner.py``); evidence snapshots combine both.

Retrieval rule (``retrieve`` / ``search``): every item gets its cosine score against the query; an item
that *saw a target* gets ``target_bonus`` added. An item saw a target when the target, normalised
(lowercase, plurals stripped), equals the item's room or one of its detection labels, or is the
trailing words of one ("table" matches "dining table"). With the default bonus of 1.0 every item that
saw a target ranks above every item that did not; ties go to the lower item id. Without targets this
is the plain FAISS top-k.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from coneqsa.errors import Problem, ValidationError
from coneqsa.memory.growing_array import GrowingArray
from coneqsa.memory.object_map import ObjectMap, ObjectTrack
from coneqsa.memory.retriever import FaissRetriever, TextEmbedder, normalize_label
from coneqsa.protocol.evidence import MemoryItemView, TrackView
from coneqsa.reasoning.commonsense import shipped_similar_labels
from coneqsa.types import Pose, SemanticRecord

__all__ = ["GroupMemory", "MemoryItem", "item_text", "track_view"]


@dataclass(frozen=True, slots=True)
class MemoryItem:
    """One observation as remembered: where and when, a reference to its image, and its semantic record.

    ``observation_ref`` names where an image could be stored ("scope/step"); no image is kept.
    ``track_ids`` are the object tracks its detections were merged into, in detection order.
    """

    item_id: int
    step: int
    pose: Pose
    observation_ref: str
    record: SemanticRecord
    text: str
    track_ids: tuple[int, ...] = ()


def item_text(record: SemanticRecord) -> str:
    """The text embedded for a record: room, caption, then its distinct detection labels."""
    labels = ", ".join(sorted({d.label for d in record.detections if d.label}))
    parts = (p.strip().rstrip(".").strip() for p in (record.room, record.caption, labels))
    return ". ".join(p for p in parts if p)


def _suffixes(names: Iterable[str]) -> frozenset[str]:
    """Every trailing run of words of every name: what a target may equal to match it."""
    out = set()
    for n in names:
        words = n.split()
        out.update(" ".join(words[i:]) for i in range(len(words)))
    return frozenset(out)


class GroupMemory:
    """Memory items plus the ObjectMap (``objects``) and a FAISS retriever."""

    def __init__(
        self,
        embedder: TextEmbedder | None = None,
        merge_radius_m: float = 0.25,
        *,
        scope: str = "memory",
        target_bonus: float = 1.0,
    ) -> None:
        # Labels merged as look-alikes are the agent's own (the shipped commonsense), not the world's.
        self.objects = ObjectMap(merge_radius_m=merge_radius_m, similar=shipped_similar_labels())
        self.retriever = FaissRetriever(embedder)
        self.target_bonus = float(target_bonus)
        self.scope = scope
        self._items: list[MemoryItem] = []
        self._names: list[frozenset[str]] = []
        self._views: list[TrackView] = []  # by track id (ids are 0, 1, ... in creation order)
        self._rooms: dict[str, int] = {}  # room label -> items taken there, in first-seen order
        # Item views by (item id, score): an item never changes, and its score for a question is the same
        # at every step, so each step's retrieval mostly finds views already built.
        self._item_views: dict[tuple[int, float, float], MemoryItemView] = {}
        self._saw_lists: dict[tuple[str, ...], GrowingArray] = {}
        self._wanted: dict[tuple[str, ...], tuple[str, ...]] = {}

    def reset(self, scope: str | None = None) -> None:
        """Forgets everything."""
        self._views = []
        self._rooms = {}
        self._item_views = {}
        self._saw_lists = {}
        self.objects.reset()
        self.retriever.reset()
        self._items.clear()
        self._names.clear()
        if scope is not None:
            self.scope = scope

    @property
    def items(self) -> tuple[MemoryItem, ...]:
        return tuple(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def item(self, item_id: int) -> MemoryItem:
        if not 0 <= item_id < len(self._items):
            why = f"{item_id} not in [0, {len(self._items)})"
            raise ValidationError("no such memory item", [Problem("GroupMemory.item", "item_id", why)])
        return self._items[item_id]

    def add(self, record: SemanticRecord, *, ref: str | None = None) -> MemoryItem:
        """Writes one annotated observation: object map and retriever."""
        item_id = len(self._items)
        track_ids = self.objects.add(record, item_id)
        for tid in track_ids:
            view = track_view(self.objects.track(tid))
            if tid == len(self._views):
                self._views.append(view)
            else:
                self._views[tid] = view
        text = item_text(record)
        self.retriever.add(item_id, text)
        item = MemoryItem(
            item_id=item_id,
            step=record.step,
            pose=record.pose,
            observation_ref=ref if ref is not None else f"{self.scope}/{record.step}",
            record=record,
            text=text,
            track_ids=tuple(track_ids),
        )
        self._items.append(item)
        if record.room:
            self._rooms[record.room] = self._rooms.get(record.room, 0) + 1
        names = {normalize_label(d.label) for d in record.detections if d.label}
        if record.room:
            names.add(normalize_label(record.room))
        self._names.append(_suffixes(names))
        return item

    def saw_target(self, item_id: int, targets: Iterable[str]) -> bool:
        """Whether the item's room or a detection label matches one of the targets (see the module doc)."""
        names = self._names[item_id]
        return any(" ".join(t.split()) in names for t in (normalize_label(t) for t in targets) if t)

    def search(self, query: str, k: int = 5, targets: Iterable[str] = ()) -> list[tuple[MemoryItem, float]]:
        """The ``k`` best items with their scores, by the retrieval rule of the module docstring."""
        wanted = self._normalised(tuple(targets))
        if not wanted:
            return [(self._items[i], s) for i, s in self.retriever.search(query, k)]
        if k <= 0:
            return []
        ids, scores = self.retriever.scores(query)
        total = scores + np.where(self._saw(wanted)[ids], self.target_bonus, 0.0)
        order = np.lexsort((ids, -total))[:k]  # score descending, then item id (ids are distinct)
        return [(self._items[i], s) for i, s in zip(ids[order].tolist(), total[order].tolist(), strict=True)]

    def _normalised(self, targets: tuple[str, ...]) -> tuple[str, ...]:
        """The targets as item names are stored (normalised, blank ones dropped), worked out once per
        target tuple (a question asks with the same targets at every step)."""
        found = self._wanted.get(targets)
        if found is None:
            if len(self._wanted) > 256:
                self._wanted.clear()
            found = self._wanted[targets] = tuple(
                " ".join(t.split()) for t in (normalize_label(t) for t in targets) if t)
        return found

    def _saw(self, wanted: tuple[str, ...]) -> np.ndarray:
        """Per item id, whether the item saw one of ``wanted`` (normalised targets); items never change,
        so each list only grows with the items added since it was last asked for."""
        hits = self._saw_lists.get(wanted)
        if hits is None:
            if len(self._saw_lists) > 64:
                self._saw_lists.clear()
            hits = self._saw_lists[wanted] = GrowingArray(bool, capacity=64)
        hits.extend(any(t in names for t in wanted) for names in self._names[len(hits):])
        out = hits.filled
        out.flags.writeable = False  # shared by the callers of this step
        return out

    def retrieve(self, query: str, k: int = 5, targets: Iterable[str] = ()) -> list[MemoryItem]:
        """The ``k`` best items for ``query``; items that saw a target are boosted (module docstring)."""
        return [item for item, _ in self.search(query, k, targets)]

    # ------------------------------------------------------------------------------------ snapshots
    def track_views(self, min_confidence: float = 0.0) -> tuple[TrackView, ...]:
        """Every track reaching ``min_confidence``, in creation order, as plain data (views are rebuilt
        only for the tracks a write touched)."""
        return tuple(v for v in self._views if v.confidence >= min_confidence)

    def views_per_room(self) -> dict[str, int]:
        """How many memory items were taken in each room label (views without a label are not counted)."""
        return dict(self._rooms)  # counted as items are added; a copy, since snapshots keep it

    def item_views(self, query: str, k: int, targets: Iterable[str]) -> tuple[MemoryItemView, ...]:
        """The top-``k`` items for a question, by the retrieval rule of the module docstring."""
        out = []
        for it, score in self.search(query, k, targets):
            value = round(float(score), 6)
            key = (it.item_id, value, math.copysign(1.0, value))  # 0.0 and -0.0 are equal keys, not equal text
            view = self._item_views.get(key)
            if view is None:
                if len(self._item_views) > 4096:
                    self._item_views.clear()
                view = self._item_views[key] = MemoryItemView(
                    item_id=it.item_id, step=it.step, pose=(it.pose.x, it.pose.y, it.pose.yaw),
                    room=it.record.room, caption=it.record.caption,
                    labels=tuple(sorted({d.label for d in it.record.detections if d.label})),
                    score=value, image=it.observation_ref)
            out.append(view)
        return tuple(out)


def track_view(t: ObjectTrack) -> TrackView:
    """A track as plain data: label, confidence, position, room and best attribute values."""
    attrs = {}
    for key in t.attribute_keys():
        value, share = t.attribute(key)
        if value is not None:
            attrs[key] = (value, share)
    return TrackView.model_construct(track_id=t.track_id, label=t.label, confidence=t.confidence,
                                     position=t.position, room=t.room, n_views=t.n_views, attributes=attrs,
                                     label_views=t.label_views, mean_logit=round(t.mean_logit, 6))
