"""coneqsa.toml: the shipped examples load, every bad field is one named line, and --ping reaches a real
loopback HTTP server through the openai client without ever printing the key."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from coneqsa.config import ROLES, ConfigError, load_config, parse_config

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SECRET = "sk-test-Zq81-never-print-me"


def coneqsa(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    full = {k: v for k, v in os.environ.items() if not k.startswith("H3TEST_")}
    full.update(env or {})
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True,
                          env=full, timeout=120)


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "coneqsa.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_empty_config_is_all_symbolic_and_embedded(tmp_path: Path) -> None:
    cfg = load_config(write(tmp_path, ""), environ={})
    assert all(cfg.role(r).backend == "symbolic" for r in ROLES)
    assert (cfg.annotator.kind, cfg.embedder.kind, cfg.environment.kind, cfg.cache.mode) == (
        "simulated", "hashing", "builtin", "off")
    assert cfg.endpoints() == {}


def test_local_openai_example_puts_every_role_on_one_loopback_endpoint() -> None:
    cfg = load_config(EXAMPLES / "local-openai.toml", environ={})
    assert [r for r in ROLES if cfg.role(r).backend == "openai"] == list(ROLES)
    (endpoint, roles), = cfg.endpoints().items()
    assert endpoint[0] == "http://127.0.0.1:8000/v1"
    assert roles == list(ROLES)
    assert (cfg.annotator.kind, cfg.embedder.kind, cfg.environment.kind) == ("simulated", "hashing", "builtin")


def test_paper_stack_example_loads_once_its_files_and_key_exist(tmp_path: Path) -> None:
    shutil.copy(EXAMPLES / "paper-stack.toml", tmp_path / "coneqsa.toml")
    with pytest.raises(ConfigError) as info:
        load_config(tmp_path / "coneqsa.toml", environ={})
    fields = {p.field for p in info.value.problems}
    assert fields == {f"roles.{r}.api_key_env" for r in ROLES} | {
        "annotator.weights", "embedder.checkpoint", "environment.scene_dir"}
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "yolo11x.pt").write_bytes(b"x")
    (tmp_path / "models" / "ViT-L-14-openai.pt").write_bytes(b"x")
    (tmp_path / "data" / "hm3d").mkdir(parents=True)
    with pytest.raises(ConfigError) as info:
        load_config(tmp_path / "coneqsa.toml", environ={"OPENROUTER_API_KEY": SECRET}, installed=lambda _m: False)
    assert {p.field for p in info.value.problems} == {"annotator.kind", "embedder.kind", "environment.kind"}
    assert any("habitat_sim" in str(p) and "conda" in str(p) for p in info.value.problems)
    cfg = load_config(tmp_path / "coneqsa.toml", environ={"OPENROUTER_API_KEY": SECRET}, installed=lambda _m: True)
    assert cfg.annotator.kind == "yolo" and cfg.annotator.weights == tmp_path / "models" / "yolo11x.pt"
    assert cfg.embedder.kind == "clip" and cfg.environment.kind == "habitat"
    assert (cfg.environment.width, cfg.environment.height, cfg.environment.hfov_deg,
            cfg.environment.tilt_deg) == (640, 480, 120, -30)
    models = {cfg.role(r).model for r in ROLES}
    assert any("gpt" in m for m in models) and any("qwen" in m.lower() for m in models)
    assert len(cfg.endpoints()) == 3


def test_every_problem_is_reported_with_its_field() -> None:
    raw = {
        "roles": {
            "parse": {"backend": "openai", "model": "m"},                      # no base_url
            "answering": {"backend": "openai", "base_url": "http://h/v1"},      # no model
            "stopping": {"backend": "openai", "base_url": "http://h/v1", "model": "m", "temperature": 5},
            "finishing": {"backend": "symbolic", "colour": "red"},
        },
        "annotator": {"kind": "yolo"},
        "environment": {"kind": "habitat"},
        "extra": {},
    }
    with pytest.raises(ConfigError) as info:
        parse_config(raw, base_dir=Path("/nonexistent"), environ={})
    lines = {str(p) for p in info.value.problems}
    assert "config: roles.parse.base_url: required for backend 'openai'" in lines
    assert "config: roles.answering.model: required for backend 'openai'" in lines
    assert any(line.startswith("config: roles.stopping.temperature: ") for line in lines)
    assert "config: roles.finishing.colour: unknown field" in lines
    assert any(line.startswith("config: annotator.weights: required") for line in lines)
    assert any(line.startswith("config: environment.scene_dir: required") for line in lines)
    assert any(line.startswith("config: extra: unknown section") for line in lines)
    assert len(lines) == 7


def test_a_pasted_key_in_api_key_env_is_rejected_without_echoing_it() -> None:
    raw = {"roles": {"parse": {"backend": "openai", "base_url": "http://h/v1", "model": "m", "api_key_env": SECRET}}}
    with pytest.raises(ConfigError) as info:
        parse_config(raw, base_dir=Path("."), environ={})
    assert "roles.parse.api_key_env" in str(info.value)
    assert SECRET not in str(info.value)


@pytest.mark.parametrize("url", ["ftp://host/v1", "127.0.0.1:8000/v1", "http:///v1", "http://host:99999/v1"])
def test_bad_urls_are_named(url: str) -> None:
    raw = {"roles": {"parse": {"backend": "openai", "base_url": url, "model": "m"}}}
    with pytest.raises(ConfigError) as info:
        parse_config(raw, base_dir=Path("."), environ={})
    assert [p.field for p in info.value.problems] == ["roles.parse.base_url"]


def test_cli_prints_one_line_per_fault_and_exits_1(tmp_path: Path) -> None:
    path = write(tmp_path, """
