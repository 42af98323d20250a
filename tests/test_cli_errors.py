"""Every command with bad paths and bad options: exit code != 0, one line on stderr naming what is wrong, no
traceback, and nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

# (arguments, a word the one line must contain); {d} a valid 3-scene dataset, {b} a finished bench folder,
# {f} a plain file, {dir} an empty folder, {new} a path that does not exist yet.
CASES: list[tuple[str, str]] = [
    ("generate --out {dir}", "--out"),
    ("generate --out {f}/x.json", "--out"),
    ("generate --out {new}/x.json --split nosuch", "--split"),
    ("generate --out {new}/x.json --seed -1", "--seed"),
    ("generate --out {new}/x.json --scenes 0", "--scenes"),
    ("generate --out {new}/x.json --scenes 100000", "--scenes"),
    ("generate", "--out"),
    ("validate {new}/nosuch.json", "nosuch.json"),
    ("validate {dir}", "folder"),
    ("scene --out {new}/x.txt", "--out"),
    ("scene --out {new}/x.png --spec {new}/nosuch.json", "--spec"),
    ("scene --out {new}/x.png --seed -1", "--seed"),
    ("scene --out {f}/x.png", "--out"),
    ("scene --out {new}/x.png --save-spec {dir}", "--save-spec"),
    ("run --dataset {new}/nosuch.json --method coneqsa --out {new}/o", "--dataset"),
    ("run --dataset {d} --method magic --out {new}/o", "magic"),
    ("run --dataset {d} --method , --out {new}/o", "--method"),
    ("run --dataset {d} --method coneqsa --out {f}", "--out"),
    ("run --dataset {d} --method coneqsa --out {new}/o --workers 0", "--workers"),
    ("run --dataset {d} --method coneqsa --out {new}/o --format xml", "--format"),
    ("run --dataset {d} --method coneqsa --out {b}", "--resume"),
    ("bench --methods , --out {new}/o", "--methods"),
    ("bench --methods magic --out {new}/o", "magic"),
    ("bench --dataset {d} --out {f}", "--out"),
    ("bench --dataset {d} --out {f}/sub", "--out"),
    ("bench --dataset {dir} --out {new}/o", "--dataset"),
    ("bench --dataset {d} --out {new}/o --seed -3", "--seed"),
    ("bench --scenes 0 --out {new}/o", "--scenes"),
    ("bench --dataset {d} --out {b} --resume --force", "--force"),
    ("bench --dataset {d} --bogus", "--bogus"),
    ("tune --split test", "--split"),
    ("tune --split nosuch", "--split"),
    ("tune --scenes 0", "--scenes"),
    ("methods --bogus", "--bogus"),
    ("show {new}/nosuch.jsonl --out {new}/x.png", "nosuch.jsonl"),
    ("show {b}/logs/coneqsa/test-000.jsonl --out {new}/x.txt", "--out"),
    ("show {b}/logs/coneqsa/test-000.jsonl --animate --out {new}/x.png", "--out"),
    ("show {b}/logs/coneqsa/test-000.jsonl --out {new}/x.png --dataset {new}/nosuch.json", "--dataset"),
    ("show {b}/logs/coneqsa/test-000.jsonl --out {dir}", "--out"),
    ("report {new}/nosuch", "nosuch"),
    ("report {f}", "folder"),
    ("report {dir}", "summary.json"),
    ("report {b} --episodes nosuch", "--episodes"),
    ("report {b} --out {dir}", "--out"),
    ("report {b} --out {f}/r.html", "--out"),
    ("report {b} --max-scenarios -1", "--max-scenarios"),
    ("report {b} --workers 0", "--workers"),
    ("nosuch", "nosuch"),
]


def coneqsa(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def places(tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("places")
    d = root / "d.json"
    assert coneqsa("-q", "generate", "--scenes", "1", "--out", str(d)).returncode == 0
    b = root / "b"
    r = coneqsa("-q", "run", "--dataset", str(d), "--method", "coneqsa", "--out", str(b))
    assert r.returncode == 0, r.stderr
    (root / "f").write_text("a file")
    (root / "dir").mkdir()
    return {"d": str(d), "b": str(b), "f": str(root / "f"), "dir": str(root / "dir"), "new": str(root / "new")}


def _snapshot(root: Path) -> dict[str, int]:
    return {str(p): p.stat().st_size for p in root.rglob("*")}


#: The cases the fast suite runs (one subprocess each, about a second): a bad option value, an unknown method,
#: a folder that is no bench output, an unknown command. ``--full`` runs every case.
FAST: frozenset[str] = frozenset({"generate --out {new}/x.json --split nosuch", "bench --methods magic --out {new}/o",
                                  "report {dir}", "nosuch"})


@pytest.mark.parametrize(("args", "word"), [pytest.param(a, w, marks=() if a in FAST else pytest.mark.slow)
                                            for a, w in CASES], ids=[c[0].split()[0] + ":" + c[1] for c in CASES])
def test_bad_input_is_one_line_without_traceback(places, args, word):
    root = Path(places["f"]).parent
    before = _snapshot(root)
    r = coneqsa(*args.format(**places).split())
    lines = r.stderr.strip().splitlines()
    assert r.returncode != 0
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert word in lines[0], lines[0]
    assert _snapshot(root) == before  # checked before any work: nothing written or created
