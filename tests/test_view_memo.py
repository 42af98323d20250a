"""The per-view memos shared across episodes: a hit gives what a fresh computation gives, the memos stay
bounded, and what they keep is read-only.

The views come from the built-in simulator walking a generated house; the reference for the map is
the kernel that used to write the grids in place (kept here, in plain Python, as the specification).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from coneqsa.errors import ValidationError
from coneqsa.memo import BoundedMemo
from coneqsa.memory.agent_map import AgentMap
from coneqsa.perception.simulated import AnnotatorConfig, PerceptionMemo, SimulatedAnnotator
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.scenegen import generate_scene
from coneqsa.types import Observation, Pose


def _walk(scene_seed: int = 3, steps: int = 10) -> list[Observation]:
    """Views of a walk through a generated house, turning as it goes (some revisit a pose)."""
    scene = generate_scene(scene_seed)
    env = HouseholdEnv()
    grid = NavGrid.from_scene(scene, resolution=env.resolution, robot_radius=env.robot_radius)
    room = scene.rooms[0]
    start = grid.nearest_free((room.rect[0] + room.rect[2]) / 2, (room.rect[1] + room.rect[3]) / 2)
    views = [env.reset(scene, Pose(*start, 0.0))]
    for k in range(steps):
        p = views[-1].pose
        views.append(env.step(Pose(p.x + 1.5 * math.cos(k), p.y + 1.5 * math.sin(k), 1.1 * k)))
    return views


@pytest.fixture(scope="module")
def walk() -> list[Observation]:
    return _walk()


# ------------------------------------------------------------------------------------ BoundedMemo
def test_bounded_memo_drops_the_least_recently_used() -> None:
    memo: BoundedMemo[str] = BoundedMemo(2)
    memo.put("a", "A")
    memo.put("b", "B")
    assert memo.get("a") == "A"  # refreshes a: b is now the oldest
    memo.put("c", "C")
    assert len(memo) == 2 and "b" not in memo and memo.get("a") == "A" and memo.get("c") == "C"
    assert memo.get("b") is None
    assert (memo.hits, memo.misses) == (3, 1)


def test_bounded_memo_rejects_a_size_below_one() -> None:
    with pytest.raises(ValidationError, match="size"):
        BoundedMemo(0)


# ------------------------------------------------------------------------------------- the map
def _reference_integrate(m: AgentMap, obs: Observation) -> list[int]:
    """The old in-place integration, in plain Python: marks ``m``'s grids and box, returns the cells
    freed in the order they were first freed."""
    depth = np.asarray(obs.depth, dtype=np.float32)
    intr, pose = obs.intrinsics, obs.pose
    if m.origin is None:
        m.origin = (pose.x - m.size_m / 2, pose.y - m.size_m / 2)
    x0, y0 = m.origin
    res, (nx, ny) = m.resolution, m.shape
    max_range = m.max_range_m if m.max_range_m is not None else intr.max_depth_m
    free, occ, bbox = m._seen_free, m._seen_occ, m._bbox
    freed: list[int] = []
    seen: set[int] = set()

    def grow(ix: int, iy: int) -> None:
        bbox[0], bbox[1] = min(bbox[0], ix), max(bbox[1], ix)
        bbox[2], bbox[3] = min(bbox[2], iy), max(bbox[3], iy)

    def mark_free(ix: int, iy: int) -> None:
        free[ix, iy] = True
        grow(ix, iy)
        if ix * ny + iy not in seen:
            seen.add(ix * ny + iy)
            freed.append(ix * ny + iy)

    n_rows, n_cols = depth.shape
    reach = math.ceil(m.agent_radius_m / res)
    aix, aiy = math.floor((pose.x - x0) / res), math.floor((pose.y - y0) / res)
    for dx in range(-reach, reach + 1):
        for dy in range(-reach, reach + 1):
            ix, iy = aix + dx, aiy + dy
            if 0 <= ix < nx and 0 <= iy < ny and (dx * dx + dy * dy) * res * res <= m.agent_radius_m ** 2:
                mark_free(ix, iy)
    step, f = 0.5 * res, intr.focal_px
    cos_y, sin_y = math.cos(pose.yaw), math.sin(pose.yaw)
    for col in range(n_cols):
        u = (col + 0.5 - n_cols / 2.0) / f
        stretch = math.sqrt(1.0 + u * u)
        dir_x, dir_y = (cos_y + u * sin_y) / stretch, (sin_y - u * cos_y) / stretch
        closest, farthest_floor = math.inf, 0.0
        for row in range(n_rows):
            d = float(depth[row, col])
            horiz = d * stretch
            z = intr.height_m + (n_rows / 2.0 - (row + 0.5)) / f * d
            if not d > 0.0 or horiz >= max_range or z >= m.top_z:
                continue
            ix = math.floor((pose.x + dir_x * horiz - x0) / res)
            iy = math.floor((pose.y + dir_y * horiz - y0) / res)
            inside = 0 <= ix < nx and 0 <= iy < ny
            if z < m.floor_z:
                farthest_floor = max(farthest_floor, horiz)
                if inside:
                    mark_free(ix, iy)
            else:
                closest = min(closest, horiz)
                if inside:
                    occ[ix, iy] = True
                    grow(ix, iy)
        reach_m = closest - step if closest < math.inf else farthest_floor
        d = float(depth[n_rows - 1, col])
        if d > 0.0 and d * stretch < max_range and intr.height_m + (n_rows / 2.0 - (n_rows - 0.5)) / f * d >= m.floor_z:
            reach_m = 0.0
        for k in range(int(reach_m / step) + 1):
            ix = math.floor((pose.x + dir_x * k * step - x0) / res)
            iy = math.floor((pose.y + dir_y * k * step - y0) / res)
            if 0 <= ix < nx and 0 <= iy < ny:
                mark_free(ix, iy)
    return freed


def _state(m: AgentMap) -> tuple:
    return (m._seen_free.tobytes(), m._seen_occ.tobytes(), tuple(int(v) for v in m._bbox), m.origin)


def test_the_view_kernel_and_its_apply_step_do_what_the_in_place_kernel_did(walk) -> None:
    ref, new = AgentMap(), AgentMap()
    for obs in walk[:4]:
        freed = _reference_integrate(ref, obs)
        new.integrate(obs)
        assert new._last_freed.tolist() == freed
        assert _state(new) == _state(ref)


def test_a_memo_hit_gives_what_a_fresh_map_computes(walk) -> None:
    memo: BoundedMemo = BoundedMemo(64)
    first, second, plain = AgentMap(), AgentMap(), AgentMap()
    first.view_memo = second.view_memo = memo
    for k, obs in enumerate(walk):
        first.integrate(obs, "kitchen", view_key=f"view{k}")
    misses = memo.misses
    for k, obs in enumerate(walk):
        second.integrate(obs, "kitchen", view_key=f"view{k}")
        plain.integrate(obs, "kitchen")
        assert _state(second) == _state(plain)
        assert second._last_freed.tolist() == plain._last_freed.tolist()
    assert memo.misses == misses and memo.hits == len(walk)  # the second map computed nothing
    assert second.frontiers() == plain.frontiers()
    assert second.room_cells("kitchen").tobytes() == plain.room_cells("kitchen").tobytes()


def test_the_map_memo_is_keyed_by_origin_and_is_bounded_and_read_only(walk) -> None:
    memo: BoundedMemo = BoundedMemo(3)
    a, b = AgentMap(), AgentMap(origin=(-30.0, -30.0))  # the same views on another grid
    a.view_memo = b.view_memo = memo
    plain_b = AgentMap(origin=(-30.0, -30.0))
    for k, obs in enumerate(walk):
        a.integrate(obs, view_key=f"view{k}")
        b.integrate(obs, view_key=f"view{k}")
        plain_b.integrate(obs)
    assert _state(b) == _state(plain_b)
    assert len(memo) == 3
    for cells in memo._items.values():
        assert not any(a.flags.writeable for a in (cells.free, cells.occupied, *cells.votes))


def test_without_a_view_key_the_memo_is_not_used(walk) -> None:
    memo: BoundedMemo = BoundedMemo(8)
    m = AgentMap()
    m.view_memo = memo
    m.integrate(walk[0])
    assert len(memo) == 0 and memo.hits == memo.misses == 0


def _frontier_state(m: AgentMap) -> tuple:
    return m.frontiers(), m.frontier_cells().tobytes()


def test_a_frontier_memo_hit_gives_what_a_fresh_map_computes_in_any_view_order(walk) -> None:
    views: BoundedMemo = BoundedMemo(64)
    fronts: BoundedMemo = BoundedMemo(64)
    first, second, plain = AgentMap(), AgentMap(), AgentMap()
    for m in (first, second):
        m.view_memo, m.frontier_memo = views, fronts
    keyed = [(f"view{k}", obs) for k, obs in enumerate(walk[:6])]
    for key, obs in keyed:
        first.integrate(obs, view_key=key)
    want = _frontier_state(first)
    assert fronts.misses == 1
    # The same views in another order, one of them twice: the same grids, so the memo answers.
    order = [keyed[0], *reversed(keyed[1:]), keyed[3]]
    for key, obs in order:
        second.integrate(obs, view_key=key)
    for _, obs in order:
        plain.integrate(obs)
    assert _state(second) == _state(plain)
    assert _frontier_state(second) == want == _frontier_state(plain)
    assert fronts.hits == 1 and fronts.misses == 1
    assert not next(iter(fronts._items.values())).cells.flags.writeable


def test_a_frontier_memo_misses_on_other_views_or_other_settings(walk) -> None:
    views: BoundedMemo = BoundedMemo(64)
    fronts: BoundedMemo = BoundedMemo(64)
    base, fewer, coarse = AgentMap(), AgentMap(), AgentMap(min_frontier_cells=40)
    for m in (base, fewer, coarse):
        m.view_memo, m.frontier_memo = views, fronts
    for k, obs in enumerate(walk[:5]):
        base.integrate(obs, view_key=f"view{k}")
        coarse.integrate(obs, view_key=f"view{k}")
        if k < 4:
            fewer.integrate(obs, view_key=f"view{k}")
    results = [_frontier_state(m) for m in (base, fewer, coarse)]
    assert fronts.hits == 0 and fronts.misses == 3
    plain_fewer, plain_coarse = AgentMap(), AgentMap(min_frontier_cells=40)
    for k, obs in enumerate(walk[:5]):
        plain_coarse.integrate(obs)
        if k < 4:
            plain_fewer.integrate(obs)
    assert results[1] == _frontier_state(plain_fewer) and results[2] == _frontier_state(plain_coarse)
    assert results[0] != results[1] and results[0][0] != results[2][0]


def test_one_view_without_a_key_turns_the_frontier_memo_off_until_the_reset(walk) -> None:
    views: BoundedMemo = BoundedMemo(64)
    fronts: BoundedMemo = BoundedMemo(64)
    m = AgentMap()
    m.view_memo, m.frontier_memo = views, fronts
    m.integrate(walk[0], view_key="view0")
    m.integrate(walk[1])  # no key: the grids are no longer named by their views
    m.integrate(walk[2], view_key="view2")
    m.frontiers()
    assert len(fronts) == 0 and fronts.hits == fronts.misses == 0
    m.reset()
    m.integrate(walk[0], view_key="view0")
    m.frontiers()
    assert len(fronts) == 1


# ------------------------------------------------------------------------------------- the annotator
def _records(annotator: SimulatedAnnotator, views: list[Observation]) -> list:
    return [annotator.annotate(obs) for obs in views]


@pytest.mark.parametrize("profile", ["realistic", "clean", "perfect"])
def test_annotators_sharing_a_memo_give_the_records_of_fresh_ones(walk, profile) -> None:
    scene = generate_scene(3)
    cfg = AnnotatorConfig.profile(profile)
    memo = PerceptionMemo()
    first = _records(SimulatedAnnotator(scene, cfg, seed=11, memo=memo), walk)
    views = memo.scene(scene).views
    hits = views.hits
    second = _records(SimulatedAnnotator(scene, cfg, seed=11, memo=memo), walk)
    other_seed = _records(SimulatedAnnotator(scene, cfg, seed=12, memo=memo), walk)
    assert views.hits - hits == 2 * len(walk)
    assert first == second == _records(SimulatedAnnotator(scene, cfg, seed=11), walk)
    assert other_seed == _records(SimulatedAnnotator(scene, cfg, seed=12), walk)
    if cfg.persistent:  # the episode's persistent errors were drawn once per seed, and are the same
        shared = SimulatedAnnotator(scene, cfg, seed=11, memo=memo)
        assert memo.scene(scene).episodes.hits >= 2 and len(memo.scene(scene).episodes) == 2
        assert shared.traits == SimulatedAnnotator(scene, cfg, seed=11).traits
        assert shared.phantoms == SimulatedAnnotator(scene, cfg, seed=11).phantoms


def test_the_annotator_memo_needs_the_very_read_only_arrays(walk) -> None:
    scene = generate_scene(3)
    memo = PerceptionMemo()
    obs = walk[1]
    SimulatedAnnotator(scene, AnnotatorConfig.clean(), seed=1, memo=memo).annotate(obs)
    views = memo.scene(scene).views
    assert len(views) == 1
    (_, _, kept), = views._items.values()
    assert all(not a.flags.writeable for a in (kept.visible, kept.pixels, kept.distance, kept.position, kept.box))
    # equal content in other arrays (a copy, writeable) is computed afresh and not kept
    copy = Observation(step=obs.step, pose=obs.pose, depth=np.array(obs.depth), instance=np.array(obs.instance),
                       intrinsics=obs.intrinsics)
    hits = views.hits
    got = SimulatedAnnotator(scene, AnnotatorConfig.clean(), seed=1, memo=memo).annotate(copy)
    assert views.hits == hits and len(views) == 1
    assert got == SimulatedAnnotator(scene, AnnotatorConfig.clean(), seed=1).annotate(obs)


def test_the_annotator_memo_is_bounded_and_a_changed_scene_starts_afresh(walk) -> None:
    scene = generate_scene(3)
    memo = PerceptionMemo(scenes=1, views=2)
    _records(SimulatedAnnotator(scene, AnnotatorConfig.clean(), seed=1, memo=memo), walk)
    assert len(memo.scene(scene).views) == 2
    changed = scene.model_copy(update={"objects": scene.objects[:-1]})
    work = memo.scene(changed)  # same id, other content: nothing of the old scene is used
    assert len(work.views) == 0 and len(work.tables.category) == len(scene.objects) - 1


# ------------------------------------------------------------------------------------- the toolkit
def test_a_toolkit_shares_its_memos_across_the_methods_of_a_scenario_without_changing_results() -> None:
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.methods import method
    from coneqsa.runtime.embedded import Toolkit, run_scenario

    scenario = generate_dataset("test", 1, 0).scenarios[0]
    kit = Toolkit()
    names = ("coneqsa", "explore-eqa")
    shared = [run_scenario(scenario, method(n), toolkit=kit).events for n in names]
    assert kit.map_views.hits > 0
    assert sum(w.views.hits for w in kit.perception._scenes._items.values()) > 0
    assert shared == [run_scenario(scenario, method(n), toolkit=Toolkit()).events for n in names]
