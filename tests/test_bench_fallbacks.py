"""A run whose model calls fell back says so: a warning line on stderr (even with --quiet) with the
counts and reasons, ``fallback_rate`` in summary.json, and ``--max-fallback-rate`` to make it an error.

Each command runs as a user runs it (a subprocess) against a loopback server (pytest-httpserver).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("openai")
pytest.importorskip("pytest_httpserver")

from werkzeug import Request, Response

from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.io import save_dataset
from coneqsa.reasoning.openai.backends import REASONING_ROLES
from coneqsa.reasoning.openai.testing import symbolic_completion

pytestmark = pytest.mark.slow  # benches against model servers, in subprocesses

PATH = "/v1/chat/completions"
WARNING = "model calls fell back to the symbolic reasoner"


def _coneqsa(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", "--quiet", *args], capture_output=True, text=True,
                          timeout=600)


def _bench(out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return _coneqsa("bench", "--methods", "coneqsa", "--scenes", "1", "--out", str(out), *extra)


def _toml(path: Path, url: str) -> Path:
    lines = []
    for role in REASONING_ROLES:
        lines += [f"[roles.{role}]", 'backend = "openai"', f'base_url = "{url}"', 'model = "m"', "max_retries = 0", ""]
    path.write_text("\n".join(lines))
    return path


def _not_json(httpserver) -> str:
    httpserver.expect_request(PATH).respond_with_data("<html><body>502 Bad Gateway</body></html>",
                                                      content_type="application/json")
    return httpserver.url_for("/v1")


def _costs(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())["coneqsa"]["model_calls"]


def test_a_bench_whose_calls_fell_back_warns_with_the_counts_even_when_quiet(httpserver, tmp_path):
    r = _bench(tmp_path / "out", "--config", str(_toml(tmp_path / "c.toml", _not_json(httpserver))))
    assert r.returncode == 0, r.stderr  # (the bench used to end in "internal error: JSONDecodeError")
    costs = _costs(tmp_path / "out")
    assert costs["fallbacks"] == costs["model_calls"] > 0 and costs["fallback_rate"] == 1.0
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(costs["fallback_reasons"].items(), key=lambda kv: -kv[1]))
    line = f"warning: {costs['fallbacks']} of {costs['model_calls']} {WARNING} ({reasons})"
    assert line in r.stderr.splitlines()[0] and len(r.stderr.splitlines()) == 1
    assert set(costs["fallback_reasons"]) == {"malformed", "circuit-open"}


def test_max_fallback_rate_makes_fallbacks_an_error_after_writing_the_outputs(httpserver, tmp_path):
    cfg = str(_toml(tmp_path / "c.toml", _not_json(httpserver)))
    r = _bench(tmp_path / "out", "--config", cfg, "--max-fallback-rate", "0.5")
    assert r.returncode == 1
    assert "error: --max-fallback-rate 0.5: " in r.stderr and WARNING in r.stderr and "Traceback" not in r.stderr
    assert _costs(tmp_path / "out")["fallback_rate"] == 1.0  # written before the verdict


def test_coneqsa_run_warns_and_fails_the_same_way(httpserver, tmp_path):
    data = tmp_path / "data.json"
    save_dataset(generate_dataset("test", 1, 0), data)
    cfg = str(_toml(tmp_path / "c.toml", _not_json(httpserver)))
    r = _coneqsa("run", "-d", str(data), "-m", "coneqsa", "--out", str(tmp_path / "out"), "--config", cfg,
                 "--max-fallback-rate", "0")
    assert r.returncode == 1 and WARNING in r.stderr and "error: --max-fallback-rate 0: " in r.stderr


def test_a_run_that_asked_its_models_neither_warns_nor_fails(httpserver, tmp_path):
    def delegate(request: Request) -> Response:
        return Response(json.dumps(symbolic_completion(request.get_json())), content_type="application/json")

    httpserver.expect_request(PATH).respond_with_handler(delegate)
    cfg = str(_toml(tmp_path / "c.toml", httpserver.url_for("/v1")))
    r = _bench(tmp_path / "out", "--config", cfg, "--max-fallback-rate", "0")
    assert r.returncode == 0, r.stderr
    assert r.stderr == "" and _costs(tmp_path / "out")["fallback_rate"] == 0.0


def test_max_fallback_rate_without_a_config_is_refused_before_any_work(tmp_path):
    r = _bench(tmp_path / "out", "--max-fallback-rate", "0")
    assert r.returncode == 1 and "--max-fallback-rate" in r.stderr and "--config" in r.stderr
    assert not (tmp_path / "out").exists()
    r = _bench(tmp_path / "out", "--max-fallback-rate", "1.5")
    assert r.returncode == 2 and "--max-fallback-rate" in r.stderr
