"""ObjectMap: merging one instance's detections across views, keeping distinct instances apart."""

from __future__ import annotations

import numpy as np
import pytest

from coneqsa.errors import ValidationError
from coneqsa.memory.object_map import ObjectMap
from coneqsa.types import Box, Detection, Pose, SemanticRecord

BOX = Box(10, 10, 40, 40)


def det(label: str, pos: tuple[float, float, float], conf: float = 0.9, dist: float = 2.0,
        **attributes: str) -> Detection:
    return Detection(label=label, confidence=conf, position=pos, box=BOX, attributes=attributes,
                     distance_m=dist)


def record(step: int, *detections: Detection, room: str = "kitchen") -> SemanticRecord:
    return SemanticRecord(step=step, pose=Pose(0.0, 0.0, 0.0), room=room, caption="",
                          detections=tuple(detections))


def test_one_object_seen_from_three_poses_with_noise_is_one_track() -> None:
    rng = np.random.default_rng(7)
    truth = np.array([2.0, 1.0, 0.4])
    om = ObjectMap()
    for step in range(3):
        noisy = truth + rng.normal(0.0, 0.1, 3)
        om.add(record(step, det("stove", tuple(noisy), dist=2.5)), item_id=step)
    assert len(om) == 1
    (track,) = om.tracks()
    assert track.label == "stove" and track.n_views == 3 and track.item_ids == [0, 1, 2]
    assert np.linalg.norm(np.array(track.position) - truth) < 0.2


def test_four_chairs_point_six_metres_apart_stay_four_tracks() -> None:
    rng = np.random.default_rng(3)
    chairs = [np.array([1.0 + 0.6 * i, 2.0, 0.45]) for i in range(4)]
    om = ObjectMap()
    for step in range(3):
        views = [det("chair", tuple(c + rng.normal(0.0, 0.05, 3)), dist=2.0 + 0.5 * step) for c in chairs]
        order = rng.permutation(4)  # the detector reports them in any order
        om.add(record(step, *[views[i] for i in order]), item_id=step)
    assert om.count("chair") == 4
    assert sorted(t.n_views for t in om.tracks()) == [3, 3, 3, 3]
    xs = sorted(t.position[0] for t in om.tracks())
    assert np.allclose(xs, [1.0, 1.6, 2.2, 2.8], atol=0.1)


def test_two_detections_of_one_record_never_merge() -> None:
    om = ObjectMap()
    ids = om.add(record(0, det("cup", (1.0, 1.0, 0.8)), det("cup", (1.03, 1.0, 0.8))), item_id=0)
    assert len(set(ids)) == 2 and len(om) == 2
    # A later single view at the same spot joins one of them; it does not make a third.
    later = om.add(record(1, det("cup", (1.01, 1.0, 0.8))), item_id=1)
    assert later[0] in ids and len(om) == 2


def test_different_labels_do_not_merge_but_confusable_ones_do() -> None:
    om = ObjectMap()
    om.add(record(0, det("cup", (1.0, 1.0, 0.8))), 0)
    om.add(record(1, det("book", (1.0, 1.0, 0.8))), 1)
    assert len(om) == 2
    om = ObjectMap()
    om.add(record(0, det("chair", (1.0, 1.0, 0.45), conf=0.9)), 0)
    om.add(record(1, det("armchair", (1.05, 1.0, 0.45), conf=0.5)), 1)
    om.add(record(2, det("chair", (0.97, 1.0, 0.45), conf=0.8)), 2)
    assert len(om) == 1
    (track,) = om.tracks()
    assert track.label == "chair" and set(track.label_votes) == {"chair", "armchair"}
    strict = ObjectMap(similar={})
    strict.add(record(0, det("chair", (1.0, 1.0, 0.45))), 0)
    strict.add(record(1, det("armchair", (1.05, 1.0, 0.45))), 1)
    assert len(strict) == 2