[roles.answer]
backend = "openai"

[roles.parse]
backend = "openai"
base_url = "http://127.0.0.1:8000/v1"
model = "m"
api_key_env = "H3TEST_MISSING_KEY"

[roles.stopping]
backend = "openai"
base_url = "localhost:8000"
model = "m"

[roles.captions]
backend = "vllm"
""")
    res = coneqsa("config", "check", str(path))
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr
    problems = [line.strip() for line in res.stderr.splitlines() if line.strip().startswith("- ")]
    assert len(problems) == 4, res.stderr
    joined = "\n".join(problems)
    assert "roles.answer: unknown role" in joined
    assert "roles.parse.api_key_env: environment variable H3TEST_MISSING_KEY is not set" in joined
    assert "roles.stopping.base_url: not an http(s) URL" in joined
    assert "roles.captions.backend: unknown backend 'vllm'" in joined


def test_cli_accepts_a_valid_file(tmp_path: Path) -> None:
    res = coneqsa("config", "check", str(EXAMPLES / "local-openai.toml"))
    assert res.returncode == 0, res.stderr
    assert "valid" in res.stdout and "8 of 8 roles on openai" in res.stdout


def _ping_config(tmp_path: Path, url: str, key_env: str = "H3TEST_KEY") -> Path:
    return write(tmp_path, f"""
[roles.parse]
backend = "openai"
base_url = "{url}"
model = "tiny-model"
api_key_env = "{key_env}"

[roles.answering]
backend = "openai"
base_url = "{url}"
model = "tiny-model"
api_key_env = "{key_env}"
""")


def _completion(model: str) -> dict[str, object]:
    return {"id": "c1", "object": "chat.completion", "created": 0, "model": model,
            "choices": [{"index": 0, "finish_reason": "stop", "message": {"role": "assistant", "content": "OK"}}],
            "usage": {"prompt_tokens": 5, "completion_tokens": 1, "total_tokens": 6}}


@pytest.mark.slow
def test_ping_sends_one_request_per_endpoint_and_hides_the_key(tmp_path: Path, httpserver) -> None:
    pytest.importorskip("openai")
    httpserver.expect_request("/v1/chat/completions", method="POST").respond_with_json(_completion("tiny-model"))
    path = _ping_config(tmp_path, httpserver.url_for("/v1"))
    res = coneqsa("config", "check", str(path), "--ping", env={"H3TEST_KEY": SECRET})
    assert res.returncode == 0, res.stdout + res.stderr
    assert SECRET not in res.stdout + res.stderr
    assert res.stdout.count("ok ") == 1 and "parse, answering" in res.stdout
    (request, _response), = httpserver.log  # two roles, one endpoint: one request
    body = json.loads(request.get_data())
    assert body["model"] == "tiny-model" and body["max_tokens"] == 1
    assert request.headers["Authorization"] == f"Bearer {SECRET}"


@pytest.mark.slow
def test_ping_failure_is_one_line_without_the_key_and_exits_1(tmp_path: Path, httpserver) -> None:
    pytest.importorskip("openai")
    httpserver.expect_request("/v1/chat/completions").respond_with_json(
        {"error": {"message": f"bad key {SECRET}", "type": "auth"}}, status=401)
    path = _ping_config(tmp_path, httpserver.url_for("/v1"))
    res = coneqsa("config", "check", str(path), "--ping", env={"H3TEST_KEY": SECRET})
    assert res.returncode == 1
    assert SECRET not in res.stdout + res.stderr
    fails = [line for line in res.stdout.splitlines() if line.startswith("FAIL")]
    assert len(fails) == 1 and "HTTP 401" in fails[0]
    assert len(httpserver.log) == 1  # no retries on a ping


@pytest.mark.slow
@pytest.mark.parametrize(("content_type", "body", "detail"), [
    ("application/json", "<html>502 Bad Gateway</html>", "the reply is not JSON"),
    ("text/html", "<html>502 Bad Gateway</html>", "the reply is not a chat completion"),
])
def test_ping_of_a_server_that_answers_no_chat_completion_fails_in_one_line(tmp_path: Path, httpserver,
                                                                            content_type, body, detail) -> None:
    pytest.importorskip("openai")
    httpserver.expect_request("/v1/chat/completions").respond_with_data(body, content_type=content_type)
    res = coneqsa("config", "check", str(_ping_config(tmp_path, httpserver.url_for("/v1"))), "--ping",
                  env={"H3TEST_KEY": SECRET})
    assert res.returncode == 1 and "internal error" not in res.stderr, res.stderr
    fails = [line for line in res.stdout.splitlines() if line.startswith("FAIL")]
    assert len(fails) == 1 and detail in fails[0]


@pytest.mark.slow
def test_ping_reports_an_unreachable_server(tmp_path: Path) -> None:
    pytest.importorskip("openai")
    import socket

    with socket.socket() as s:  # a loopback port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = _ping_config(tmp_path, f"http://127.0.0.1:{port}/v1")
    res = coneqsa("config", "check", str(path), "--ping", env={"H3TEST_KEY": SECRET})
    assert res.returncode == 1
    assert "FAIL" in res.stdout and "cannot connect" in res.stdout
