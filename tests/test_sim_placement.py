"""What generated rooms hold: per-house priors around the catalog's, and portable things left elsewhere."""

from __future__ import annotations

import numpy as np
import pytest

from coneqsa.catalog import CATEGORIES
from coneqsa.errors import ValidationError
from coneqsa.sim.placement import displace, house_priors, is_portable, room_inventory
from coneqsa.sim.scenegen import SceneGenConfig, generate_scene
from coneqsa.sim.spec import RoomSpec

ROOMS = [RoomSpec(id=t.replace(" ", "_"), type=t, name=t, rect=(0.0, 0.0, 4.0, 4.0))
         for t in ("kitchen", "living room", "bedroom", "office", "bathroom")]


def test_house_priors_vary_round_the_catalog_and_keep_fixtures():
    cfg = SceneGenConfig()
    draws = [house_priors(s, cfg) for s in range(400)]
    kettle = np.array([d["kettle"]["kitchen"] for d in draws])
    # Beta(k p, k (1 - p)) has mean p and sd sqrt(p (1 - p) / (k + 1)) = 0.23 here; the mean of 400
    # draws has sd 0.011, so 0.05 is more than four of them.
    assert abs(kettle.mean() - CATEGORIES["kettle"].rooms["kitchen"]) < 0.05
    assert kettle.std() > 0.1
    assert all(d["toilet"]["bathroom"] == 1.0 and d["bed"]["bedroom"] == 1.0 for d in draws)
    assert all("bathroom" not in d["sofa"] for d in draws)


def test_room_inventory_follows_the_house_priors_it_is_given():
    cfg = SceneGenConfig()
    room = ROOMS[0]
    never = {name: {t: 0.0 for t in row} for name, row in house_priors(0, cfg).items()}
    assert room_inventory(1, cfg, room, never) == []
    always = {name: {t: 1.0 for t in row} for name, row in never.items()}
    names = {c.name for c in room_inventory(1, cfg, room, always)}
    assert names == {name for name, cat in CATEGORIES.items() if "kitchen" in cat.rooms}


def test_displace_moves_only_portable_things_to_rooms_that_can_take_them():
    rng = np.random.default_rng(3)
    inventories = [[CATEGORIES[n] for n in names] for names in (
        ["kitchen counter", "kettle", "refrigerator"], ["sofa", "coffee table", "remote control"],
        ["bed", "backpack"], ["desk", "laptop"], ["toilet"])]
    kept = displace(rng, SceneGenConfig(p_displaced=0.0), ROOMS, inventories)
    assert [[c.name for c in inv] for inv in kept] == [sorted((c.name for c in inv),
                                                              key=list(CATEGORIES).index) for inv in inventories]
    moved = displace(rng, SceneGenConfig(p_displaced=1.0), ROOMS, inventories)
    where = {c.name: i for i, inv in enumerate(moved) for c in inv}
    for i, inv in enumerate(inventories):
        for cat in inv:
            others = [j for j, o in enumerate(inventories) if j != i]
            can_go = cat.placement != "surface" or any(s in {c.name for c in inventories[j]}
                                                       for j in others for s in cat.on)
            if is_portable(cat) and can_go:
                assert where[cat.name] != i, cat.name
                if cat.placement == "surface":  # lands where one of its supports is
                    assert any(s in {c.name for c in moved[where[cat.name]]} for s in cat.on)
            else:  # a fixture, or a kettle with no counter or table elsewhere to stand on
                assert where[cat.name] == i, cat.name
    assert not is_portable(CATEGORIES["toilet"]) and not is_portable(CATEGORIES["desk"])
    assert is_portable(CATEGORIES["backpack"]) and is_portable(CATEGORIES["kettle"])


def test_generated_houses_leave_some_things_in_unusual_rooms():
    unusual = total = 0
    for seed in range(30):
        spec = generate_scene(seed)
        for o in spec.objects:
            cat = CATEGORIES[o.category]
            if is_portable(cat) and not cat.extra:
                total += 1
                unusual += spec.room(o.room).type not in cat.rooms
    assert total > 100
    assert 0.03 < unusual / total < 0.4


def test_placement_knobs_are_checked():
    with pytest.raises(ValidationError, match="prior_concentration"):
        SceneGenConfig(prior_concentration=0.0)
    with pytest.raises(ValidationError, match="p_displaced"):
        SceneGenConfig(p_displaced=1.5)
