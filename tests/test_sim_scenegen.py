"""The procedural house generator: determinism, exact JSON round trips, layout, doors, object placement."""

from __future__ import annotations

import json
import math
import re
from collections import deque

import pytest

from coneqsa.catalog import CATEGORIES
from coneqsa.errors import ValidationError
from coneqsa.sim.placement import is_portable
from coneqsa.sim.scenegen import SceneGenConfig, generate_scene
from coneqsa.sim.spec import ObjectSpec, RoomSpec, SceneSpec, dump_scene, load_scene, scene_problems

SEEDS = range(40)
TOL = 1e-6


@pytest.fixture(scope="module")
def scenes() -> list[SceneSpec]:
    return [generate_scene(s) for s in SEEDS]


def _overlap(a, b) -> bool:
    return min(a[2], b[2]) - max(a[0], b[0]) > TOL and min(a[3], b[3]) - max(a[1], b[1]) > TOL


def _rect_gap(a, b) -> float:
    """Distance between two rectangles (0 when they touch or overlap)."""
    return math.hypot(max(a[0] - b[2], b[0] - a[2], 0.0), max(a[1] - b[3], b[1] - a[3], 0.0))


def _point_rect(x: float, y: float, r) -> float:
    return math.hypot(max(r[0] - x, 0.0, x - r[2]), max(r[1] - y, 0.0, y - r[3]))


def _floor(spec: SceneSpec) -> list[ObjectSpec]:
    """What stands on the floor; the floor itself (a slab under everything) is not among it."""
    return [o for o in spec.objects if o.elevation == 0.0 and o.on is None
            and CATEGORIES[o.category].placement != "cover"]


def _shared_segment(a: RoomSpec, b: RoomSpec):
    """(axis, coordinate, lo, hi) of the wall two rooms share, or None."""
    ax0, ay0, ax1, ay1 = a.rect
    bx0, by0, bx1, by1 = b.rect
    for x in (ax0, ax1):
        if any(abs(x - e) < TOL for e in (bx0, bx1)) and min(ay1, by1) - max(ay0, by0) > TOL:
            return "x", x, max(ay0, by0), min(ay1, by1)
    for y in (ay0, ay1):
        if any(abs(y - e) < TOL for e in (by0, by1)) and min(ax1, bx1) - max(ax0, bx0) > TOL:
            return "y", y, max(ax0, bx0), min(ax1, bx1)
    return None


# ------------------------------------------------------------------------------------ determinism, JSON
def test_same_seed_gives_byte_identical_json():
    assert dump_scene(generate_scene(7)) == dump_scene(generate_scene(7))


def test_different_seeds_give_different_houses(scenes):
    dumps = {dump_scene(s.model_copy(update={"id": "x", "seed": None})) for s in scenes}
    assert len(dumps) == len(scenes)


def test_scene_id_and_seed_are_recorded():
    spec = generate_scene(3, scene_id="my-house")
    assert spec.id == "my-house" and spec.seed == 3
    assert generate_scene(3).id != "my-house"


def test_json_round_trips_exactly_and_passes_validation(scenes):
    for spec in scenes:
        text = dump_scene(spec)
        again = load_scene(text)
        assert again == spec
        assert dump_scene(again) == text
        assert scene_problems(spec) == []


def test_every_number_has_at_most_two_decimals(scenes):
    def numbers(v):
        if isinstance(v, float | int) and not isinstance(v, bool):
            yield v
        elif isinstance(v, dict):
            for x in v.values():
                yield from numbers(x)
        elif isinstance(v, list):
            for x in v:
                yield from numbers(x)

    for spec in scenes[:10]:
        for v in numbers(json.loads(dump_scene(spec))):
            assert abs(v * 100 - round(v * 100)) < 1e-6, v


def test_config_is_checked():
    with pytest.raises(ValidationError, match="p_office"):
        SceneGenConfig(p_office=1.5)
    with pytest.raises(ValidationError, match="row_depth"):
        SceneGenConfig(row_depth=(4.0, 3.0))


# ----------------------------------------------------------------------------------------------- rooms
def test_houses_have_the_required_rooms_with_unique_names(scenes):
    for spec in scenes:
        types = [r.type for r in spec.rooms]
        for needed in ("kitchen", "living room", "hallway", "bedroom", "bathroom"):
            assert needed in types, (spec.id, needed)
        assert 6 <= len(spec.rooms) <= 11
        assert len({r.name for r in spec.rooms}) == len(spec.rooms)
        assert len({r.id for r in spec.rooms}) == len(spec.rooms)
        if types.count("bedroom") > 1:
            assert "master bedroom" in {r.name for r in spec.rooms}
    all_types = {r.type for s in scenes for r in s.rooms}
    assert {"dining room", "office", "laundry room"} <= all_types


