"""Output folders of the real command line: refuse, resume, force; Ctrl-C then --resume; what is printed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rich.cells import cell_len

pytestmark = pytest.mark.slow  # every test runs the command line on benches in subprocesses

METHODS = "coneqsa,explore-eqa"
OUTPUTS = ("summary.json", "intervals.json", "questions.csv", "dataset.json", "manifest.json")


def coneqsa(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True,
                          timeout=600, env={**os.environ, **(env or {})})


def bench(dataset: Path, out: Path, *extra: str, env: dict[str, str] | None = None):
    return coneqsa("bench", "--dataset", str(dataset), "--methods", METHODS, "--out", str(out), *extra, env=env)


def words(text: str) -> str:
    """Text with its line wrapping undone (rich folds long lines at the console width)."""
    return " ".join(text.split())


def files_of(folder: Path) -> dict[str, bytes]:
    """Every result a run writes, by path: the summaries and each episode log."""
    out = {n: (folder / n).read_bytes() for n in OUTPUTS}
    for log in sorted((folder / "logs").glob("*/*.jsonl")):
        out[str(log.relative_to(folder))] = log.read_bytes()
    return out


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("data") / "three.json"
    r = coneqsa("-q", "generate", "--scenes", "3", "--seed", "0", "--out", str(path))
    assert r.returncode == 0, r.stderr
    return path


@pytest.fixture(scope="module")
def reference(data, tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    """One uninterrupted run, printed at 80 columns (COLUMNS is how rich learns a pipe's width)."""
    out = tmp_path_factory.mktemp("ref") / "bench"
    r = bench(data, out, "--workers", "2", env={"COLUMNS": "80"})
    assert r.returncode == 0, r.stderr
    return out, r


def test_bench_output_fits_80_columns(reference):
    _, r = reference
    lines = (r.stdout + r.stderr).splitlines()
    assert "Table I" in r.stdout and "explore-eqa" in r.stdout
    too_wide = [ln for ln in lines if cell_len(ln) > 80]
    assert not too_wide, too_wide


def test_manifest_records_the_run(reference):
    out, _ = reference
    m = json.loads((out / "manifest.json").read_text())
    assert list(m["methods"]) == METHODS.split(",")
    assert m["seed"] == 0 and m["dataset"]["scenarios"] == 3 and m["code_version"]
    assert len(list((out / "episodes").glob("*/*.json"))) == 6


def test_a_folder_with_results_is_refused_by_name_and_left_alone(reference, data):
    out, _ = reference
    before = files_of(out)
    r = bench(data, out)
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(out) in lines[0] and "--resume" in lines[0] and "--force" in lines[0]
    assert files_of(out) == before


def test_force_clears_previous_results_only(reference, data, tmp_path):
    out = tmp_path / "b"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    stale = out / "logs" / "wo-scope" / "test-000.jsonl"
    stale.parent.mkdir(parents=True)
    stale.write_text("{}\n")
    (out / "summary.json").write_text("{}")
    r = bench(data, out, "--force", "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert not stale.exists() and (out / "notes.txt").read_text() == "mine"
    assert files_of(out) == files_of(reference[0])


def default_sigint() -> None:
    """In the child before exec: Ctrl-C's default action, as a shell gives it, whatever this process inherited
    (a Python started with SIGINT ignored keeps ignoring it and never raises KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture(scope="module")
def longer(tmp_path_factory) -> tuple[Path, Path]:
    """Eight scenes (16 episodes) and their uninterrupted bench: enough work left after the first episode
    for a Ctrl-C to land mid-run even on a loaded machine."""
    folder = tmp_path_factory.mktemp("longer")
    path = folder / "eight.json"
    r = coneqsa("-q", "generate", "--scenes", "8", "--seed", "1", "--out", str(path))
    assert r.returncode == 0, r.stderr
    r = bench(path, folder / "bench", "--workers", "2")
    assert r.returncode == 0, r.stderr
    return path, folder / "bench"


@pytest.mark.serial
def test_sigint_keeps_finished_episodes_and_resume_is_byte_identical(longer, tmp_path):
    data, reference = longer
    out = tmp_path / "b"
    proc = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "bench", "--dataset", str(data), "--methods",
                             METHODS, "--workers", "2", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    deadline = time.monotonic() + 300
    while not list(out.glob("episodes/*/*.json")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    kept = list(out.glob("episodes/*/*.json"))
    assert 1 <= len(kept) < 16
    assert not (out / "summary.json").exists()  # no summary of a partial run
    r = bench(data, out, "--resume", "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} of 16 episodes already finished" in words(r.stderr)
    assert files_of(out) == files_of(reference)


def test_resume_reruns_only_episodes_that_do_not_match(reference, data, tmp_path):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(reference[0], out)
    record = out / "episodes" / "explore-eqa" / "test-001.json"
    rec = json.loads(record.read_text())
    rec["code_version"] = "0.0.0+other"  # as if written by other code: must be run again
    record.write_text(json.dumps(rec))
    untouched = out / "logs" / "coneqsa" / "test-000.jsonl"
    stamp = untouched.stat().st_mtime_ns
    r = bench(data, out, "--resume")
    assert r.returncode == 0, r.stderr
    assert "5 of 6 episodes already finished; 1 finished with other code" in words(r.stderr)
    assert json.loads(record.read_text())["code_version"] != "0.0.0+other"
    assert untouched.stat().st_mtime_ns == stamp
    assert files_of(out) == files_of(reference[0])


def test_resume_with_fewer_methods_removes_the_stale_ones(reference, data, tmp_path):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(reference[0], out)
    r = coneqsa("-q", "bench", "--dataset", str(data), "--methods", "coneqsa", "--out", str(out), "--resume")
    assert r.returncode == 0, r.stderr
    assert list(json.loads((out / "summary.json").read_text())) == ["coneqsa"]
    assert not list(out.glob("logs/explore-eqa/*")) and not list(out.glob("episodes/explore-eqa/*"))


@pytest.mark.parametrize("fmt", ["json", "csv", "markdown"])
def test_formats_for_scripts(reference, data, tmp_path, fmt):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(reference[0], out)  # finished: --resume runs nothing and prints the scores
    r = bench(data, out, "--resume", "--format", fmt)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    if fmt == "json":
        got = json.loads(r.stdout)
        assert list(got) == list(summary)
        assert got["coneqsa"]["acc"] == summary["coneqsa"]["acc"]
        assert len(got["coneqsa"]["ci95"]["acc"]) == 2
    elif fmt == "csv":
        lines = r.stdout.splitlines()
        assert lines[0].startswith("method,acc,acc_lo,acc_hi") and len(lines) == 3
        assert float(lines[1].split(",")[1]) == pytest.approx(summary["coneqsa"]["acc"], abs=1e-6)
    else:
        rows = r.stdout.splitlines()
        assert all(row.startswith("|") for row in rows) and len(rows) == 4


def test_calibration_is_printed_on_request_within_80_columns(reference, data, tmp_path):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(reference[0], out)
    plain = bench(data, out, "--resume", env={"COLUMNS": "80"})
    r = bench(data, out, "--resume", "--calibration", env={"COLUMNS": "80"})
    assert plain.returncode == 0 and r.returncode == 0, r.stderr
    assert "Calibration" not in plain.stdout and r.stdout.startswith(plain.stdout)  # the tables as before, then it
    extra = r.stdout[len(plain.stdout):]
    assert "ECE" in extra and "coneqsa" in extra and "explore-eqa" in extra
    assert not [ln for ln in extra.splitlines() if cell_len(ln) > 80]
    summary = json.loads((out / "summary.json").read_text())
    got = json.loads(bench(data, out, "--resume", "--format", "json", "--calibration").stdout)
    assert {m: got[m]["calibration"] for m in got} == {m: summary[m]["calibration"] for m in summary}


def test_quiet_and_debug_work_after_the_subcommand(reference, data, tmp_path):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(reference[0], out)
    r = bench(data, out, "--resume", "-q")
    assert r.returncode == 0 and r.stderr == "" and "Table I" in r.stdout
    r = coneqsa("validate", str(tmp_path / "nosuch.json"), "--debug")
    assert r.returncode == 1 and "Traceback" in r.stderr  # --debug was read after the subcommand


def test_workers_above_the_cores_are_capped_with_a_notice(reference, data, tmp_path):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(reference[0], out)
    r = bench(data, out, "--resume", "--workers", "4096")
    assert r.returncode == 0, r.stderr
    notes = [ln for ln in r.stderr.splitlines() if "--workers 4096" in ln]
    assert len(notes) == 1 and "core" in notes[0]


def test_run_prints_one_table(data, tmp_path):
    r = coneqsa("run", "--dataset", str(data), "--method", "coneqsa", "--out", str(tmp_path / "r"))
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("Method") == 1 and "Table II" not in r.stdout


def test_help_lists_every_split():
    from coneqsa.cli import SPLITS
    from coneqsa.dataset.generator import SPLITS as GENERATED

    assert SPLITS == GENERATED
    r = coneqsa("generate", "--help", env={"COLUMNS": "200"})
    assert all(s in r.stdout for s in GENERATED)


def test_show_refuses_a_dataset_whose_scenario_differs(reference, tmp_path):
    out, _ = reference
    other = tmp_path / "five.json"  # another seed: its test-000 is another scenario (any --scenes gives the same)
    assert coneqsa("-q", "generate", "--scenes", "5", "--seed", "1", "--out", str(other)).returncode == 0
    log = out / "logs" / "coneqsa" / "test-000.jsonl"
    r = coneqsa("show", str(log), "--out", str(tmp_path / "x.png"), "--dataset", str(other))
    assert r.returncode == 1 and not (tmp_path / "x.png").exists()
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "test-000" in lines[0] and str(other) in lines[0]
    header = json.loads(log.read_text().splitlines()[0])
    assert len(header["scenario_digest"]) == 16


def test_show_draws_cjk_and_emoji_question_text_without_warnings(reference, tmp_path):
    out, _ = reference
    lines = (out / "logs" / "coneqsa" / "test-000.jsonl").read_text().splitlines()
    events = [json.loads(ln) for ln in lines]
    for e in events:
        if e["type"] == "question_arrived":
            e["text"] = "炉子开着吗？ 🔥️ Is the stove on?"
    log = tmp_path / "logs" / "coneqsa" / "test-000.jsonl"
    log.parent.mkdir(parents=True)
    log.write_text("".join(json.dumps(e) + "\n" for e in events))
    cmd = [sys.executable, "-W", "error::UserWarning", "-m", "coneqsa.cli", "show", str(log), "--out",
           str(tmp_path / "x.png"), "--dataset", str(out / "dataset.json")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "Glyph" not in r.stderr and (tmp_path / "x.png").read_bytes()[:4] == b"\x89PNG"


def test_report_with_workers_writes_the_same_page(reference, tmp_path):
    out, _ = reference
    pages = []
    for workers in ("1", "2"):
        page = tmp_path / f"r{workers}.html"
        r = coneqsa("-q", "report", str(out), "--out", str(page), "--episodes", "coneqsa", "--max-scenarios", "2",
                    "--workers", workers)
        assert r.returncode == 0, r.stderr
        pages.append(page.read_bytes())
    assert pages[0] == pages[1] and pages[0].count(b'<figure class="episode"') == 2


def test_validate_warns_of_a_budget_far_above_the_scene(data, tmp_path):
    raw = json.loads(data.read_text())
    raw["scenarios"][1]["max_steps"] = 10**5  # the most a dataset may ask, far above any scene's budget
    path = tmp_path / "big.json"
    path.write_text(json.dumps(raw))
    r = coneqsa("validate", str(path))
    assert r.returncode == 0
    warned = [ln for ln in r.stderr.splitlines() if ln.startswith("warning:")]
    sid = raw["scenarios"][1]["id"]
    assert len(warned) == 1 and sid in warned[0] and raw["scenarios"][1]["questions"][0]["id"] in warned[0]
    assert "warning" not in coneqsa("validate", str(data)).stderr
