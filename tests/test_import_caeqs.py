"""Importing the authors' CAEQs YAML files and Explore-EQA's CSVs: every field kept, every error names its file.

The files are written here, in the authors' formats, with the cases that break naive readers: a null
pose, choices inline in the question text, padding, apostrophes, commas and quotes inside choices, a
group id that YAML would read as a number.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from coneqsa.dataset.io import dump_dataset, load_dataset
from coneqsa.dataset.schema import DUMMY_CHOICE, Dataset, HabitatScene, InitPose, Question, Scenario
from coneqsa.errors import DatasetError
from coneqsa.interop.caeqs_yaml import import_caeqs, split_choices
from coneqsa.interop.explore_eqa_csv import import_explore_eqa, parse_choices

PAD = DUMMY_CHOICE


def _q(stem: str, choices: list[str], answer: str, urgency: float) -> dict:
    inline = " ".join(f"{letter}) {c}" for letter, c in zip("ABCD", choices, strict=True))
    return {"question": f"{stem} {inline}.", "answer": answer, "urgency": urgency}


def _group(gid: str, *, pose: tuple | None = (-4.2, 1.5, 1.0, -2.0)) -> dict:
    x, y, z, a = pose if pose is not None else (None, None, None, None)
    return {
        "group_id": gid, "scene": "00007-UQuchpekHRJ", "floor": 0,
        "init_x": x, "init_y": y, "init_z": z, "init_angle": a,
        "questions_init": [
            _q("Where can I find the \"Welcome\" mat?", ["By the door, on the left", "In Sam's room",
                                                          "Under the 'good' rug", "On the porch"], "A", 0.2),
            _q("Is the stove still on?", ["Yes", "No", PAD, PAD], "B", 0.9),
            _q("How many chairs are around the dining table?", ["Two", "Four", "Six", "Eight"], "B", 0.4),
        ],
        "questions_follow_up": [
            _q("Did I leave my jacket on the bench near the front door?", ["Yes", "No", PAD, PAD], "A", 0.2),
            _q("What color is the sofa?", ["Red", "Blue, with white stripes", "Green", PAD], "C", 0.6),
        ],
    }


def _write(folder: Path, name: str, data: dict) -> Path:
    path = folder / name
    # The authors wrote their files with yaml.dump: long texts are folded over several lines.
    path.write_text(yaml.safe_dump(data, sort_keys=False, width=60), encoding="utf-8")
    return path


def test_every_field_is_kept_and_choices_are_split_intact(tmp_path):
    src = _write(tmp_path, "G000-00007.yaml", _group("000"))
    assert "\n    " in src.read_text()  # some question text really is folded
    ds = import_caeqs([src]).dataset
    (sc,) = ds.scenarios
    assert sc.id == "000"
    assert sc.scene == HabitatScene(hm3d="00007-UQuchpekHRJ", floor=0)
    assert sc.init_pose == InitPose(x=-4.2, y=1.0, yaw=-2.0, height=1.5)
    qs = sc.questions
    assert [q.arrival_s for q in qs] == [0.0, 0.0, 0.0, 120.0, 240.0]
    assert [q.urgency for q in qs] == [0.2, 0.9, 0.4, 0.2, 0.6]
    assert [q.answer for q in qs] == ["A", "B", "B", "A", "C"]
    assert qs[0].text == 'Where can I find the "Welcome" mat?'
    assert qs[0].choices == ("By the door, on the left", "In Sam's room", "Under the 'good' rug", "On the porch")
    assert qs[1].choices == ("Yes", "No", PAD, PAD)
    assert qs[4].choices == ("Red", "Blue, with white stripes", "Green", PAD)
    assert all(q.category_inferred for q in qs)
    assert [q.category for q in qs[:3]] == ["location", "state", "counting"]
    assert len({q.id for q in qs}) == 5


def test_group_ids_stay_strings_as_written(tmp_path):
    base = yaml.safe_dump(_group("X"), sort_keys=False, width=60)
    # Unquoted ids, as some of the authors' files have them: 008 is no octal number, 010 is one in YAML 1.1.
    for gid in ("008", "010"):
        (tmp_path / f"G{gid}.yaml").write_text(base.replace("group_id: X", f"group_id: {gid}"))
    ids = [sc.id for sc in import_caeqs([tmp_path]).dataset.scenarios]
    assert ids == ["008", "010"]


def test_null_pose_is_an_error_naming_the_file_unless_allowed(tmp_path):
    bad = _write(tmp_path, "G008-00051.yaml", _group("008", pose=None))
    _write(tmp_path, "G000-00007.yaml", _group("000"))
    with pytest.raises(DatasetError) as exc:
        import_caeqs([tmp_path])
    assert len(exc.value.problems) == 1
    assert str(bad) in exc.value.problems[0].where and "init_x" in exc.value.problems[0].field
    result = import_caeqs([tmp_path], allow_missing_pose=True)
    assert [sc.id for sc in result.dataset.scenarios] == ["000", "008"]
    assert result.dataset.scenarios[1].init_pose == InitPose(x=0.0, y=0.0, yaw=0.0)
    assert len(result.notes) == 1 and str(bad) in result.notes[0]


def test_bad_files_list_every_problem_with_the_file(tmp_path):
    data = _group("001")
    data["questions_init"][0] = {"question": "Is the TV on? Yes or no.", "answer": "A", "urgency": 0.2}
    data["questions_init"][1]["answer"] = "E"
    data["questions_follow_up"][0]["urgency"] = 1.5
    one = _write(tmp_path, "one.yaml", data)
    two = _write(tmp_path, "two.yaml", _group("002"))
    dup = _write(tmp_path, "dup.yaml", _group("002"))
    broken = tmp_path / "broken.yaml"
    broken.write_text("group_id: '003'\nscene: [unclosed\n")
    with pytest.raises(DatasetError) as exc:
        import_caeqs([one, two, dup, broken])
    rows = [str(p) for p in exc.value.problems]
    assert any(str(one) in r and "questions_init[0]" in r and "inline choices" in r for r in rows)
    assert any(str(one) in r and "questions_init[1]" in r and "answer" in r for r in rows)
    assert any(str(one) in r and "questions_follow_up[0]" in r and "urgency" in r for r in rows)
    assert any(str(dup) in r and str(two) in r and "group_id" in r for r in rows)
    assert any(str(broken) in r and "malformed YAML at line" in r for r in rows)
    assert len(rows) == 5


def test_answer_on_a_padding_choice_is_reported_in_its_file(tmp_path):
    data = _group("004")
    data["questions_init"][1]["answer"] = "C"
    path = _write(tmp_path, "G004.yaml", data)
    with pytest.raises(DatasetError) as exc:
        import_caeqs([path])
    (p,) = exc.value.problems
    assert str(path) in p.where and p.field == "answer" and "dummy" in p.reason


def test_split_choices_keeps_the_padding_and_drops_only_the_final_stop():
    stem, choices = split_choices("Where is the printer? A) On the bar. B) Next to the TV C) (do not choose "
                                  "this option) D) On a desk, by the window.")
    assert stem == "Where is the printer?"
    assert choices == ("On the bar.", "Next to the TV", PAD, "On a desk, by the window")
    assert split_choices("Is the TV on? A) Yes B) No") is None


def test_schema_additions_are_optional_and_not_written_when_unset():
    q = Question(id="q", text="Is it on?", choices=("Yes", "No", PAD, PAD), answer="A", urgency=0.5,
                 arrival_s=0.0, category="state")
    plain = Scenario(id="s", scene=HabitatScene(hm3d="00001-abc"), max_steps=5, init_pose=InitPose(x=1, y=2),
                     questions=(q,))
    text = dump_dataset(Dataset(name="d", split="test", scenarios=(plain,)))
    assert "height" not in text and "category_inferred" not in text
    marked = plain.model_copy(update={"init_pose": InitPose(x=1, y=2, height=0.5),
                                      "questions": (q.model_copy(update={"category_inferred": True}),)})
    again = load_dataset(dump_dataset(Dataset(name="d", split="test", scenarios=(marked,))))
    assert again.scenarios[0].init_pose.height == 0.5 and again.scenarios[0].questions[0].category_inferred


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_cli_import_validate_and_run_say_what_happens(tmp_path):
    _write(tmp_path, "G000-00007.yaml", _group("000"))
    null = _write(tmp_path, "G008-00051.yaml", _group("008", pose=None))
    out = tmp_path / "caeqs.json"
    r = _cli("import-caeqs", str(tmp_path), "--out", str(out))
    assert r.returncode == 1 and str(null) in r.stderr and "Traceback" not in r.stderr and not out.exists()
    r = _cli("import-caeqs", str(tmp_path), "--out", str(out), "--allow-missing-pose")
    assert r.returncode == 0, r.stderr
    assert "Habitat" in r.stdout + r.stderr and str(null) in r.stderr
    assert json.loads(out.read_text())["scenarios"][1]["id"] == "008"
    assert _cli("validate", str(out)).returncode == 0
    r = _cli("run", "--dataset", str(out), "--method", "coneqsa", "--out", str(tmp_path / "run"))
    assert r.returncode == 1 and "Habitat environment" in r.stderr and "Traceback" not in r.stderr


# ------------------------------------------------------------------------------------------ Explore-EQA
_CHOICES = [
    ["Yes, under the bike", "No, it's not under anything", 'He said "maybe"', PAD],
    ["It's open", PAD, "It is half open", "It's closed"],
    ["In the kids' room", 'On the "big" sofa', "By the door, left side", "Nowhere"],
]


def _explore_csvs(folder: Path, *, with_second_pose: bool = True) -> tuple[Path, Path]:
    questions, poses = folder / "questions.csv", folder / "scene_init_poses.csv"
    with questions.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["scene", "floor", "question", "choices", "question_formatted", "answer", "label"])
        # The choices column is a Python list literal, as Explore-EQA wrote it (repr picks the quotes).
        w.writerow(["00001-abc", 0, "Is the mat under the bike, or not?", repr(_CHOICES[0]), "...", "B", "location"])
        w.writerow(["00001-abc", 0, "Is the front door open or closed?", repr(_CHOICES[1]), "...", "D", "count"])
        w.writerow(["00002-def", 1, "Where is my kid's bag?", repr(_CHOICES[2]), "...", "A", "state"])
    with poses.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["scene_floor", "init_x", "init_y", "init_z", "init_angle"])
        w.writerow(["00001-abc_0", 5.27, 0.09, 2.76, 0.78])
        if with_second_pose:
            w.writerow(["00002-def_1", 11.2, 2.89, 0.32, 1.80])
    return questions, poses


def test_explore_eqa_choices_survive_apostrophes_commas_and_quotes(tmp_path):
    questions, poses = _explore_csvs(tmp_path)
    ds = import_explore_eqa(questions, poses).dataset
    assert [sc.id for sc in ds.scenarios] == ["00001-abc_0", "00002-def_1"]
    got = [q.choices for sc in ds.scenarios for q in sc.questions]
    assert got == [tuple(c) for c in _CHOICES]
    first = ds.scenarios[0]
    assert first.scene == HabitatScene(hm3d="00001-abc", floor=0)
    assert first.init_pose == InitPose(x=5.27, y=2.76, yaw=0.78, height=0.09)
    assert [q.answer for q in first.questions] == ["B", "D"]
    assert all(q.urgency == 0.5 and q.arrival_s == 0.0 and q.category_inferred for q in first.questions)
    assert first.questions[0].meta["label"] == "location"
    assert load_dataset(dump_dataset(ds)) == ds


def test_explore_eqa_errors_name_the_file_and_row(tmp_path):
    questions, poses = _explore_csvs(tmp_path, with_second_pose=False)
    with pytest.raises(DatasetError) as exc:
        import_explore_eqa(questions, poses)
    (p,) = exc.value.problems
    assert str(poses) in p.where and "00002-def_1" in p.reason
    assert len(import_explore_eqa(questions, poses, allow_missing_pose=True).notes) == 1

    rows = list(csv.reader(questions.open(newline="")))
    rows[2][3] = "Yes, No"  # not a list
    rows[3][5] = "E"
    with questions.open("w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    with pytest.raises(DatasetError) as exc:
        import_explore_eqa(questions, poses, allow_missing_pose=True)
    found = {(p.where, p.field) for p in exc.value.problems}
    assert found == {(f"{questions} row 2", "choices"), (f"{questions} row 3", "answer")}


def test_parse_choices_reads_python_and_json_lists_only():
    assert parse_choices('["It\'s here", "No, none"]') == ("It's here", "No, none")
    assert parse_choices("['A', 'B']") == ("A", "B")
    assert parse_choices("A, B") is None and parse_choices("[1, 2]") is None