def test_rooms_tile_a_rectangular_floor_of_sensible_size(scenes):
    for spec in scenes:
        x0, y0, x1, y1 = spec.bounds
        area = sum(r.area for r in spec.rooms)
        assert area == pytest.approx((x1 - x0) * (y1 - y0))  # no overlaps (scene_problems) and no holes
        assert 70.0 <= area <= 160.0, (spec.id, area)
        for r in spec.rooms:
            assert min(r.rect[2] - r.rect[0], r.rect[3] - r.rect[1]) >= 2.5 - TOL, (spec.id, r.id)


def test_doors_join_every_room_through_shared_walls(scenes):
    for spec in scenes:
        rooms = {r.id: r for r in spec.rooms}
        graph: dict[str, set[str]] = {r: set() for r in rooms}
        for d in spec.doors:
            a, b = (rooms[i] for i in d.rooms)
            seg = _shared_segment(a, b)
            assert seg is not None, (spec.id, d.id)
            axis, c, lo, hi = seg
            across, along = (d.center[0], d.center[1]) if axis == "x" else (d.center[1], d.center[0])
            assert across == pytest.approx(c, abs=TOL)
            assert lo + 0.6 - TOL <= along <= hi - 0.6 + TOL, (spec.id, d.id)
            assert d.width == pytest.approx(0.9)
            graph[a.id].add(b.id)
            graph[b.id].add(a.id)
        seen, todo = {"hallway"}, deque(["hallway"])
        while todo:
            for nxt in graph[todo.popleft()] - seen:
                seen.add(nxt)
                todo.append(nxt)
        assert seen == set(rooms), spec.id


def test_the_whole_house_is_one_navigable_region(scenes):
    navgrid = pytest.importorskip("coneqsa.sim.navgrid")
    for spec in scenes[:15]:
        grid = navgrid.NavGrid.from_scene(spec, resolution=0.1, robot_radius=0.2)
        assert grid.num_components == 1, spec.id
        for r in spec.rooms:  # every room has free floor in that region
            x0, y0, x1, y1 = r.rect
            cells = [(x0 + 0.05 + 0.1 * i, y0 + 0.05 + 0.1 * j)
                     for i in range(round((x1 - x0) * 10)) for j in range(round((y1 - y0) * 10))]
            assert any(grid.is_free(x, y) for x, y in cells), (spec.id, r.id)


# --------------------------------------------------------------------------------------------- objects
def test_enough_categories_over_forty_seeds(scenes):
    assert len({o.category for s in scenes for o in s.objects}) >= 40


def test_object_ids_states_and_colours(scenes):
    for spec in scenes:
        ids = [o.id for o in spec.objects]
        assert len(set(ids)) == len(ids)
        for o in spec.objects:
            cat = CATEGORIES[o.category]
            assert re.fullmatch(re.escape(o.category.replace(" ", "_")) + r"_\d+", o.id)
            assert (o.state in cat.states) if cat.states else o.state is None
            assert (o.color in cat.colors) if cat.colors else o.color is None
            if is_portable(cat):
                continue  # a portable thing may have been left in any room (see test_placement)
            if cat.extra.get("room_name"):
                assert spec.room(o.room).name == cat.extra["room_name"]
            elif cat.rooms:
                assert spec.room(o.room).type in cat.rooms, (o.id, o.room)


def test_room_priors_show_up(scenes):
    states = {(o.category, o.state) for s in scenes for o in s.objects}
    assert {("stove", "on"), ("stove", "off"), ("refrigerator", "open"), ("refrigerator", "closed")} <= states
    for spec in scenes:
        for room in spec.rooms:
            cats = {o.category for o in spec.objects if o.room == room.id}
            if room.type == "bedroom":
                assert "bed" in cats, (spec.id, room.id)
            if room.type == "living room":
                assert "sofa" in cats, (spec.id, room.id)
    children = {o.category for s in scenes for o in s.objects if s.room(o.room).name == "child's bedroom"}
    assert {"crib", "teddy bear"} <= children


def test_objects_stay_inside_their_rooms_and_floor_objects_never_overlap(scenes):
    for spec in scenes:
        for o in spec.objects:
            x0, y0, x1, y1 = spec.room(o.room).rect
            fx0, fy0, fx1, fy1 = o.footprint
            assert x0 - TOL <= fx0 and fx1 <= x1 + TOL and y0 - TOL <= fy0 and fy1 <= y1 + TOL, o.id
            assert o.top <= spec.wall_height + TOL
        floor = _floor(spec)
        for i, a in enumerate(floor):
            for b in floor[i + 1:]:
                assert not _overlap(a.footprint, b.footprint), (spec.id, a.id, b.id)


def test_the_floor_in_front_of_every_door_is_clear(scenes):
    for spec in scenes:
        for d in spec.doors:
            for o in _floor(spec):
                assert _point_rect(*d.center, o.footprint) >= 0.8 - TOL, (spec.id, d.id, o.id)


