"""A full disk (or a read-only one, or no permission) while a command writes what the user asked for: one
line naming the file and the system's reason, exit 1, no traceback, and no half-written file left.

The disk is made full by opening /dev/full (where every write fails with ENOSPC) instead of the files
under a chosen folder, in this process: the kernel's own error, raised where the real one would be."""

from __future__ import annotations

import builtins
import errno
import io
import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from fnmatch import fnmatch
from pathlib import Path

import pytest

from coneqsa.cli import main
from coneqsa.errors import OutputError, writing

FULL = Path("/dev/full")
pytestmark = [pytest.mark.skipif(not FULL.exists(), reason="needs /dev/full (Linux)"),
              pytest.mark.slow]  # commands on small benches and datasets, to a full disk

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


def _disk(monkeypatch: pytest.MonkeyPatch, folder: Path, fail: Callable[[str], object], pattern: str = "*") -> None:
    """Opening for writing a file under ``folder`` whose name matches ``pattern`` calls ``fail(path)``
    (which opens something else or raises); everything else opens as usual."""
    real = builtins.open

    def opener(file, mode="r", *args, **kwargs):
        if isinstance(file, str | Path) and any(c in mode for c in "wax+"):
            path = Path(file).absolute()
            if path.is_relative_to(folder) and fnmatch(path.name, pattern):
                return fail(str(path)) or real(FULL, mode, *args, **kwargs)
        return real(file, mode, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", opener)
    monkeypatch.setattr(io, "open", opener)


def full_disk(monkeypatch: pytest.MonkeyPatch, folder: Path, pattern: str = "*") -> None:
    _disk(monkeypatch, folder, lambda _path: None, pattern)


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, list[str]]:
    with pytest.raises(SystemExit) as info:
        main(["-q", *args])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err, err
    return int(info.value.code or 0), err.strip().splitlines()


def _no_temporaries(folder: Path) -> None:
    assert not [p for p in folder.rglob(".tmp-*") if p.is_file()], list(folder.rglob(".tmp-*"))


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished one-scene run (its dataset beside it), for the commands that read one."""
    root = tmp_path_factory.mktemp("done")
    for args in (["generate", "--scenes", "1", "--out", str(root / "d.json")],
                 ["run", "--dataset", str(root / "d.json"), "--method", "coneqsa", "--out", str(root / "run")]):
        r = subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", *args], capture_output=True, text=True,
                           timeout=600)
        assert r.returncode == 0, r.stderr
    return root


def test_writing_names_the_path_and_keeps_the_errno(tmp_path):
    with pytest.raises(OutputError) as info, writing(tmp_path / "x.json"), FULL.open("w") as fh:
        fh.write("x" * 100_000)
    assert str(info.value) == f"cannot write {tmp_path / 'x.json'}: No space left on device"
    assert isinstance(info.value, OSError) and info.value.errno == errno.ENOSPC


def test_generate_on_a_full_disk(capsys, monkeypatch, tmp_path):
    out = tmp_path / "full" / "d.json"
    full_disk(monkeypatch, tmp_path / "full")
    code, lines = cli(capsys, "generate", "--scenes", "1", "--out", str(out))
    assert code == 1 and lines == [f"error: cannot write {out}: No space left on device"]
    assert not out.exists()
    _no_temporaries(tmp_path)


def test_import_caeqs_on_a_full_disk(capsys, monkeypatch, tmp_path):
    (tmp_path / "G001.yaml").write_text(SAMPLE_YAML)
    out = tmp_path / "full" / "o.json"
    full_disk(monkeypatch, tmp_path / "full")
    code, lines = cli(capsys, "import-caeqs", str(tmp_path / "G001.yaml"), "--out", str(out))
    assert code == 1 and lines == [f"error: cannot write {out}: No space left on device"]


def test_scene_figure_on_a_full_disk(capsys, monkeypatch, tmp_path):
    out = tmp_path / "full" / "scene.png"
    full_disk(monkeypatch, tmp_path / "full")
    code, lines = cli(capsys, "scene", "--seed", "1", "--out", str(out))
    assert code == 1 and lines == [f"error: cannot write {out}: No space left on device"]


@pytest.mark.parametrize("pattern", ["*manifest.json", "*.jsonl", "*summary.json"])
def test_run_folder_on_a_full_disk(capsys, monkeypatch, tmp_path, finished, pattern):
    """The disk fills at the start (the manifest), at the first episode's log, or at the summaries."""
    out = tmp_path / "run"
    full_disk(monkeypatch, out, pattern)
    code, lines = cli(capsys, "run", "--dataset", str(finished / "d.json"), "--method", "coneqsa", "--out", str(out))
    assert code == 1 and len(lines) == 1, lines
    assert lines[0].startswith(f"error: cannot write {out}/") and lines[0].endswith(": No space left on device")
    assert fnmatch(lines[0].split(": ")[1].rsplit("/", 1)[1], pattern), lines
    _no_temporaries(out)


def test_show_and_report_on_a_full_disk(capsys, monkeypatch, tmp_path, finished):
    full_disk(monkeypatch, tmp_path / "full")
    log = finished / "run" / "logs" / "coneqsa" / "test-000.jsonl"
    figure = tmp_path / "full" / "episode.png"
    code, lines = cli(capsys, "show", str(log), "--out", str(figure))
    assert code == 1 and lines == [f"error: cannot write {figure}: No space left on device"]
    bench = tmp_path / "bench"
    shutil.copytree(finished / "run", bench)
    report = tmp_path / "full" / "report.html"
    code, lines = cli(capsys, "report", str(bench), "--episodes", "none", "--out", str(report))
    assert code == 1 and lines == [f"error: cannot write {report}: No space left on device"]
    _no_temporaries(tmp_path)


@pytest.mark.parametrize(("code_", "reason"), [(errno.EROFS, "Read-only file system"),
                                               (errno.EACCES, "Permission denied")])
def test_a_read_only_or_forbidden_folder_names_the_file(capsys, monkeypatch, tmp_path, finished, code_, reason):
    out = tmp_path / "run"

    def refuse(path: str) -> None:
        raise OSError(code_, reason, path)

    _disk(monkeypatch, out, refuse, "*.jsonl")
    code, lines = cli(capsys, "run", "--dataset", str(finished / "d.json"), "--method", "coneqsa", "--out", str(out))
    log = out / "logs" / "coneqsa" / "test-000.jsonl"
    assert code == 1 and lines == [f"error: cannot write {log}: {reason}"], lines
    records = list((out / "episodes").rglob("*.json")) if (out / "episodes").exists() else []
    assert records == []  # no record of an episode whose log was not written
    assert json.loads((out / "manifest.json").read_text())["dataset"]["scenarios"] == 1


def test_the_error_crosses_processes_whole():
    """A worker (the reply cache writes in one) sends it back to the process that reports it."""
    import pickle

    err = pickle.loads(pickle.dumps(OutputError("/x/y.json", "No space left on device", errno.ENOSPC)))
    assert str(err) == "cannot write /x/y.json: No space left on device" and err.errno == errno.ENOSPC
