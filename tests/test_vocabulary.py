"""The household vocabulary as data: the built-in file loads and holds what real homes are asked about; a
user's file of extra categories is checked field by field (one-line errors naming file, entry, field);
a user's categories change nothing where they are not used; generated splits ask about non-objects."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from coneqsa.catalog import (
    CATEGORIES,
    KINDS,
    ROOM_TYPES,
    builtin_vocabulary,
    load_vocabulary,
)
from coneqsa.dataset.io import dump_dataset
from coneqsa.errors import ValidationError, VocabularyError
from coneqsa.sim.scenegen import generate_scene
from coneqsa.sim.spec import dump_scene

ROOT = Path(__file__).resolve().parents[1]
_PLAIN = re.compile(r"^[a-z0-9][a-z0-9 '\-]*$")

#: Things real CAEQs questions and the indoor label sets name that the 63-category catalog lacked.
ASKED = ("cushion", "pillow", "quilt", "bed sheet", "blanket", "fruit bowl", "fruit", "apple", "banana", "painting",
         "piano", "globe", "wine bottle", "scarf", "clock", "curtain", "shelf", "plate", "bowl", "frying pan", "pot",
         "knife", "bottle", "toy", "shoes", "clothes", "smoke", "fire", "puddle", "ceiling light", "front door",
         "floor", "wall")
#: The 63 names of the catalog before it became data: the parser and older datasets use them.
OLD = ("refrigerator", "stove", "oven", "dishwasher", "kitchen counter", "sink", "microwave", "kettle", "toaster",
       "cabinet", "fire extinguisher", "trash can", "dining table", "chair", "vase", "candle", "cup", "sofa",
       "armchair", "coffee table", "tv stand", "tv", "bookshelf", "floor lamp", "plant", "remote control", "rug",
       "space heater", "fan", "guitar", "bed", "nightstand", "wardrobe", "dresser", "crib", "teddy bear",
       "table lamp", "window", "toilet", "bathtub", "shower", "towel", "mirror", "first aid kit", "desk",
       "office chair", "laptop", "monitor", "printer", "book", "backpack", "shoe rack", "coat rack", "umbrella",
       "suitcase", "smoke detector", "washing machine", "dryer", "laundry basket", "ironing board", "iron",
       "vacuum cleaner", "toolbox")


# ------------------------------------------------------------------------------------------- built-in
def test_the_builtin_vocabulary_is_the_size_of_real_homes_and_keeps_the_old_names():
    vocab = builtin_vocabulary()
    assert len(vocab.categories) >= 200
    assert list(vocab.categories)[: len(OLD)] == list(OLD)  # same names, same order first
    missing = [n for n in ASKED if n not in vocab.categories]
    assert not missing
    kinds = {c.kind for c in vocab.categories.values()}
    assert kinds == set(KINDS)
    assert CATEGORIES is vocab.categories and builtin_vocabulary() is vocab  # loaded once


def test_every_builtin_category_is_well_formed():
    vocab = builtin_vocabulary()
    names = set(vocab.categories)
    for c in vocab.categories.values():
        assert len(c.size) == 3 and all(v > 0 for v in c.size), c.name
        assert set(c.rooms) <= set(ROOM_TYPES) and all(0.0 <= p <= 1.0 for p in c.rooms.values()), c.name
        assert c.rooms or c.extra.get("room_name"), c.name  # placed somewhere
        assert set(c.on) <= names and (c.placement != "surface" or c.on), c.name
        assert set(c.similar) <= names and c.name not in c.similar, c.name
        assert all(_PLAIN.match(s) and (s not in names or s == c.name) for s in c.synonyms), c.name
        assert set(c.colors) <= set(vocab.colors), c.name
        assert all(s in {x for p in vocab.state_pairs for x in p} for s in c.states), c.name
    hazards = [c for c in vocab.categories.values() if c.kind == "hazard"]
    assert hazards and all(max(c.rooms.values(), default=0.0) <= 0.1 for c in hazards)  # rare on purpose


def test_the_data_file_is_package_data_and_states_its_source():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "data/*.toml" in conf["tool"]["setuptools"]["package-data"]["coneqsa"]
    text = (ROOT / "src" / "coneqsa" / "data" / "household.toml").read_text().split("\nroom_types")[0]
    head = " ".join(line.lstrip("# ") for line in text.splitlines())
    assert "ESTIMATED BY HAND" in head and "MiniLM" in head


def test_houses_hold_non_objects_the_camera_can_see():
    spec = generate_scene(7)
    cats = {o.category for o in spec.objects}
    assert {"floor", "wall"} <= cats
    for room in spec.rooms:
        floors = [o for o in spec.objects if o.room == room.id and o.category == "floor"]
        assert len(floors) == 1 and floors[0].size[0] * floors[0].size[1] > 0.8 * room.area
    assert any(CATEGORIES[c].kind in ("light", "fixture") for c in cats)


# ------------------------------------------------------------------------------------------- bad input
def _user(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "mine.toml"
    p.write_text(body)
    return p


_GOOD = 'size = [0.3, 0.15, 0.35]\nplacement = "wall"\nrooms = {hallway = 0.1}\n'


@pytest.mark.parametrize(("body", "entry", "field", "reason"), [
    ('[[category]]\nname = "sofa"\n' + _GOOD, "category 'sofa'", "name", "duplicate name"),
    ('[[category]]\nname = "aed"\n' + _GOOD + '[[category]]\nname = "aed"\n' + _GOOD, "category 'aed'", "name",
     "duplicate name"),
    ('[[category]]\nname = "aed"\nsize = [0.3, 0.15, 0.35]\nplacement = "wall"\nrooms = {garage = 0.5}\n',
     "category 'aed'", "rooms.garage", "unknown room type"),
    ('[[category]]\nname = "aed"\nsize = [0.3, 0.15, 0.35]\nplacement = "wall"\nrooms = {hallway = 1.5}\n',
     "category 'aed'", "rooms.hallway", "prior must be in [0, 1]"),
    ('[[category]]\nname = "aed"\nsize = [0.3, 0.15, 0.35]\nplacement = "wall"\nrooms = {hallway = -0.1}\n',
     "category 'aed'", "rooms.hallway", "prior must be in [0, 1]"),
    ('[[category]]\nname = "aed"\nplacement = "wall"\nrooms = {hallway = 0.1}\n', "category 'aed'", "size",
     "missing"),
    ('[[category]]\nname = "aed"\nsize = [0.3, 0.0, 0.35]\nplacement = "wall"\nrooms = {}\n', "category 'aed'",
     "size", "each length"),
    ('[[category]]\nname = "aed"\n' + _GOOD + 'states = ["broken"]\n', "category 'aed'", "states", "unknown state"),
    ('[[category]]\nname = "aed"\n' + _GOOD + 'similar = ["gizmo"]\n', "category 'aed'", "similar",
     "not another category"),
    ('[[category]]\nname = "aed"\n' + _GOOD + 'colour = ["red"]\n', "category 'aed'", "colour", "unknown field"),
    ('[[category]]\nname = "aed"\nsize = [0.3, 0.15, 0.35]\nplacement = "shelf"\nrooms = {}\n', "category 'aed'",
     "placement", "must be one of"),
])
def test_a_bad_user_vocabulary_gets_one_line_naming_file_entry_and_field(tmp_path, body, entry, field, reason):
    path = _user(tmp_path, body)
    with pytest.raises(VocabularyError) as info:
        load_vocabulary(path)
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(f"{path}: {entry}: {field}: ")
    assert reason in text
    assert isinstance(info.value, ValidationError)


def test_a_user_file_that_is_not_toml_is_named(tmp_path):
    path = _user(tmp_path, "[[category]\nname = ")
    with pytest.raises(VocabularyError, match=re.escape(str(path)) + ": not valid TOML"):
        load_vocabulary(path)


def test_the_example_user_vocabulary_loads_and_leaves_the_builtin_one_alone():
    before = builtin_vocabulary().digest
    vocab = load_vocabulary(ROOT / "examples" / "vocabulary" / "defibrillator.toml")
    assert {"defibrillator", "baby gate"} == vocab.user and vocab.in_houses == {"defibrillator"}
    assert vocab.digest != before and builtin_vocabulary().digest == before
    assert "defibrillator" not in CATEGORIES


# ------------------------------------------------------------------------------------------- isolation
def _rare_user(tmp_path: Path, in_houses: bool) -> Path:
    """A user category that may enter houses but that the houses of these seeds never draw."""
    return _user(tmp_path, '[[category]]\nname = "defibrillator"\nsize = [0.3, 0.15, 0.35]\nplacement = "wall"\n'
                           f'rooms = {{hallway = 0.0005}}\nin_houses = {str(in_houses).lower()}\n')


@pytest.mark.parametrize("in_houses", [False, True])
def test_a_user_category_changes_no_house_it_does_not_enter(tmp_path, in_houses):
    vocab = load_vocabulary(_rare_user(tmp_path, in_houses))
    for seed in (0, 1, 2, 3):
        plain, other = generate_scene(seed), generate_scene(seed, vocabulary=vocab)
        assert "defibrillator" not in {o.category for o in other.objects}
        assert dump_scene(plain) == dump_scene(other)  # per-category streams: no other draw moved


def test_a_user_category_that_enters_houses_does_so_where_its_file_says(tmp_path):
    path = _user(tmp_path, '[[category]]\nname = "defibrillator"\nsize = [0.3, 0.15, 0.35]\nplacement = "wall"\n'
                           'elevation = 1.2\nrooms = {hallway = 1.0}\nin_houses = true\n')
    vocab = load_vocabulary(path)
    spec = generate_scene(5, vocabulary=vocab)
    placed = [o for o in spec.objects if o.category == "defibrillator"]
    halls = [r.id for r in spec.rooms if r.type == "hallway"]
    assert halls and placed and {o.room for o in placed} <= set(halls)
    from coneqsa.sim.spec import scene_problems

    assert scene_problems(spec, vocabulary=vocab) == []
    assert any("unknown object category" in p.reason for p in scene_problems(spec))


@pytest.mark.slow
def test_a_user_category_leaves_a_generated_dataset_that_does_not_use_it_byte_identical(tmp_path):
    from coneqsa.dataset.generator import generate_dataset

    vocab = load_vocabulary(_rare_user(tmp_path, True))
    plain = generate_dataset("val", n_scenes=3, seed=4)
    other = generate_dataset("val", n_scenes=3, seed=4, vocabulary=vocab)
    assert dump_dataset(plain) == dump_dataset(other)


def test_a_generated_split_asks_about_non_objects():
    from coneqsa.dataset.generator import generate_dataset

    ds = generate_dataset("test", n_scenes=40, seed=0)
    kinds = [CATEGORIES[q.meta["targets"][0]].kind for sc in ds.scenarios for q in sc.questions]
    assert sum(k != "object" for k in kinds) >= 0.1 * len(kinds)
    assert "hazard" in kinds and "surface" in kinds


@pytest.mark.slow
def test_a_dataset_holding_a_user_category_validates_with_its_vocabulary_only(tmp_path):
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.dataset.io import dataset_problems

    path = _user(tmp_path, '[[category]]\nname = "defibrillator"\nsize = [0.3, 0.15, 0.35]\nplacement = "wall"\n'
                           'elevation = 1.2\nrooms = {hallway = 1.0, kitchen = 1.0}\nin_houses = true\n')
    vocab = load_vocabulary(path)
    ds = generate_dataset("val", n_scenes=1, seed=2, vocabulary=vocab)
    assert any(o.category == "defibrillator" for o in ds.scenarios[0].scene.objects)
    file = tmp_path / "ds.json"
    file.write_text(dump_dataset(ds))
    assert dataset_problems(file, vocabulary=vocab) == []
    assert any("unknown object category 'defibrillator'" in p.reason for p in dataset_problems(file))


@pytest.mark.slow  # two blocks of houses
@pytest.mark.usefixtures("fresh_blocks")
def test_houses_with_a_user_category_are_the_same_built_in_worker_processes(tmp_path):
    from coneqsa.dataset.generator import generate_dataset

    path = _user(tmp_path, '[[category]]\nname = "defibrillator"\nsize = [0.3, 0.15, 0.35]\nplacement = "wall"\n'
                           'elevation = 1.2\nrooms = {hallway = 1.0}\nin_houses = true\n')
    vocab = load_vocabulary(path)  # crosses to the house builders pickled
    forked = dump_dataset(generate_dataset("val", n_scenes=2, seed=1, workers=2, vocabulary=vocab))
    assert dump_dataset(generate_dataset("val", n_scenes=2, seed=1, vocabulary=vocab)) == forked
    assert "defibrillator" in forked
