"""Rooms as places: the map's free space cut at doorways, segments labelled by the views taken inside them,
the grid that carries them to Group Memory, and the room Group Memory then gives a remembered object."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from coneqsa.memory.agent_map import AgentMap
from coneqsa.memory.room_segments import SegmentParams, segment_labels, segment_rooms
from coneqsa.modules.group_memory import GroupMemoryModule
from coneqsa.protocol.evidence import MapSummary, QuestionView
from coneqsa.protocol.messages import EvidenceRequested, MapPublished
from coneqsa.protocol.room_grid import RoomGrid, room_at
from coneqsa.types import Box, Detection, Pose, SemanticRecord

RES = 0.1


def _two_rooms(gap_cells: int) -> np.ndarray:
    """Two 4 x 4 m rooms side by side (x 0-4 m and 4.1-8.1 m), the wall between them opened by a gap of
    ``gap_cells`` cells in its middle."""
    free = np.ones((81, 40), dtype=bool)
    free[40, :] = False
    lo = 20 - gap_cells // 2
    free[40, lo:lo + gap_cells] = True
    return free


def test_a_doorway_splits_two_rooms_and_each_room_is_one_segment() -> None:
    seg, n = segment_rooms(_two_rooms(9), np.zeros((81, 40), dtype=bool), RES)  # a 0.9 m door
    left, right = seg[:40], seg[41:]
    assert len(np.unique(left)) == 1 and len(np.unique(right)) == 1  # every cell of a room, its corners too
    assert left[0, 0] != right[0, 0] and left[0, 0] > 0 and right[0, 0] > 0
    assert n >= 2 and set(np.unique(seg[_two_rooms(9)])) <= set(range(1, n + 1))


def test_the_compiled_labelling_numbers_components_as_scipy_does() -> None:
    from scipy import ndimage

    from coneqsa.memory.room_segments import _label4

    rng = np.random.default_rng(1)
    for _ in range(200):
        mask = rng.random((int(rng.integers(1, 50)), int(rng.integers(1, 50)))) < rng.uniform(0.2, 0.8)
        ours, n = _label4(mask)
        theirs, m = ndimage.label(mask, structure=ndimage.generate_binary_structure(2, 1))
        assert n == m and np.array_equal(ours, theirs)


def test_an_opening_wider_than_a_doorway_joins_the_rooms() -> None:
    seg, _ = segment_rooms(_two_rooms(25), np.zeros((81, 40), dtype=bool), RES)  # 2.5 m open plan
    assert seg[5, 5] == seg[75, 35] > 0


def test_occupied_cells_join_the_segment_they_border_within_reach() -> None:
    free = np.ones((60, 60), dtype=bool)
    occupied = np.zeros_like(free)
    free[20:26, 20:26], occupied[20:26, 20:26] = False, True  # a 0.6 m table: its centre is 0.3 m in
    free[34:54, 34:54], occupied[34:54, 34:54] = False, True  # a 2 m block: its centre is 1 m in
    seg, _ = segment_rooms(free, occupied, RES, SegmentParams(reach_m=0.6))
    room = seg[10, 10]
    assert room > 0 and seg[0, 0] == seg[59, 0] == seg[0, 59] == room  # the room's corners too
    assert seg[23, 23] == room and seg[35, 35] == room  # the table's centre, the block's edge
    assert seg[44, 44] == 0  # the block's centre is beyond reach


def test_a_segment_takes_the_label_most_views_inside_it_gave() -> None:
    seg, n = segment_rooms(_two_rooms(9), np.zeros((81, 40), dtype=bool), RES)
    spots = [(5, 5, "kitchen"), (6, 6, "kitchen"), (7, 7, "office"), (60, 20, "office"), (60, 21, "hallway")]
    labels = segment_labels(seg, n, spots, majority=0.5)
    assert labels[seg[5, 5]] == "kitchen"
    assert labels[seg[60, 20]] == "hallway"  # a tie goes to the label first in sorted order
    assert segment_labels(seg, n, [(5, 5, "kitchen")], SegmentParams().majority)[seg[60, 20]] is None  # nobody
    strict = segment_labels(seg, n, spots, majority=0.7)
    assert strict[seg[5, 5]] is None and strict[seg[60, 20]] is None  # 2 of 3 and 1 of 2 are not 70 %


def test_the_room_grid_travels_intact_and_bad_runs_are_refused() -> None:
    grid = np.array([[-1, 0, 0], [1, 1, -1]], dtype=np.int16)
    rg = RoomGrid.encode((2.0, -1.0), 0.5, grid, ("hallway", "kitchen"))
    assert np.array_equal(rg.decode(), grid)
    assert RoomGrid.model_validate_json(rg.model_dump_json()) == rg
    cells = rg.decode()  # cell (i, j) starts at x = 2.0 + 0.5 i, y = -1.0 + 0.5 j
    assert room_at(rg, cells, 2.2, -0.4) == "hallway"  # cell (0, 1)
    assert room_at(rg, cells, 2.6, -0.9) == "kitchen"  # cell (1, 0)
    assert room_at(rg, cells, 2.2, -0.9) is None and room_at(rg, cells, 2.6, 0.2) is None  # no room there
    assert room_at(rg, cells, 1.9, -0.9) is None and room_at(rg, cells, 3.1, -0.9) is None  # outside
    with pytest.raises(ValidationError, match="covering shape"):
        RoomGrid(origin=(0.0, 0.0), resolution=0.1, shape=(2, 3), labels=("a",), runs=(1, 5))
    with pytest.raises(ValidationError, match=r"outside 0\.\.1"):
        RoomGrid(origin=(0.0, 0.0), resolution=0.1, shape=(2, 3), labels=("a",), runs=(2, 6))


def _door_between_rooms(scene):
    """A door between two rooms, with the unit vector from the first room into the second."""
    rooms = {r.id: r for r in scene.rooms}
    for door in scene.doors:
        a, b = (rooms[i] for i in door.rooms)
        cx, cy = door.center
        ax, ay = (a.rect[0] + a.rect[2]) / 2, (a.rect[1] + a.rect[3]) / 2
        vertical = math.isclose(cx, a.rect[0], abs_tol=0.06) or math.isclose(cx, a.rect[2], abs_tol=0.06)
        direction = (math.copysign(1.0, cx - ax), 0.0) if vertical else (0.0, math.copysign(1.0, cy - ay))
        return a, b, (cx, cy), direction
    raise AssertionError("the scene has no door")


def test_the_room_behind_a_door_is_the_one_whose_views_stood_in_it() -> None:
    """Looked at through a door, a room's cells are voted for the room the camera stands in; once the agent
    has stood inside it, the whole segment (the cells next to the door too) is that room."""
    household = pytest.importorskip("coneqsa.sim.household")
    scenegen = pytest.importorskip("coneqsa.sim.scenegen")
    navgrid = pytest.importorskip("coneqsa.sim.navgrid")
    scene = scenegen.generate_scene(3)
    env = household.HouseholdEnv()
    grid = navgrid.NavGrid.from_scene(scene, resolution=env.resolution, robot_radius=env.robot_radius)
    _, b, (cx, cy), (ux, uy) = _door_between_rooms(scene)
    yaw = math.atan2(uy, ux)
    m = AgentMap()
    outside = Pose(*grid.nearest_free(cx - 0.9 * ux, cy - 0.9 * uy), yaw)
    for turn in (0.0, 0.25, -0.25):
        m.integrate(env.reset(scene, Pose(outside.x, outside.y, yaw + turn)), "room a")
    behind = (cx + 0.5 * ux, cy + 0.5 * uy)  # just through the door, much nearer the first camera
    assert m.free[m.world_to_cell(*behind)]
    assert m.room_at(*behind) == "room a"
    inside = grid.nearest_free((b.rect[0] + b.rect[2]) / 2 + ux, (b.rect[1] + b.rect[3]) / 2 + uy)
    m.integrate(env.reset(scene, Pose(inside[0], inside[1], yaw + math.pi)), "room b")
    assert m.room_at(*behind) == "room b"
    assert m.room_at(outside.x, outside.y) == "room a"
    assert m.room_cells("room b")[m.world_to_cell(*behind)]


def test_group_memory_places_an_object_in_the_room_whose_segment_holds_it() -> None:
    gm = GroupMemoryModule()
    box = Box(10, 10, 40, 40)
    seen_from_hall = SemanticRecord(step=1, pose=Pose(0.0, 0.0, 0.0), room="hallway", caption="", detections=(
        Detection(label="chair", confidence=0.9, position=(3.2, 0.5, 0.4), box=box, distance_m=3.2),
        Detection(label="lamp", confidence=0.9, position=(0.5, 0.5, 1.0), box=box, distance_m=0.7)))
    gm.memory.add(seen_from_hall)
    q = QuestionView(qid="q", text="Is there a chair in the dining room?", choices=("Yes", "No"), kind="existence")

    def rooms() -> dict[str, str | None]:
        (reply,) = gm.on_evidence_requested(EvidenceRequested(t=0.0, requester="x", purpose="p", questions=(q,)))
        return {t.label: t.room for t in reply.snapshots[0].tracks}

    assert rooms() == {"chair": "hallway", "lamp": "hallway"}
    cells = np.full((50, 20), -1, dtype=np.int16)
    cells[25:, :] = 0  # x 2.5-5.0 m is the dining room
    grid = RoomGrid.encode((0.0, 0.0), 0.1, cells, ("dining room",))
    gm.on_map_published(MapPublished(t=0.0, summary=MapSummary(step=1), rooms=grid))
    assert rooms() == {"chair": "dining room", "lamp": "hallway"}
    gm.on_map_published(MapPublished(t=0.0, summary=MapSummary(step=2)))
    assert rooms() == {"chair": "hallway", "lamp": "hallway"}
