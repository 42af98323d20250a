"""``coneqsa live --config FILE``: the file is checked before Redis is touched, and its model-backed
roles are the ones the live agent asks (a loopback chat-completions server sees their requests)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from coneqsa.runtime.redis.testing import LocalRedis, find_redis_server

pytestmark = pytest.mark.slow  # the live agent against model servers


def _live(*args: str, env: dict[str, str] | None = None, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "coneqsa.cli", *args], text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env={**os.environ, **(env or {})}, **kw)


def test_a_bad_config_is_one_line_before_any_connection(tmp_path: Path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[roles.answering]\nbackend = "bogus"\n')
    # port 1: a connection attempt would fail with another error; the config error must come first
    p = _live("live", "--redis", "redis://127.0.0.1:1", "--config", str(bad), "--duration", "1")
    _, err = p.communicate(timeout=120)
    assert p.returncode == 1 and "roles.answering.backend" in err and "Traceback" not in err, err
    assert "127.0.0.1:1" not in err


def test_the_live_agent_asks_the_configured_model_server(tmp_path: Path):
    pytest.importorskip("openai")
    pytest.importorskip("redis", reason="the redis extra is not installed")
    if find_redis_server() is None:
        pytest.skip("redis-server not installed (Debian: apt-get install redis-server)")
    from coneqsa.reasoning.openai.backends import REASONING_ROLES
    from coneqsa.reasoning.openai.testing import SymbolicServer

    srv = LocalRedis(tmp_path / "redis").start()
    model = SymbolicServer()
    procs: list[subprocess.Popen] = []
    try:
        with model as url:
            cfg = tmp_path / "c.toml"
            cfg.write_text("\n".join(f'[roles.{r}]\nbackend = "openai"\nbase_url = "{url}"\nmodel = "m"\n'
                                     for r in REASONING_ROLES))
            env = {"CONEQSA_REDIS": srv.url}
            live = _live("live", "--scene", "2", "--speed", "50", "--duration", "90", "--prefix", "C",
                         "--config", str(cfg), env=env)
            procs.append(live)
            ask = _live("ask", "Is there a sofa in the house?", "--choices", "Yes,No", "--timeout", "80",
                        "--prefix", "C", env=env)
            procs.append(ask)
            out, err = ask.communicate(timeout=100)
            live.send_signal(2)
            live.communicate(timeout=30)
        assert ask.returncode == 0, err
        assert out.splitlines()[0] in ("A: Yes", "B: No"), out  # then its confidence and how it came
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        srv.stop()
    # the question was parsed (parse, urgency) and answered on the model server: at least those requests
    assert model.requests >= 3