def test_merge_radius_grows_with_detection_distance() -> None:
    om = ObjectMap()
    assert om.gate(8.0, "cup") > om.gate(0.5, "cup")
    assert om.gate(1.0, "bed") > om.gate(1.0, "cup")  # a big object's centroid moves more
    offset = 0.5
    assert om.gate(0.5, "cup") < offset < om.gate(8.0, "cup")
    near = ObjectMap()
    near.add(record(0, det("cup", (1.0, 1.0, 0.8), dist=0.5)), 0)
    near.add(record(1, det("cup", (1.0 + offset, 1.0, 0.8), dist=0.5)), 1)
    assert len(near) == 2
    far = ObjectMap()
    far.add(record(0, det("cup", (1.0, 1.0, 0.8), dist=8.0)), 0)
    far.add(record(1, det("cup", (1.0 + offset, 1.0, 0.8), dist=8.0)), 1)
    assert len(far) == 1


def test_attribute_votes_favour_near_confident_views() -> None:
    om = ObjectMap()
    for step in range(3):
        om.add(record(step, det("stove", (2.0, 1.0, 0.45), conf=0.4, dist=6.0, state="off")), step)
    om.add(record(3, det("stove", (2.0, 1.0, 0.45), conf=0.95, dist=1.0, state="on")), 3)
    (track,) = om.tracks()
    value, support = track.attribute("state")
    assert value == "on" and 0.5 < support < 1.0
    assert track.attribute("color") == (None, 0.0)
    votes = track.attribute_votes("state")
    assert votes["on"] > votes["off"]


def test_confidence_grows_with_repeated_views() -> None:
    om = ObjectMap()
    om.add(record(0, det("plant", (1.0, 1.0, 0.5), conf=0.6)), 0)
    once = om.tracks()[0].confidence
    om.add(record(1, det("plant", (1.02, 1.0, 0.5), conf=0.6)), 1)
    twice = om.tracks()[0].confidence
    assert 0.55 < once < twice < 1.0
    assert om.tracks()[0].max_confidence == pytest.approx(0.6)
    assert om.count("plant", min_confidence=0.7) == 1
    assert om.count("plant", min_confidence=0.9) == 0


def test_room_and_label_queries() -> None:
    om = ObjectMap()
    om.add(record(0, det("sofa", (1.0, 1.0, 0.4)), det("tv", (3.0, 1.0, 1.0)), room="living room"), 0)
    om.add(record(1, det("bed", (9.0, 9.0, 0.3)), room="bedroom"), 1)
    om.add(record(2, det("bed", (9.0, 9.1, 0.3)), room="bedroom"), 2)
    assert [t.label for t in om.tracks(room="living room")] == ["sofa", "tv"]
    assert om.count("bed", room="bedroom") == 1 and om.count("bed", room="kitchen") == 0
    assert om.tracks(label="bed")[0].room == "bedroom"
    assert om.track(0).label == "sofa"
    with pytest.raises(ValidationError, match="track_id"):
        om.track(9)


def test_nearby_finds_what_is_on_and_next_to_an_object() -> None:
    om = ObjectMap()
    om.add(record(0, det("dining table", (1.0, 1.0, 0.37)), det("cup", (1.1, 1.0, 0.8)),
                  det("chair", (1.7, 1.0, 0.45)), det("book", (5.0, 5.0, 0.8))), 0)
    table = om.tracks(label="dining table")[0]
    on_top = om.nearby(table.position, 0.5, above=True)
    assert [t.label for t in on_top] == ["cup"]
    around = om.nearby(table.position, 1.0, exclude=table.track_id)
    assert [t.label for t in around] == ["cup", "chair"]  # nearest first


def test_add_is_deterministic_and_reset_empties() -> None:
    rng = np.random.default_rng(0)
    recs = [record(s, *[det("chair", tuple(rng.uniform(0, 3, 3)), conf=float(rng.uniform(0.3, 1)))
                        for _ in range(3)]) for s in range(6)]

    def build() -> ObjectMap:
        om = ObjectMap()
        for i, r in enumerate(recs):
            om.add(r, i)
        return om

    a, b = build(), build()
    def summary(om: ObjectMap) -> list[tuple]:
        return [(t.position, t.n_views, t.item_ids, t.label) for t in om]

    assert summary(a) == summary(b)
    a.reset()
    assert len(a) == 0 and a.tracks() == [] and a.nearby((0.0, 0.0), 10.0) == []


def test_invalid_settings_are_rejected() -> None:
    with pytest.raises(ValidationError, match="merge_radius_m"):
        ObjectMap(merge_radius_m=0.0)
