"""GroupMemory keeps its snapshots up to date as items arrive (track views by id, views per room, the
per-target flags, the retriever's id array): each equals what a recount from the items gives."""

from __future__ import annotations

import numpy as np

from coneqsa.memory.group_memory import GroupMemory, track_view
from coneqsa.types import Box, Detection, Pose, SemanticRecord

ROOMS = ("kitchen", "bedroom", "", "living room")
LABELS = ("chair", "table", "cup", "lamp", "sofa")


def _records(n: int, seed: int = 3) -> list[SemanticRecord]:
    rng = np.random.default_rng(seed)
    out = []
    for step in range(n):
        dets = tuple(
            Detection(label=str(rng.choice(LABELS)), confidence=float(rng.uniform(0.3, 0.99)),
                      position=(float(rng.uniform(0, 6)), float(rng.uniform(0, 6)), 0.5),
                      box=Box(0, 0, 5, 5), attributes={"color": str(rng.choice(["red", "blue"]))},
                      distance_m=float(rng.uniform(0.5, 5)))
            for _ in range(int(rng.integers(0, 4))))
        out.append(SemanticRecord(step=step, pose=Pose(float(step), 0.0), room=str(rng.choice(ROOMS)),
                                  caption=f"view {step}", detections=dets))
    return out


def _recount(mem: GroupMemory) -> dict[str, int]:
    out: dict[str, int] = {}
    for it in mem.items:
        if it.record.room:
            out[it.record.room] = out.get(it.record.room, 0) + 1
    return out


def test_snapshots_equal_a_recount_after_every_add_and_reset() -> None:
    mem = GroupMemory()
    for i, rec in enumerate(_records(150)):
        if i == 90:
            mem.reset()
        mem.add(rec)
        assert mem.views_per_room() == _recount(mem)
        want = tuple(track_view(t) for t in mem.objects if t.confidence >= 0.3)
        assert mem.track_views(0.3) == want
    assert len(mem.objects) > 0 and len(mem) == 60


def test_views_per_room_is_a_copy() -> None:
    mem = GroupMemory()
    for rec in _records(5):
        mem.add(rec)
    snap = mem.views_per_room()
    snap["attic"] = 99
    assert "attic" not in mem.views_per_room()


def test_target_flags_and_ids_grow_past_their_buffers() -> None:
    mem = GroupMemory()
    records = _records(200, seed=8)
    for i, rec in enumerate(records):
        mem.add(rec)
        if i % 37 == 0 or i == len(records) - 1:
            hits = mem.search("a red chair", k=len(mem), targets=("chairs",))
            saw = {it.item_id for it in mem.items if mem.saw_target(it.item_id, ("chair",))}
            # every item that saw a chair ranks above every item that did not (bonus 1.0)
            flags = [h.item_id in saw for h, _ in hits]
            assert flags == sorted(flags, reverse=True) and sum(flags) == len(saw)
            assert sorted(h.item_id for h, _ in hits) == list(range(len(mem)))
    ids, scores = mem.retriever.scores("a red chair")
    assert sorted(ids.tolist()) == list(range(200)) and scores.shape == (200,)
