"""The bench manifest records the vocabulary in use, and ``--resume`` refuses a run whose vocabulary
changed (its houses and questions would not be the ones the finished episodes answered)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from coneqsa.bench.outdir import MANIFEST, OutputFolder, OutputFolderError, vocabulary_record
from coneqsa.catalog import builtin_vocabulary, load_vocabulary

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "vocabulary" / "defibrillator.toml"


def _held(tmp_path: Path, vocab) -> Path:
    out = tmp_path / "out"
    (out / "episodes").mkdir(parents=True)
    (out / MANIFEST).write_text(json.dumps({"vocabulary": vocabulary_record(vocab)}))
    return out


def test_resume_with_another_vocabulary_is_refused_in_one_line(tmp_path):
    out = _held(tmp_path, builtin_vocabulary())
    folder = OutputFolder.open(out, resume=True, force=False)
    with pytest.raises(OutputFolderError) as info:
        folder.begin(None, [], 0, vocabulary=load_vocabulary(EXAMPLE))  # refused before anything is read
    text = str(info.value)
    assert "\n" not in text and "cannot resume" in text and "vocabulary" in text and str(EXAMPLE) in text


def test_resume_with_the_same_vocabulary_passes_the_check(tmp_path):
    vocab = load_vocabulary(EXAMPLE)
    out = _held(tmp_path, vocab)
    OutputFolder.open(out, resume=True, force=False)._check_vocabulary(load_vocabulary(EXAMPLE))
    with pytest.raises(OutputFolderError, match="cannot resume"):
        OutputFolder.open(out, resume=True, force=False)._check_vocabulary(builtin_vocabulary())


@pytest.mark.slow  # two benches in subprocesses
def test_bench_records_the_vocabulary_and_resume_refuses_a_changed_one(tmp_path):
    out = tmp_path / "run"

    def bench(*extra: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "coneqsa.cli", "bench", "--methods", "blind", "--scenes", "1",
                               "--out", str(out), *extra], capture_output=True, text=True, timeout=600)

    r = bench()
    assert r.returncode == 0, r.stderr
    record = json.loads((out / MANIFEST).read_text())["vocabulary"]
    assert record["digest"] == builtin_vocabulary().digest and record["user_categories"] == []
    r = bench("--resume", "--vocabulary", str(EXAMPLE))
    assert r.returncode != 0
    said = " ".join((r.stdout + r.stderr).split())
    assert "cannot resume" in said and "vocabulary" in said
