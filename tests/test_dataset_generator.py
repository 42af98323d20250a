"""The synthetic CAEQs generator: the paper's exact proportions, determinism, disjoint splits, answers."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from collections import Counter

import pytest
from hypothesis import given
from hypothesis import strategies as st

from coneqsa.catalog import CATEGORIES, STATE_PAIRS
from coneqsa.dataset.generator import (
    JOINT_TABLE,
    PAPER_CATEGORY_COUNTS,
    PAPER_LEVEL_COUNTS,
    SPLITS,
    generate_dataset,
    scene_seed,
    slot_table,
)
from coneqsa.dataset.io import dump_dataset, load_dataset
from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS, Dataset, Question, Scenario
from coneqsa.dataset.templates import LEVEL_BANDS, TEMPLATES, level_of, state_phrase
from coneqsa.errors import UnknownNameError
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.spec import ObjectSpec, SceneSpec


@pytest.fixture(scope="module")
def test40() -> Dataset:
    return generate_dataset("test", 40, 0)


def _questions(ds: Dataset) -> list[Question]:
    return [q for sc in ds.scenarios for q in sc.questions]


# ------------------------------------------------------------------------------------------ proportions
def test_paper_counts_hold_exactly_for_40_scenes(test40: Dataset):
    qs = _questions(test40)
    assert len(test40.scenarios) == 40 and len(qs) == 200
    assert Counter(q.category for q in qs) == PAPER_CATEGORY_COUNTS
    assert Counter(level_of(q.urgency) for q in qs) == PAPER_LEVEL_COUNTS
    joint = Counter((q.category, level_of(q.urgency)) for q in qs)
    assert joint == {(c, lv): n for c, row in JOINT_TABLE.items() for lv, n in row.items() if n}


def test_joint_table_has_the_paper_marginals():
    assert {c: sum(row.values()) for c, row in JOINT_TABLE.items()} == PAPER_CATEGORY_COUNTS
    levels = {lv: sum(row[lv] for row in JOINT_TABLE.values()) for lv in PAPER_LEVEL_COUNTS}
    assert levels == PAPER_LEVEL_COUNTS


@pytest.mark.parametrize("n_questions", [5, 10, 15, 35, 100, 195, 205, 500])
def test_slot_table_scales_by_largest_remainder(n_questions: int):
    table = slot_table(n_questions)
    assert sum(table.values()) == n_questions
    assert all(JOINT_TABLE[c][lv] > 0 for c, lv in table)  # no cell without templates
    for totals, pos in ((PAPER_CATEGORY_COUNTS, 0), (PAPER_LEVEL_COUNTS, 1)):
        got = Counter()
        for cell, n in table.items():
            got[cell[pos]] += n
        for key, w in totals.items():
            exact = w * n_questions / sum(totals.values())
            assert math.floor(exact) <= got[key] <= math.ceil(exact)


def test_arrivals_three_initial_then_120_and_240(test40: Dataset):
    for sc in test40.scenarios:
        assert sorted(q.arrival_s for q in sc.questions) == [0.0, 0.0, 0.0, 120.0, 240.0]
        assert [q.id for q in sc.questions] == [f"{sc.id}-q{k}" for k in range(1, 6)]
    assert [sc.id for sc in test40.scenarios] == [f"test-{i:03d}" for i in range(40)]


def test_follow_ups_are_drawn_at_random(test40: Dataset):
    # which template category arrives late varies: not always the same slot kind
    late = Counter(q.category for sc in test40.scenarios for q in sc.questions if q.arrival_s > 0)
    assert len(late) >= 4


def test_urgency_inside_the_band_of_its_template(test40: Dataset):
    by_id = {t.id: t for t in TEMPLATES}
    for q in _questions(test40):
        t = by_id[q.meta["template"]]
        lo, hi = LEVEL_BANDS[t.level]
        assert lo <= q.urgency < hi or (t.level == "high" and q.urgency == 1.0)
        assert q.meta["level"] == t.level == level_of(q.urgency)
        assert q.category == t.category


def test_high_urgency_questions_are_about_safety(test40: Dataset):
    for sc in test40.scenarios:
        for q in sc.questions:
            if level_of(q.urgency) == "high":
                cat = CATEGORIES[q.meta["targets"][0]]
                assert cat.urgency == "high" or (cat.name == "window" and "child" in q.text), q.text


# ------------------------------------------------------------------------------------------ determinism
@pytest.mark.slow
@pytest.mark.usefixtures("fresh_blocks")  # built again, not read back from the session's block cache
def test_same_seed_gives_byte_identical_dump(test40: Dataset):
    assert dump_dataset(generate_dataset("test", 40, 0)) == dump_dataset(test40)


@pytest.mark.slow
@pytest.mark.usefixtures("fresh_blocks")
def test_houses_built_in_worker_processes_give_the_same_dataset(test40: Dataset):
    assert dump_dataset(generate_dataset("test", 40, 0, workers=2)) == dump_dataset(test40)


@pytest.mark.slow
@pytest.mark.usefixtures("fresh_blocks")  # the subprocess inherits no block cache either
def test_same_seed_is_identical_across_processes_and_hash_seeds():
    code = ("import sys; from coneqsa.dataset.generator import generate_dataset; "
            "from coneqsa.dataset.io import dump_dataset; "
            "sys.stdout.write(dump_dataset(generate_dataset('val', 2, 7)))")
    env = dict(os.environ, PYTHONHASHSEED="12345")
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    out = run.stdout
    assert out == dump_dataset(generate_dataset("val", 2, 7))


def test_different_seed_gives_a_different_dataset():
    assert dump_dataset(generate_dataset("test", 4, 0)) != dump_dataset(generate_dataset("test", 4, 1))


@given(seed_a=st.integers(0, 10**6), seed_b=st.integers(0, 10**6), i=st.integers(0, 99_999),
       j=st.integers(0, 99_999), attempt_a=st.integers(0, 999), attempt_b=st.integers(0, 999))
def test_scene_seeds_of_two_splits_never_meet(seed_a, seed_b, i, j, attempt_a, attempt_b):
    seeds = {split: scene_seed(split, seed_a, i, attempt_a) for split in SPLITS}
    assert len(set(seeds.values())) == len(SPLITS)
    assert scene_seed("test", seed_a, i, attempt_a) != scene_seed("val", seed_b, j, attempt_b)
    if (seed_a, i, attempt_a) != (seed_b, j, attempt_b):
        assert scene_seed("test", seed_a, i, attempt_a) != scene_seed("test", seed_b, j, attempt_b)


@pytest.mark.slow
def test_val_and_test_scenes_are_disjoint(test40: Dataset):
    val = generate_dataset("val", 40, 0)
    assert val.split == "val" and val.scenarios[0].id == "val-000"
    test_seeds = {sc.scene.seed for sc in test40.scenarios}
    val_seeds = {sc.scene.seed for sc in val.scenarios}
    assert len(test_seeds) == len(val_seeds) == 40 and not test_seeds & val_seeds
    houses = [{repr((sc.scene.rooms, sc.scene.objects)) for sc in ds.scenarios} for ds in (test40, val)]
    assert not houses[0] & houses[1]


def test_unknown_split_is_refused():
    with pytest.raises(UnknownNameError, match="test"):
        generate_dataset("dev", 2, 0)


# ------------------------------------------------------------------------------------------ validity
@pytest.mark.slow
def test_generated_dataset_passes_validation(test40: Dataset):
    text = dump_dataset(test40)
    assert load_dataset(text) == test40
    assert dump_dataset(load_dataset(text)) == text


def test_scenario_budget_and_pose(test40: Dataset):
    for sc in test40.scenarios:
        assert isinstance(sc.scene, SceneSpec)
        grid = NavGrid.from_scene(sc.scene)
        assert sc.max_steps == int(3 * math.sqrt(grid.navigable_area_m2))
        assert grid.is_free(sc.init_pose.x, sc.init_pose.y)
        assert grid.component_of(sc.init_pose.x, sc.init_pose.y) == 0
        assert -math.pi <= sc.init_pose.yaw <= math.pi


def test_correct_letters_are_balanced(test40: Dataset):
    letters = Counter(q.answer for q in _questions(test40))
    assert set(letters) == set(LETTERS)
    assert all(40 <= n <= 60 for n in letters.values())


def test_existence_is_about_half_no(test40: Dataset):
    ex = [q for q in _questions(test40) if q.category == "existence"]
    no = sum(q.answer_text == "No" for q in ex)
    assert 0.35 <= no / len(ex) <= 0.65


def test_choices_are_four_distinct_and_yes_no_padded(test40: Dataset):
    for q in _questions(test40):
        real = [c for c in q.choices if c != DUMMY_CHOICE]
        assert len(real) == len(set(real))
        assert q.answer_text != DUMMY_CHOICE
        if q.answer_text in ("Yes", "No"):
            assert sorted(real) == ["No", "Yes"] and q.choices.count(DUMMY_CHOICE) == 2
        if q.category == "counting":
            values = [int(c) for c in q.choices]
            assert values == sorted(values) and len(set(values)) == 4


# ------------------------------------------------------------------------------------------ answers
def _gap(a: ObjectSpec, b: ObjectSpec) -> float:
    ax0, ay0, ax1, ay1 = a.footprint
    bx0, by0, bx1, by1 = b.footprint
    return math.hypot(max(bx0 - ax1, ax0 - bx1, 0.0), max(by0 - ay1, ay0 - by1, 0.0))


def _asked_state(q: Question, category: str) -> str:
    """The state the question asks about, read from its words."""
    pair = next(p for p in STATE_PAIRS if set(p) <= set(CATEGORIES[category].states))
    phrase = {s: state_phrase(category, s) for s in pair}
    hits = [s for s in pair if re.search(rf"\b{phrase[s]}\b", q.text)]
    if not hits:  # some phrasings use the bare state word ("Is it true that the fan is not on?")
        phrase = {s: s for s in pair}
        hits = [s for s in pair if re.search(rf"\b{s}\b", q.text)]
    assert len(hits) == 1, q.text
    if re.search(rf"(\bnot|n't) {phrase[hits[0]]}\b", q.text):  # "is not off" asks "on"
        return next(s for s in pair if s != hits[0])
    return hits[0]


def _check_answer(sc: Scenario, q: Question) -> None:
    spec = sc.scene
    assert isinstance(spec, SceneSpec)
    by_id = {o.id: o for o in spec.objects}
    rooms = {r.id: r for r in spec.rooms}
    kind, targets, room_ids, ids = q.meta["kind"], q.meta["targets"], q.meta["rooms"], q.meta["object_ids"]
    wrong = [c for c in q.choices if c not in (q.answer_text, DUMMY_CHOICE)]

    def of(cat: str, room: str | None = None) -> list[ObjectSpec]:
        return [o for o in spec.objects if o.category == cat and (room is None or o.room == room)]

    if kind in ("exists_room", "exists_house"):
        room = room_ids[0] if kind == "exists_room" else None
        present = bool(of(targets[0], room))
        assert q.answer_text == ("Yes" if present else "No")
        if kind == "exists_room":
            assert rooms[room].name in q.text
            if not present:  # an absent object is a plausible one for the room
                cat, r = CATEGORIES[targets[0]], rooms[room]
                assert cat.rooms.get(r.type, 0) > 0 or cat.extra.get("room_name") == r.name
    elif kind == "count_room":
        assert q.answer_text == str(len(of(targets[0], room_ids[0])))
    elif kind == "count_house":
        assert q.answer_text == str(len(of(targets[0])))
    elif kind == "count_group":
        (anchor,) = [o for o in of(targets[1], room_ids[0]) if any(m.group == o.id for m in spec.objects)]
        members = [o for o in spec.objects if o.group == anchor.id and o.category == targets[0]]
        assert q.answer_text == str(len(members))
    elif kind == "state":
        o = by_id[ids[0]]
        assert q.answer_text == ("Yes" if _asked_state(q, o.category) == o.state else "No")
    elif kind == "color":
        assert q.answer_text == by_id[ids[0]].color
    elif kind == "where":
        (o,) = of(targets[0])
        assert q.answer_text == rooms[o.room].name
    elif kind in ("on_top", "on_top_device"):
        on = {o.category for o in spec.objects if o.on == ids[0]}
        assert q.answer_text in on and not on & set(wrong)
        if kind == "on_top_device":
            assert CATEGORIES[q.answer_text].states
    elif kind == "under":
        assert q.answer_text == by_id[by_id[ids[0]].on].category
    elif kind == "next_to":
        x = by_id[ids[0]]
        near = {o.category for o in spec.objects if o.room == x.room and o.id != x.id and _gap(x, o) <= 0.5}
        assert q.answer_text in near and not near & set(wrong)
    else:
        raise AssertionError(f"unknown kind {kind}")


def _check_unambiguous(sc: Scenario, q: Question) -> None:
    """A question about "the X" names an object that is alone in the house or in the room it names."""
    if q.meta["kind"] not in ("state", "color", "on_top", "on_top_device", "under", "next_to", "where"):
        return
    spec = sc.scene
    o = next(o for o in spec.objects if o.id == q.meta["object_ids"][0])
    same = [p for p in spec.objects if p.category == o.category]
    room = next(r for r in spec.rooms if r.id == o.room)
    if len(same) > 1:
        assert f"in the {room.name}" in q.text and sum(p.room == o.room for p in same) == 1, q.text


@pytest.mark.parametrize("seed", [0, 1])
def test_answers_match_the_scene(seed: int, test40: Dataset):
    ds = test40 if seed == 0 else generate_dataset("test", 8, seed)
    kinds = Counter()
    for sc in ds.scenarios:
        for q in sc.questions:
            _check_answer(sc, q)
            _check_unambiguous(sc, q)
            kinds[q.meta["kind"]] += 1
    if seed == 0:
        assert len(kinds) >= 10  # most question kinds are exercised


# ------------------------------------------------------------------------------------------ relatedness
def _related(a: Question, b: Question) -> bool:
    shared_targets = set(a.meta["targets"]) & set(b.meta["targets"])
    return bool(shared_targets or set(a.meta["rooms"]) & set(b.meta["rooms"]))


def test_questions_of_a_scene_are_related(test40: Dataset):
    related = sum(any(_related(a, b) for i, a in enumerate(sc.questions) for b in sc.questions[i + 1:])
                  for sc in test40.scenarios)
    assert related >= 0.6 * len(test40.scenarios)


def test_dependent_pairs_are_real_and_ordered(test40: Dataset):
    with_pair = 0
    for sc in test40.scenarios:
        by_id = {q.id: q for q in sc.questions}
        deps = [q for q in sc.questions if "depends_on" in q.meta]
        with_pair += bool(deps)
        for q in deps:
            pre = by_id[q.meta["depends_on"]]
            assert pre.id != q.id and pre.arrival_s <= q.arrival_s
            assert pre.meta["kind"] in ("where", "exists_room") and pre.answer_text != "No"
            if q.meta["kind"] == "count_room":
                assert (pre.meta["targets"], pre.meta["rooms"]) == (q.meta["targets"], q.meta["rooms"])
            else:
                assert q.meta["object_ids"][0] in pre.meta["object_ids"]
            assert q.meta["dependency"]
    assert with_pair >= 0.2 * len(test40.scenarios)
