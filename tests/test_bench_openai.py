"""``coneqsa bench --config``: every reasoning role on a loopback chat-completions server.

A server that delegates to the symbolic reasoner must give the embedded bench's answers; a server
that answers every request with HTTP 500 must still give an answer to every question, through the
symbolic fallback, and the summary must count the fallbacks.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("openai")

from coneqsa.reasoning.openai.backends import REASONING_ROLES
from coneqsa.reasoning.openai.breaker import CIRCUIT_OPEN
from coneqsa.reasoning.openai.schemas import COMBINED_PARTS
from coneqsa.reasoning.openai.testing import SymbolicServer

pytestmark = pytest.mark.slow  # benches against model servers

METHODS = "coneqsa,explore-eqa"


def _bench(out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", "--quiet", "bench", "--methods", METHODS,
                           "--scenes", "3", "--out", str(out), *extra], capture_output=True, text=True, timeout=600)


def _toml(path: Path, url: str, max_retries: int) -> Path:
    lines = []
    for role in (*REASONING_ROLES, "captions"):
        lines += [f"[roles.{role}]", 'backend = "openai"', f'base_url = "{url}"', 'model = "test-model"',
                  f"max_retries = {max_retries}", ""]
    path.write_text("\n".join(lines))
    return path


def _answers(out: Path) -> list[tuple[str, str, str]]:
    with (out / "questions.csv").open() as fh:
        return [(r["method"], r["qid"], r["answer"]) for r in csv.DictReader(fh)]


@pytest.fixture(scope="module")
def embedded_bench(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("embedded")
    r = _bench(out)
    assert r.returncode == 0, r.stderr
    return out


def test_bench_on_a_delegating_server_matches_the_embedded_bench(tmp_path, embedded_bench):
    with SymbolicServer() as url:
        r = _bench(tmp_path / "out", "--config", str(_toml(tmp_path / "c.toml", url, 2)))
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    assert _answers(out) == _answers(embedded_bench)
    summary = json.loads((out / "summary.json").read_text())
    base = json.loads((embedded_bench / "summary.json").read_text())
    assert all("model_calls" not in row for row in base.values())  # no model-call costs without models
    for name in METHODS.split(","):
        costs = summary[name]["model_calls"]
        assert costs["fallbacks"] == 0 and costs["faults"] == {}
        assert costs["model_calls"] == costs["requests_sent"] > 0
        assert costs["prompt_tokens"] > 0 and costs["completion_tokens"] > 0 and costs["latency_s"] > 0
        assert costs["model_calls_per_step"] == round(costs["model_calls"] / costs["steps"], 3)
        # every role on one model: the combined requests serve parse+urgency+dependencies, stop+re-check
        assert set(costs["calls_by_role"]) <= set(REASONING_ROLES) | set(COMBINED_PARTS)
        assert not {"parse", "urgency", "dependencies"} & set(costs["calls_by_role"])
        metrics = {k: v for k, v in summary[name].items() if k not in ("model_calls", "calls_per_step")}
        assert metrics == {k: v for k, v in base[name].items() if k != "calls_per_step"}
        per_step = summary[name]["calls_per_step"]
        base_step = base[name]["calls_per_step"]
        kept = ("assess", "reused:", "calls", "model_")
        # the same parse and advise calls, each now one model call
        assert {k: v for k, v in per_step.items() if not k.startswith(kept)} == \
            {k: v for k, v in base_step.items() if not k.startswith(kept)}
        # an assessment the Stopping or Finishing Module has just made of the same question and snapshot
        # on the same model is reused: every answer follows one, so the Answering Module asks nothing
        assert "answering" not in costs["calls_by_role"] and per_step["reused:answering"] > 0
        assert per_step["calls"] < base_step["calls"]


def test_bench_on_a_server_that_always_fails_answers_every_question(tmp_path, embedded_bench):
    with SymbolicServer(fail_status=500) as url:
        r = _bench(tmp_path / "out", "--config", str(_toml(tmp_path / "c.toml", url, 0)))
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    answers = _answers(out)
    assert len(answers) == len(_answers(embedded_bench)) and all(a in "ABCD" and a for _, _, a in answers)
    assert answers == _answers(embedded_bench)  # every call fell back to the symbolic reasoner
    summary = json.loads((out / "summary.json").read_text())
    refused = 0
    for name in METHODS.split(","):
        costs = summary[name]["model_calls"]
        assert costs["fallbacks"] == costs["model_calls"] > 0
        reasons = costs["fallback_reasons"]
        assert set(reasons) <= {"500", CIRCUIT_OPEN} and sum(reasons.values()) == costs["fallbacks"]
        assert costs["requests_sent"] == reasons.get("500", 0)  # no retries: one request per call that tried
        refused += reasons.get(CIRCUIT_OPEN, 0)
    assert refused > 0  # the server's circuit opened: most calls fell back without a request


def test_a_bad_config_is_a_short_error_naming_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[roles.answering]\nbackend = "bogus"\n')
    r = _bench(tmp_path / "out", "--config", str(bad))
    assert r.returncode == 1
    assert "roles.answering.backend" in r.stderr and "Traceback" not in r.stderr
    nokey = tmp_path / "nokey.toml"
    nokey.write_text('[roles.answering]\nbackend = "openai"\nbase_url = "http://127.0.0.1:9/v1"\nmodel = "m"\n'
                     'api_key_env = "CONEQSA_SURELY_UNSET_KEY"\n')
    r = _bench(tmp_path / "out", "--config", str(nokey))
    assert r.returncode == 1 and "CONEQSA_SURELY_UNSET_KEY" in r.stderr and "Traceback" not in r.stderr
