"""The command line as a user runs it: generate, validate, scene, run, bench; errors as readable lines."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from coneqsa.methods import METHODS, TABLE_I, TABLE_II

pytestmark = pytest.mark.slow  # every test runs the command line in a subprocess, some on benches


def coneqsa(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("data") / "caeqs_small.json"
    r = coneqsa("--quiet", "generate", "--split", "test", "--scenes", "3", "--seed", "0", "--out", str(path))
    assert r.returncode == 0, r.stderr
    return path


def test_generate_then_validate_exits_zero(small_dataset):
    r = coneqsa("validate", str(small_dataset))
    assert r.returncode == 0 and "valid" in r.stdout


def test_generate_is_byte_identical_for_a_seed(tmp_path, small_dataset):
    again = tmp_path / "again.json"
    other = tmp_path / "other.json"
    assert coneqsa("-q", "generate", "--scenes", "3", "--seed", "0", "--out", str(again)).returncode == 0
    assert coneqsa("-q", "generate", "--scenes", "3", "--seed", "1", "--out", str(other)).returncode == 0
    assert again.read_bytes() == small_dataset.read_bytes()
    assert other.read_bytes() != small_dataset.read_bytes()


def test_validate_lists_every_problem_and_exits_one(tmp_path, small_dataset):
    data = json.loads(small_dataset.read_text())
    q = data["scenarios"][0]["questions"][0]
    q["answer"] = "E"
    q["urgency"] = 1.5
    data["scenarios"][1]["questions"][2]["choices"] = ["Yes", "No"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    r = coneqsa("validate", str(bad))
    assert r.returncode == 1
    sid, qid = data["scenarios"][0]["id"], q["id"]
    lines = r.stderr.splitlines()
    assert any(sid in ln and qid in ln and "answer" in ln for ln in lines)
    assert any(qid in ln and "urgency" in ln for ln in lines)
    assert any(data["scenarios"][1]["id"] in ln and "choices" in ln for ln in lines)
    assert "Traceback" not in r.stderr


def test_validate_not_json_is_one_readable_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    r = coneqsa("validate", str(bad))
    assert r.returncode == 1 and "JSON" in r.stderr and "Traceback" not in r.stderr


def test_scene_command_writes_a_png(tmp_path):
    out = tmp_path / "scene.png"
    spec = tmp_path / "scene.json"
    r = coneqsa("-q", "scene", "--seed", "4", "--out", str(out), "--save-spec", str(spec))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = tmp_path / "again.png"
    assert coneqsa("-q", "scene", "--spec", str(spec), "--out", str(again)).returncode == 0


def test_unknown_method_is_one_line_listing_the_known(small_dataset, tmp_path):
    r = coneqsa("run", "--dataset", str(small_dataset), "--method", "magic", "--out", str(tmp_path / "o"))
    assert r.returncode == 1
    assert "unknown method 'magic'" in r.stderr and "coneqsa" in r.stderr and "Traceback" not in r.stderr


def test_bench_twice_gives_identical_summary_and_workers_do_not_matter(small_dataset, tmp_path):
    outs = []
    for n, workers in enumerate(("1", "2")):  # twice, on 1 worker and on 2: the same bytes
        out = tmp_path / f"b{n}"
        r = coneqsa("-q", "bench", "--dataset", str(small_dataset), "--workers", workers, "--out", str(out))
        assert r.returncode == 0, r.stderr
        outs.append(out)
    first = (outs[0] / "summary.json").read_bytes()
    assert all((o / "summary.json").read_bytes() == first for o in outs[1:])
    summary = json.loads(first)
    assert list(summary) == list(METHODS)  # "all" is the built-in methods, whatever plugins are installed
    for row in summary.values():
        assert set(row) == {"acc", "dar", "dar_on_arrival", "ns", "nuwl", "nuwl_printed", "nuwl_exact", "n_questions",
                            "calls_per_step", "calibration"}
        assert row["dar_on_arrival"] <= row["dar"]
        assert row["n_questions"] == 15
        calls = row["calls_per_step"]
        assert calls["calls"] > 0 and calls["assess:stopping"] > 0
    assert summary["explore-eqa"]["dar"] == 0.0 and summary["memory-eqa"]["dar"] == 0.0
    with (outs[0] / "questions.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 15 * len(summary)
    text = r.stdout
    assert "Table I" in text and "Table II" in text
    for name in (*TABLE_I, *TABLE_II):
        assert name in text
    logs = sorted((outs[0] / "logs" / "coneqsa").glob("*.jsonl"))
    assert len(logs) == 3


def test_run_writes_logs_and_results(small_dataset, tmp_path):
    out = tmp_path / "run"
    r = coneqsa("-q", "run", "--dataset", str(small_dataset), "--method", "explore-eqa", "--out", str(out))
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["explore-eqa"] and summary["explore-eqa"]["n_questions"] == 15
    from coneqsa.metrics import results_from_log_file

    for log in (out / "logs" / "explore-eqa").glob("*.jsonl"):
        assert len(results_from_log_file(log)) == 5


def test_perception_profile_changes_the_run_and_a_bad_one_is_one_line(small_dataset, tmp_path):
    sums = {}
    for profile in ("clean", "perfect"):
        out = tmp_path / profile
        r = coneqsa("-q", "bench", "--dataset", str(small_dataset), "--methods", "coneqsa,blind,oracle",
                    "--perception", profile, "--out", str(out))
        assert r.returncode == 0, r.stderr
        sums[profile] = json.loads((out / "summary.json").read_text())
        assert "Floors" in r.stdout and "chance" in r.stdout
    assert sums["clean"]["coneqsa"] != sums["perfect"]["coneqsa"]
    # the oracle always sees perfectly and the blind floor never sees, whatever the run's profile
    assert sums["clean"]["oracle"] == sums["perfect"]["oracle"]
    assert sums["clean"]["blind"] == sums["perfect"]["blind"]
    r = coneqsa("bench", "--dataset", str(small_dataset), "--methods", "coneqsa", "--perception", "fuzzy",
                "--out", str(tmp_path / "bad"))
    assert r.returncode == 2  # a usage error, found before any work
    assert "fuzzy" in r.stderr and "realistic" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_tune_writes_its_winner_as_a_method_file_that_run_and_bench_take(tmp_path, small_dataset):
    best = tmp_path / "best.toml"
    r = coneqsa("-q", "tune", "--split", "val", "--scenes", "1", "--cost", "--write-method", str(best))
    assert r.returncode == 0, r.stderr
    chosen = float(r.stdout.split("best cost weight w_c = ")[1].split()[0])
    text = best.read_text()
    assert 'name = "coneqsa-tuned"' in text and f"w_c = {chosen}" in text
    ran = coneqsa("-q", "run", "--dataset", str(small_dataset), "--method", str(best), "--out", str(tmp_path / "o"))
    assert ran.returncode == 0, ran.stderr
    assert (tmp_path / "o" / "logs" / "coneqsa-tuned").is_dir()
    bad = coneqsa("tune", "--split", "val", "--scenes", "1", "--write-method", str(tmp_path / "best.json"))
    assert bad.returncode == 1 and "a method file ends in .toml" in bad.stderr


def test_a_hand_edited_method_file_runs_and_differs_from_the_built_in(tmp_path, small_dataset):
    shown = coneqsa("methods", "show", "coneqsa", "--toml")
    assert shown.returncode == 0
    edited = (shown.stdout.replace('name = "coneqsa"', 'name = "mine"').replace("tau_stop = 0.8", "tau_stop = 0.7")
              .replace("w_u = 1.0", "w_u = 3.0"))
    mine = tmp_path / "mine.toml"
    mine.write_text(edited)
    r = coneqsa("-q", "bench", "--dataset", str(small_dataset), "--methods", f"coneqsa,{mine}", "--out",
                str(tmp_path / "b"))
    assert r.returncode == 0, r.stderr
    assert set(json.loads((tmp_path / "b" / "summary.json").read_text())) >= {"coneqsa", "mine"}
    runs = tmp_path / "b" / "logs"
    logs = {p.name: p.read_bytes() for p in (runs / "mine").glob("*.jsonl")}
    base = {p.name: p.read_bytes().replace(b"/coneqsa#", b"/mine#").replace(b'/coneqsa"', b'/mine"')
            .replace(b'"method":"coneqsa"', b'"method":"mine"') for p in (runs / "coneqsa").glob("*.jsonl")}
    assert logs.keys() == base.keys() and any(logs[k] != base[k] for k in logs)  # the edits changed what it did
    stops = [json.loads(line) for f in (runs / "mine").glob("*.jsonl")
             for line in f.read_text().splitlines() if '"stop_checked"' in line]
    assert any(">= 0.7)" in s["reason"] for s in stops if s["stop"])  # stopped by the edited threshold