def test_surface_objects_stand_on_an_allowed_support(scenes):
    count = 0
    for spec in scenes:
        objects = {o.id: o for o in spec.objects}
        for o in spec.objects:
            cat = CATEGORIES[o.category]
            if cat.placement != "surface":
                assert o.on is None
                continue
            count += 1
            support = objects[o.on]
            assert support.category in cat.on and support.room == o.room
            assert o.elevation == pytest.approx(support.top)
            sx0, sy0, sx1, sy1 = support.footprint
            fx0, fy0, fx1, fy1 = o.footprint
            assert sx0 - TOL <= fx0 and fx1 <= sx1 + TOL and sy0 - TOL <= fy0 and fy1 <= sy1 + TOL, o.id
    assert count > 0
    pairs = set()
    for spec in scenes:
        category_of = {o.id: o.category for o in spec.objects}
        pairs |= {(o.category, category_of[o.on]) for o in spec.objects if o.on}
    assert {("laptop", "desk"), ("tv", "tv stand"), ("vase", "coffee table")} <= pairs


def test_chairs_are_grouped_round_their_dining_table(scenes):
    seated = []
    for spec in scenes:
        objects = {o.id: o for o in spec.objects}
        for table in (o for o in spec.objects if o.category == "dining table"):
            chairs = [o for o in spec.objects if o.group == table.id]
            seated.append(len(chairs))
            tx0, ty0, tx1, ty1 = table.footprint
            for c in chairs:
                assert c.category == "chair" and c.room == table.room
                assert _rect_gap(c.footprint, table.footprint) <= 0.2 + TOL, c.id
                x, y = c.position
                beside_x = tx0 - TOL <= x <= tx1 + TOL
                beside_y = ty0 - TOL <= y <= ty1 + TOL
                assert beside_x != beside_y, c.id  # faces one edge of the table, not a corner
        for o in spec.objects:
            if o.group and o.category == "chair":
                assert objects[o.group].category == "dining table"
    assert seated and max(seated) >= 4
    assert sum(n >= 2 for n in seated) > len(seated) / 2


def test_wall_objects_hang_on_a_wall_outside_door_openings(scenes):
    for spec in scenes:
        for o in spec.objects:
            cat = CATEGORIES[o.category]
            if cat.placement == "ceiling":
                assert o.top <= spec.wall_height + TOL and o.elevation > 2.0
            if cat.placement != "wall":
                continue
            assert o.elevation == pytest.approx(min(cat.elevation, spec.wall_height - o.height), abs=0.011)
            x0, y0, x1, y1 = spec.room(o.room).rect
            fx0, fy0, fx1, fy1 = o.footprint
            vertical = fx1 - fx0 < fy1 - fy0  # thin in x: it hangs on a wall x = const
            walls = ((fx0 - x0, x0), (x1 - fx1, x1)) if vertical else ((fy0 - y0, y0), (y1 - fy1, y1))
            gap, line = min(walls)
            assert gap <= spec.wall_thickness / 2 + 0.011, o.id
            along = (fy0, fy1) if vertical else (fx0, fx1)
            for d in spec.doors:
                across, centre = (d.center[0], d.center[1]) if vertical else (d.center[1], d.center[0])
                if o.room in d.rooms and abs(across - line) < TOL:
                    assert along[1] <= centre - d.width / 2 + TOL or along[0] >= centre + d.width / 2 - TOL


def test_windows_are_on_outside_walls(scenes):
    for spec in scenes:
        bx0, by0, bx1, by1 = spec.bounds
        for o in spec.objects:
            if o.category == "window":
                fx0, fy0, fx1, fy1 = o.footprint
                assert min(fx0 - bx0, bx1 - fx1, fy0 - by0, by1 - fy1) <= spec.wall_thickness / 2 + 0.011


def test_a_hand_written_scene_needs_no_generator():
    text = json.dumps({
        "format": "coneqsa-scene", "version": 1, "id": "tiny",
        "rooms": [{"id": "k", "type": "kitchen", "name": "kitchen", "rect": [0, 0, 3, 3]}],
        "objects": [{"id": "stove_1", "category": "stove", "room": "k", "position": [1.5, 0.4],
                     "size": [0.75, 0.65], "height": 0.9, "state": "on"}],
    })
    assert load_scene(text).objects[0].state == "on"


# --------------------------------------------------------------------------------------------- picture
def test_floor_plan_draws_on_a_given_axes_and_saves_a_png(tmp_path, scenes):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from coneqsa.sim.topdown import draw_scene, save_scene_image

    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    spec = scenes[0]
    assert draw_scene(spec, ax, show_labels=False) is ax
    assert len(ax.patches) >= len(spec.rooms) + len(spec.objects)
    path = save_scene_image(spec, tmp_path / "plan.png", dpi=40)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    tiny = SceneSpec(id="t", rooms=(RoomSpec(id="a", type="office", name="office", rect=(0, 0, 3, 3)),))
    assert draw_scene(tiny).figure is not fig
