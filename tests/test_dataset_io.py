"""CAEQs I/O: every bad input is reported with where, field and why; valid data round-trips."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from coneqsa.dataset.io import dataset_problems, dump_dataset, load_dataset, resolve_scene, save_dataset
from coneqsa.dataset.schema import DUMMY_CHOICE, Dataset, HabitatScene
from coneqsa.errors import DatasetError, Problem
from coneqsa.sim.spec import SceneSpec, dump_scene

SCENE = {
    "format": "coneqsa-scene", "version": 1, "id": "toy",
    "rooms": [{"id": "kitchen", "type": "kitchen", "name": "kitchen", "rect": [0.0, 0.0, 4.0, 4.0]},
              {"id": "hall", "type": "hallway", "name": "hallway", "rect": [4.0, 0.0, 8.0, 4.0]}],
    "doors": [{"id": "d1", "rooms": ["kitchen", "hall"], "center": [4.0, 2.0], "width": 0.9}],
    "objects": [{"id": "stove_1", "category": "stove", "room": "kitchen", "position": [1.0, 1.0],
                 "size": [0.7, 0.6], "height": 0.9, "state": "on", "color": "white"}],
}


def _question(qid: str, **changes: object) -> dict:
    q = {"id": qid, "text": "Is the stove on?", "choices": ["Yes", "No", DUMMY_CHOICE, DUMMY_CHOICE],
         "answer": "A", "urgency": 0.85, "arrival_s": 0.0, "category": "state",
         "meta": {"targets": ["stove"], "object_ids": ["stove_1"]}}
    q.update(changes)
    return q


def _scenario(sid: str, **changes: object) -> dict:
    sc = {"id": sid, "scene": copy.deepcopy(SCENE), "max_steps": 12,
          "init_pose": {"x": 6.0, "y": 2.0, "yaw": 0.5},
          "questions": [_question(f"{sid}-q1"),
                        _question(f"{sid}-q2", text="What color is the stove?", category="state", urgency=0.1,
                                  choices=["white", "black", "gray", "red"], arrival_s=120.0)]}
    sc.update(changes)
    return sc


def _dataset(*scenarios: dict) -> dict:
    return {"format": "caeqs", "version": 1, "name": "toy", "split": "test",
            "scenarios": list(scenarios) or [_scenario("s1"), _scenario("s2")]}


def _problems(data: dict | str) -> list[Problem]:
    text = data if isinstance(data, str) else json.dumps(data)
    with pytest.raises(DatasetError) as info:
        load_dataset(text)
    problems = list(info.value.problems)
    assert problems == dataset_problems(text)
    return problems


def _find(problems: list[Problem], where: str, field: str) -> Problem:
    hits = [p for p in problems if p.where == where and p.field == field]
    assert hits, f"no problem at {where} / {field}; got: {[str(p) for p in problems]}"
    return hits[0]


# ------------------------------------------------------------------------------------------ valid data
def test_valid_dataset_loads_and_round_trips_byte_identical():
    text = json.dumps(_dataset())
    assert dataset_problems(text) == []
    ds = load_dataset(text)
    dumped = dump_dataset(ds)
    assert dump_dataset(load_dataset(dumped)) == dumped
    assert load_dataset(dumped.encode()) == ds


def test_dump_is_canonical_for_equal_datasets():
    a = _dataset()
    b = copy.deepcopy(a)
    # the same meta with its keys in another order
    b["scenarios"][0]["questions"][0]["meta"] = {"object_ids": ["stove_1"], "targets": ["stove"]}
    assert dump_dataset(load_dataset(json.dumps(a))) == dump_dataset(load_dataset(json.dumps(b)))


def test_save_then_load_from_path(tmp_path: Path):
    ds = load_dataset(json.dumps(_dataset()))
    path = tmp_path / "d.json"
    save_dataset(ds, path)
    assert load_dataset(path) == ds
    assert load_dataset(str(path)) == ds


def test_relative_scene_path_resolves_against_the_dataset_file(tmp_path: Path):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "toy.json").write_text(json.dumps(SCENE))
    path = tmp_path / "d.json"
    path.write_text(json.dumps(_dataset(_scenario("s1", scene="scenes/toy.json"))))
    ds = load_dataset(path)
    assert ds.scenarios[0].scene == "scenes/toy.json"
    spec = resolve_scene(ds.scenarios[0], tmp_path)
    assert isinstance(spec, SceneSpec) and spec.id == "toy"
    # the same text read from another folder cannot find the scene
    problems = _problems(path.read_text())
    assert "does not exist" in _find(problems, "scenario s1", "scene").reason


def test_relative_scene_path_is_checked_for_navigability(tmp_path: Path):
    (tmp_path / "toy.json").write_text(dump_scene(SceneSpec.model_validate(SCENE)))
    path = tmp_path / "d.json"
    path.write_text(json.dumps(_dataset(_scenario("s1", scene="toy.json", init_pose={"x": 1.0, "y": 1.0}))))
    problems = dataset_problems(path)
    assert "not navigable" in _find(problems, "scenario s1", "init_pose").reason


def test_habitat_reference_is_accepted_without_navigability_check():
    data = _dataset(_scenario("s1", scene={"hm3d": "00853-5cdEh9F2hJL", "floor": 0},
                              init_pose={"x": -100.0, "y": 7.0}))
    ds = load_dataset(json.dumps(data))
    assert isinstance(ds.scenarios[0].scene, HabitatScene)
    with pytest.raises(DatasetError, match="HM3D"):
        resolve_scene(ds.scenarios[0])


def test_check_scenes_false_skips_scene_checks():
    data = _dataset(_scenario("s1", init_pose={"x": 1.0, "y": 1.0}))
    assert dataset_problems(json.dumps(data), check_scenes=False) == []
    assert dataset_problems(json.dumps(data))


# ------------------------------------------------------------------------------------------ bad inputs
def test_not_json_names_line_and_column():
    (p,) = _problems('{\n  "format": "caeqs",\n  oops\n}')
    assert p.field == "(file)"
    assert "not valid JSON" in p.reason and "line 3" in p.reason and "column 3" in p.reason


def test_missing_file_is_reported(tmp_path: Path):
    with pytest.raises(DatasetError) as info:
        load_dataset(tmp_path / "nope.json")
    assert "file not found" in info.value.problems[0].reason


def test_wrong_format():
    (p,) = _problems(dict(_dataset(), format="coneqsa-scene"))
    assert (p.where, p.field) == ("dataset", "format")
    assert "'caeqs'" in p.reason and "scene spec" in p.reason


def test_wrong_version():
    (p,) = _problems(dict(_dataset(), version=2))
    assert (p.where, p.field) == ("dataset", "version")
    assert "unsupported version 2" in p.reason


def test_missing_field():
    data = _dataset()
    del data["scenarios"][1]["questions"][0]["answer"]
    p = _find(_problems(data), "scenario s2 question s2-q1", "answer")
    assert "missing" in p.reason


def test_missing_dataset_field():
    data = _dataset()
    del data["name"]
    assert "missing" in _find(_problems(data), "dataset", "name").reason


def test_wrong_type():
    data = _dataset()
    data["scenarios"][0]["questions"][1]["urgency"] = "high"
    p = _find(_problems(data), "scenario s1 question s1-q2", "urgency")
    assert "wrong type" in p.reason and "number" in p.reason and "'high'" in p.reason


@pytest.mark.parametrize("choices", [["Yes", "No", DUMMY_CHOICE], ["a", "b", "c", "d", "e"]])
def test_not_exactly_four_choices(choices: list[str]):
    data = _dataset()
    data["scenarios"][0]["questions"][0]["choices"] = choices
    p = _find(_problems(data), "scenario s1 question s1-q1", "choices")
    assert f"exactly 4 choices, got {len(choices)}" in p.reason


def test_answer_outside_a_to_d():
    data = _dataset()
    data["scenarios"][0]["questions"][0]["answer"] = "E"
    p = _find(_problems(data), "scenario s1 question s1-q1", "answer")
    assert "A, B, C, D" in p.reason and "'E'" in p.reason


def test_answer_on_a_dummy_choice():
    data = _dataset()
    data["scenarios"][0]["questions"][0]["answer"] = "C"
    assert "dummy" in _find(_problems(data), "scenario s1 question s1-q1", "answer").reason


@pytest.mark.parametrize("urgency", [-0.1, 1.5])
def test_urgency_outside_unit_interval(urgency: float):
    data = _dataset()
    data["scenarios"][1]["questions"][1]["urgency"] = urgency
    p = _find(_problems(data), "scenario s2 question s2-q2", "urgency")
    assert "[0, 1]" in p.reason and str(urgency) in p.reason


def test_negative_arrival_time():
    data = _dataset()
    data["scenarios"][0]["questions"][1]["arrival_s"] = -5
    p = _find(_problems(data), "scenario s1 question s1-q2", "arrival_s")
    assert "within [0, 86400] s" in p.reason and "-5" in p.reason


def test_duplicate_scenario_ids():
    p = _find(_problems(_dataset(_scenario("s1"), _scenario("s1"))), "scenario s1", "id")
    assert "duplicate scenario id 's1'" in p.reason


def test_duplicate_question_ids():
    data = _dataset()
    data["scenarios"][0]["questions"][1]["id"] = "s1-q1"
    p = _find(_problems(data), "scenario s1 question s1-q1", "id")
    assert "duplicate question id" in p.reason


def test_duplicate_choice_texts():
    data = _dataset()
    data["scenarios"][0]["questions"][1]["choices"] = ["white", "black", "white", "red"]
    p = _find(_problems(data), "scenario s1 question s1-q2", "choices")
    assert "'white' appears twice" in p.reason and "A and C" in p.reason


def test_unknown_category():
    data = _dataset()
    data["scenarios"][0]["questions"][1]["category"] = "colour"
    p = _find(_problems(data), "scenario s1 question s1-q2", "category")
    assert "unknown category 'colour'" in p.reason and "existence" in p.reason


def test_init_pose_not_navigable():
    data = _dataset(_scenario("s1", init_pose={"x": 1.0, "y": 1.0}),
                    _scenario("s2", init_pose={"x": 50, "y": 1}))
    problems = _problems(data)
    on_stove = _find(problems, "scenario s1", "init_pose")
    assert "not navigable" in on_stove.reason and "nearest free point" in on_stove.reason
    assert "outside every room" in _find(problems, "scenario s2", "init_pose").reason


def test_scene_object_outside_every_room():
    sc = _scenario("s1")
    sc["scene"]["objects"].append({"id": "sofa_1", "category": "sofa", "room": "hall",
                                   "position": [20.0, 2.0], "size": [2.0, 0.9], "height": 0.85})
    p = _find(_problems(_dataset(sc)), "scenario s1", "scene.objects[1].position")
    assert "outside every room" in p.reason


def test_scene_structural_error_has_a_scene_field_path():
    sc = _scenario("s1")
    sc["scene"]["objects"][0]["height"] = "tall"
    p = _find(_problems(_dataset(sc)), "scenario s1", "scene.objects[0].height")
    assert "wrong type" in p.reason
    assert not any("HabitatScene" in q.field or "hm3d" in q.field for q in _problems(_dataset(sc)))


def test_empty_scene_path():
    p = _find(_problems(_dataset(_scenario("s1", scene=""))), "scenario s1", "scene")
    assert "empty" in p.reason


def test_scene_of_the_wrong_kind():
    p = _find(_problems(_dataset(_scenario("s1", scene=5))), "scenario s1", "scene")
    assert "inline scene spec" in p.reason


def test_every_problem_is_listed_not_only_the_first():
    data = _dataset(_scenario("s1"), _scenario("s2"), _scenario("s2"))
    data["scenarios"][0]["questions"][0]["answer"] = "Z"
    data["scenarios"][0]["questions"][1]["urgency"] = 3
    data["scenarios"][1]["questions"][1]["choices"] = ["x"]
    data["scenarios"][1]["init_pose"] = {"x": 1.0, "y": 1.0}
    problems = _problems(data)
    got = {(p.where, p.field) for p in problems}
    assert {("scenario s1 question s1-q1", "answer"), ("scenario s1 question s1-q2", "urgency"),
            ("scenario s2 question s2-q2", "choices"), ("scenario s2", "init_pose"),
            ("scenario s2", "id")} <= got
    assert str(_find(problems, "scenario s1 question s1-q1", "answer")).startswith(
        "scenario s1 question s1-q1: answer: ")


def test_scenario_without_id_is_named_by_position():
    sc = _scenario("s1")
    del sc["id"]
    problems = _problems(_dataset(sc))
    assert "missing" in _find(problems, "scenarios[0]", "id").reason


def test_dataset_model_equals_loaded_model():
    ds = load_dataset(json.dumps(_dataset()))
    assert isinstance(ds, Dataset) and [s.id for s in ds.scenarios] == ["s1", "s2"]
