"""Datasets whose numbers or nesting no reader should trust (Infinity, 1e308, NaN, thousands of levels)
and YAML files that expand without end: each is refused through the command line with the file, the
scenario or question, the field and the reason, never an ``internal error`` or a traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from coneqsa.cli import main
from coneqsa.dataset.schema import MAX_ARRIVAL_S, MAX_STEPS

SAMPLE_YAML = """group_id: 001
scene: 00007-UQuchpekHRJ
floor: 0
init_x: -4.2
init_y: 1.5
init_z: 1.0
init_angle: -2.0
questions_init:
- question: Is the stove still on? A) Yes B) No C) (Do not choose this option) D) (Do not choose this option).
  answer: B
  urgency: 0.9
questions_follow_up: []
"""


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, list[str]]:
    """(exit code, stderr lines) of ``coneqsa -q ARGS`` run in this process."""
    with pytest.raises(SystemExit) as info:
        main(["-q", *args])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err, err
    return int(info.value.code or 0), err.strip().splitlines()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> dict:
    path = tmp_path_factory.mktemp("d") / "d.json"
    r = subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "generate", "--scenes", "1", "--out", str(path)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(path.read_text())


def _write(tmp_path: Path, data: dict | str, name: str = "bad.json") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))  # json writes NaN and Infinity
    return path


def _question(data: dict, **changes: object) -> dict:
    out = json.loads(json.dumps(data))
    out["scenarios"][0]["questions"][3].update(changes)
    return out


def _pose(data: dict, **changes: object) -> dict:
    out = json.loads(json.dumps(data))
    out["scenarios"][0]["init_pose"].update(changes)
    return out


CASES = [
    ("arrival Infinity", lambda d: _question(d, arrival_s=float("inf")), "question", "arrival_s", "finite"),
    ("arrival 1e308", lambda d: _question(d, arrival_s=1e308), "question", "arrival_s", f"{MAX_ARRIVAL_S:.0f}"),
    ("arrival a day and a second", lambda d: _question(d, arrival_s=MAX_ARRIVAL_S + 1), "question", "arrival_s",
     "a day"),
    ("urgency NaN", lambda d: _question(d, urgency=float("nan")), "question", "urgency", "finite"),
    ("pose NaN", lambda d: _pose(d, x=float("nan")), "scenario", "init_pose.x", "finite"),
    ("pose 1e308", lambda d: _pose(d, y=1e308), "scenario", "init_pose.y", "10000"),
    ("yaw -Infinity", lambda d: _pose(d, yaw=float("-inf")), "scenario", "init_pose.yaw", "finite"),
    ("steps 10^30", lambda d: {**d, "scenarios": [{**d["scenarios"][0], "max_steps": 10**30}]}, "scenario",
     "max_steps", str(MAX_STEPS)),
    ("meta 900 deep", lambda d: _question(d, meta=json.loads('{"a":' * 900 + "1" + "}" * 900)), "question",
     "meta.a.a", "levels deep"),
    ("meta NaN", lambda d: _question(d, meta={"x": [1, float("nan")]}), "question", "meta.x[1]", "finite"),
    ("room NaN", lambda d: _room(d, float("nan")), "scenario", "scene.rooms[0].rect[2]", "finite"),
    ("room 10 km", lambda d: _room(d, 10_000.0), "scenario", "scene.rooms", "200 m"),
]


def _room(data: dict, x1: float) -> dict:
    out = json.loads(json.dumps(data))
    out["scenarios"][0]["scene"]["rooms"][0]["rect"][2] = x1
    return out


@pytest.mark.parametrize(("make", "where", "field", "reason"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_validate_names_the_place_and_the_reason(capsys, tmp_path, dataset, make, where, field, reason):
    bad = _write(tmp_path, make(dataset))
    code, lines = cli(capsys, "validate", str(bad))
    sid, qid = dataset["scenarios"][0]["id"], dataset["scenarios"][0]["questions"][3]["id"]
    place = f"scenario {sid} question {qid}" if where == "question" else f"scenario {sid}"
    assert code == 1
    assert lines == [lines[0], f"{bad}: 1 problem(s)"], lines
    assert lines[0].startswith(f"{place}: {field}") and reason in lines[0], lines[0]


@pytest.mark.parametrize("case", [CASES[0], CASES[4], CASES[8]], ids=["arrival", "pose", "meta"])
def test_run_refuses_the_dataset_before_any_episode(capsys, tmp_path, dataset, case):
    bad = _write(tmp_path, case[1](dataset))
    code, lines = cli(capsys, "run", "--dataset", str(bad), "--method", "coneqsa", "--out", str(tmp_path / "o"))
    assert code == 1
    assert lines[0] == f"invalid CAEQs dataset ({bad})" and len(lines) == 2, lines
    assert case[3] in lines[1] and case[4] in lines[1]
    assert not (tmp_path / "o").exists()


def test_json_nested_thousands_deep_is_a_problem_of_the_file(capsys, tmp_path):
    text = '{"format": "caeqs", "version": 1, "name": "x", "split": "test", "scenarios": [' + "[" * 5000
    bad = _write(tmp_path, text + "]" * 5000 + "]}")
    code, lines = cli(capsys, "validate", str(bad))
    assert code == 1
    assert lines[0].startswith(f"{bad}: (file): nested too deeply") and "line 1 column" in lines[0], lines


def _yaml(tmp_path: Path, text: str, name: str = "G001.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_plain_yaml_file_still_imports(capsys, tmp_path):
    code, _ = cli(capsys, "import-caeqs", str(_yaml(tmp_path, SAMPLE_YAML)), "--out", str(tmp_path / "o.json"))
    assert code == 0 and (tmp_path / "o.json").is_file()


def test_a_yaml_alias_bomb_is_refused_at_once(tmp_path):
    """The 'billion laughs': under 500 bytes, 10^8 values once expanded. In a child process, so that a
    regression fails on the timeout instead of hanging the suite."""
    levels = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for prev, cur in zip("abcdefg", "bcdefgh", strict=True):
        levels.append(f"{cur}: &{cur} [{', '.join([f'*{prev}'] * 9)}]")
    path = _yaml(tmp_path, SAMPLE_YAML.replace("questions_follow_up: []\n",
                                               "\n".join(levels) + "\nquestions_follow_up: *h\n"))
    assert len(path.read_bytes()) < 1000
    r = subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "import-caeqs", str(path), "--out",
                        str(tmp_path / "o.json")], capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr
    assert lines[1].startswith(f"  - {path}: (file): its aliases expand it to") and "100,000" in lines[1], lines
    assert not (tmp_path / "o.json").exists()


@pytest.mark.parametrize(("text", "reason"), [
    ("group_id: 1\nq: &a [1, *a]\n", "refers to the value that holds it"),
    ("group_id: 1\nq: " + "[" * 20000 + "]" * 20000 + "\n", "nested too deeply"),
    ("group_id: 1\n" + "#" * 1_000_001 + "\n", "larger than 1,000,000 bytes"),
], ids=["self-reference", "deep", "big"])
def test_other_yaml_files_without_end_are_refused(capsys, tmp_path, text, reason):
    path = _yaml(tmp_path, text)
    code, lines = cli(capsys, "import-caeqs", str(path), "--out", str(tmp_path / "o.json"))
    assert code == 1
    assert lines[1].startswith(f"  - {path}: (file): ") and reason in lines[1], lines


@pytest.mark.parametrize(("change", "field", "reason"), [
    (("init_x: -4.2", "init_x: 20000.0"), "init_x", "10000"),
    (("init_z: 1.0", "init_z: .inf"), "init_z", "finite"),
    (("init_angle: -2.0", "init_angle: .nan"), "init_angle", "finite"),
], ids=["far", "inf", "nan"])
def test_a_yaml_pose_out_of_bounds_names_its_field(capsys, tmp_path, change, field, reason):
    path = _yaml(tmp_path, SAMPLE_YAML.replace(*change))
    code, lines = cli(capsys, "import-caeqs", str(path), "--out", str(tmp_path / "o.json"))
    assert code == 1
    assert lines[1].startswith(f"  - {path}: {field}: ") and reason in lines[1], lines


def test_follow_ups_past_a_day_are_refused(capsys, tmp_path):
    item = SAMPLE_YAML.split("questions_init:\n")[1].split("questions_follow_up")[0]
    path = _yaml(tmp_path, SAMPLE_YAML.replace("questions_follow_up: []", "questions_follow_up:\n" + item * 2))
    code, lines = cli(capsys, "import-caeqs", str(path), "--interval", "50000", "--out", str(tmp_path / "o.json"))
    assert code == 1
    assert lines[1].startswith(f"  - {path} questions_follow_up[1]: arrival_s: ") and "a day" in lines[1], lines


def _explore(tmp_path: Path, pose: str) -> tuple[Path, Path]:
    questions, poses = tmp_path / "questions.csv", tmp_path / "scene_init_poses.csv"
    choices = "\"['Yes', 'No', '(Do not choose this option)', '(Do not choose this option)']\""
    questions.write_text("scene,floor,question,choices,answer\n" + "".join(
        f"00007-UQuchpekHRJ,0,Is the stove on {k}?,{choices},A\n" for k in range(3)))
    poses.write_text(f"scene_floor,init_x,init_y,init_z,init_angle\n00007-UQuchpekHRJ_0,{pose}\n")
    return questions, poses


@pytest.mark.parametrize(("pose", "field", "reason"), [
    ("nan,1.5,1.0,0.0", "init_x, init_y, init_z, init_angle", "finite"),
    ("1.0,1.5,1.0,inf", "init_x, init_y, init_z, init_angle", "finite"),
    ("1e308,1.5,1.0,0.0", "init_x, init_y, init_z", "10000"),
], ids=["nan", "inf", "far"])
def test_an_explore_eqa_pose_out_of_bounds_names_its_row(capsys, tmp_path, pose, field, reason):
    questions, poses = _explore(tmp_path, pose)
    code, lines = cli(capsys, "import-explore-eqa", str(questions), str(poses), "--out", str(tmp_path / "o.json"))
    assert code == 1
    assert lines[1].startswith(f"  - {poses} row 1: {field}: ") and reason in lines[1], lines


def test_explore_eqa_questions_past_a_day_are_refused(capsys, tmp_path):
    questions, poses = _explore(tmp_path, "1.0,1.5,1.0,0.0")
    code, lines = cli(capsys, "import-explore-eqa", str(questions), str(poses), "--interval", "50000",
                      "--out", str(tmp_path / "o.json"))
    assert code == 1
    assert "question 00007-UQuchpekHRJ_0-q3: arrival_s: " in lines[1] and "a day" in lines[1], lines
