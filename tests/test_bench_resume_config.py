"""``--resume`` keeps finished episodes only when ``--config`` is the same: an episode run with other
models (or with none) is run again. The manifest records the config's digest, never a key."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("openai")

from coneqsa.reasoning.openai.testing import SymbolicServer

pytestmark = pytest.mark.slow  # benches resumed in subprocesses

SECRET = "sk-resume-SECRET-42"


def _bench(out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", "bench", "--methods", "coneqsa", "--scenes", "1",
                           "--out", str(out), *extra], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "CONEQSA_RESUME_KEY": SECRET})


def _said(r: subprocess.CompletedProcess[str]) -> str:
    return " ".join((r.stdout + r.stderr).split())  # the console wraps long lines


def _toml(path: Path, url: str, model: str) -> Path:
    path.write_text(f'[roles.answering]\nbackend = "openai"\nbase_url = "{url}"\nmodel = "{model}"\n'
                    'api_key_env = "CONEQSA_RESUME_KEY"\n')
    return path


def _digest(out: Path) -> str | None:
    return json.loads((out / "manifest.json").read_text())["config_digest"]


def test_resume_reruns_the_episodes_of_another_config(tmp_path):
    out = tmp_path / "out"
    server = SymbolicServer()
    with server as url:
        first = _toml(tmp_path / "a.toml", url, "model-a")
        other = _toml(tmp_path / "b.toml", url, "model-b")
        r = _bench(out, "--config", str(first))
        assert r.returncode == 0, r.stderr
        sent, digest_a = server.requests, _digest(out)
        assert sent > 0 and digest_a

        r = _bench(out, "--resume", "--config", str(first))  # the same config: nothing runs again
        assert r.returncode == 0, r.stderr
        assert "1 of 1 episodes already finished" in _said(r)
        assert server.requests == sent and _digest(out) == digest_a

        r = _bench(out, "--resume", "--config", str(other))  # another model: the episode runs again
        assert r.returncode == 0, r.stderr
        assert "0 of 1 episodes already finished; 1 finished with" in _said(r)
        assert server.requests > sent
        digest_b = _digest(out)
        assert digest_b and digest_b != digest_a
        sent = server.requests

        r = _bench(out, "--resume")  # no config at all: symbolic, so again
        assert r.returncode == 0, r.stderr
        assert "0 of 1 episodes already finished" in _said(r)
        assert server.requests == sent and _digest(out) is None
        calls = [json.loads(x)["type"] for x in (out / "logs" / "coneqsa").glob("*.jsonl").__next__().open()]
        assert "model_call" not in calls  # the kept log is the symbolic run's, not a model run's

        r = _bench(out, "--resume", "--config", str(other))
        assert r.returncode == 0 and "0 of 1 episodes already finished" in _said(r)
    for f in out.rglob("*.json*"):
        assert SECRET not in f.read_text()
