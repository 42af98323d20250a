"""The AgentMap answers grid-wide questions inside the explored box: the same answers as over the grid.

The frontiers are checked against the plain two-pass rule written here with ``scipy.ndimage.label``
(pockets 4-connected, edge clusters 8-connected), on maps built from a generated house.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scipy import ndimage

from coneqsa.memory.agent_map import AgentMap
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.scenegen import generate_scene
from coneqsa.types import Pose

pytestmark = pytest.mark.slow  # the agent's map checked cell by cell over whole episodes


def _maps():
    """AgentMaps after each of a few steps through a generated house, with room labels voted."""
    scene = generate_scene(3)
    env = HouseholdEnv()
    x0, y0, x1, y1 = scene.rooms[0].rect
    obs = env.reset(scene, Pose((x0 + x1) / 2, (y0 + y1) / 2, 0.0), seed=0)
    amap = AgentMap()
    out = []
    for k in range(8):
        amap.integrate(obs, room_label="kitchen" if k < 4 else "hallway")
        out.append(amap)
        p = obs.pose
        obs = env.step(Pose(p.x + 1.5 * math.cos(p.yaw + k), p.y + 1.5 * math.sin(p.yaw + k), p.yaw + 1.0))
        amap = copy.deepcopy(amap)
    return out


def _reference_frontier_cells(amap: AgentMap) -> np.ndarray:
    explored = amap.explored
    free = amap.free
    unknown = ~explored
    holes, _ = ndimage.label(unknown, structure=ndimage.generate_binary_structure(2, 1))
    # On the whole grid the border is the grid's edge; the map's window adds a margin of unknown cells
    # around the explored box, so a pocket touching the window's edge also touches the outer unknown.
    small = np.bincount(holes.ravel()) <= amap.max_hole_cells
    small[0] = False
    outer = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
    small[outer] = False
    unknown &= ~small[holes]
    unk = np.pad(unknown, 1, constant_values=False)
    edge = free & (unk[:-2, 1:-1] | unk[2:, 1:-1] | unk[1:-1, :-2] | unk[1:-1, 2:])
    labels, _ = ndimage.label(edge, structure=np.ones((3, 3), dtype=bool))
    keep = np.bincount(labels.ravel()) >= amap.min_frontier_cells
    keep[0] = False
    return keep[labels]


@pytest.fixture(scope="module")
def maps():
    return _maps()


def test_explored_area_and_windows_match_the_whole_grid(maps):
    for amap in maps:
        assert amap.explored_area_m2 == pytest.approx(np.count_nonzero(amap.explored) * amap.resolution**2, abs=0)
        xs, ys = np.nonzero(amap.explored)
        x0, x1, y0, y1 = xs.min() - 3, xs.max() + 4, ys.min() - 3, ys.max() + 4
        assert np.array_equal(amap.free_in(x0, x1, y0, y1), amap.free[x0:x1, y0:y1])
        assert np.array_equal(amap.explored_in(x0, x1, y0, y1), amap.explored[x0:x1, y0:y1])


def test_room_mask_is_the_union_of_room_cells(maps):
    for amap in maps:
        labels = tuple(sorted(amap.rooms_seen()))
        union = np.zeros(amap.shape, dtype=bool)
        for lab in labels:
            union |= amap.room_cells(lab)
        got = amap.room_mask(labels)
        assert (got is None) == (not union.any())
        if got is not None:
            assert np.array_equal(got, union & amap.free)
            assert not got.flags.writeable  # shared between callers
        assert amap.room_mask(()) is None


def test_frontier_cells_match_the_two_pass_rule(maps):
    n_cells = 0
    for amap in maps:
        want = _reference_frontier_cells(amap)
        assert np.array_equal(amap.frontier_cells(), want)
        n_cells += int(want.sum())
        for f in amap.frontiers():
            assert want[f.cell]
    assert n_cells > 0  # the walk leaves frontiers to compare
