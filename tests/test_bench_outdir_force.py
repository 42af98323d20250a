"""``--force`` moves the previous run's folders aside at once and removes them in the background; nothing of
them survives ``finish``, and what an interrupted run left aside is removed by the next ``begin``."""

from __future__ import annotations

from pathlib import Path

import pytest

from coneqsa.bench.outdir import OutputFolder
from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method


@pytest.fixture(scope="module")
def one():
    return generate_dataset("test", n_scenes=1, seed=0)


def _old_run(out: Path) -> None:
    for sub in ("logs/coneqsa", "episodes/coneqsa"):
        (out / sub).mkdir(parents=True)
        for i in range(50):
            (out / sub / f"old-{i}.json").write_text("{}")
    (out / "summary.json").write_text("{}")
    (out / "paired.json").write_text("{}")
    (out / "notes.txt").write_text("mine")  # not an output: kept


@pytest.mark.parametrize("rm", [True, False])
def test_force_clears_the_previous_run_and_keeps_other_files(one, tmp_path, monkeypatch, rm):
    if not rm:  # no ``rm`` program: a thread removes them
        monkeypatch.setattr("coneqsa.bench.outdir.shutil.which", lambda name: None)
    out = tmp_path / "b"
    _old_run(out)
    folder = OutputFolder.open(out, resume=False, force=True)
    assert folder.begin(one, [method("explore-eqa")], 0) == {}
    assert not (out / "logs").exists() and not (out / "episodes").exists() and not (out / "summary.json").exists()
    folder.finish()
    assert sorted(p.name for p in out.iterdir()) == ["dataset.json", "manifest.json", "notes.txt"]


def test_what_an_interrupted_run_left_aside_is_removed_next_time(one, tmp_path):
    out = tmp_path / "b"
    left = out / ".tmp-removing-x1" / "logs" / "coneqsa"
    left.mkdir(parents=True)
    (left / "a.jsonl").write_text("")
    (out / "logs").mkdir()
    (out / "logs" / ".tmp-a.jsonl").write_text("half")
    folder = OutputFolder.open(out, resume=False, force=True)
    folder.begin(one, [method("explore-eqa")], 0)
    folder.finish()
    assert sorted(p.name for p in out.iterdir()) == ["dataset.json", "manifest.json"]


def test_force_again_while_the_last_removal_may_still_run(one, tmp_path):
    out = tmp_path / "b"
    _old_run(out)
    folders = []
    for _ in range(3):
        folder = OutputFolder.open(out, resume=False, force=True)
        folder.begin(one, [method("explore-eqa")], 0)
        (out / "logs" / "coneqsa").mkdir(parents=True)  # this run's logs, moved aside by the next one
        folders.append(folder)
    for folder in folders:
        folder.finish()
    assert not list(out.glob(".tmp-*"))
    assert sorted(p.name for p in out.iterdir()) == ["dataset.json", "logs", "manifest.json", "notes.txt"]


def test_a_resumed_run_drops_the_old_paired_differences_until_it_writes_its_own(one, tmp_path):
    out = tmp_path / "b"
    first = OutputFolder.open(out, resume=False, force=False)
    first.begin(one, [method("explore-eqa")], 0)
    (out / "paired.json").write_text('{"stale": {}}')
    again = OutputFolder.open(out, resume=True, force=False)
    again.begin(one, [method("explore-eqa")], 0)
    assert not (out / "paired.json").exists()
