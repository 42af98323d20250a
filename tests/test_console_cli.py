"""`coneqsa console` on the command line: one line without its extra, a clear refusal of contradictory options,
and the README's command serving a built-in house until --duration."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest


def _run(code: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, **kw)


def test_without_the_console_extra_it_is_one_line_naming_it():
    lazy = _run("import sys, coneqsa.cli\n"
                "assert not {'starlette', 'uvicorn', 'sse_starlette', 'coneqsa.console'} & set(sys.modules)")
    assert lazy.returncode == 0, lazy.stderr  # the command line does not import the console until it runs
    r = _run("import sys; sys.modules['sse_starlette'] = None\n"
             "from coneqsa.cli import main; main(['console'])")
    assert r.returncode == 1, r.stderr
    assert r.stderr.strip().splitlines() == [
        "error: the web console backend needs the 'console' extra (sse_starlette not installed): "
        "pip install 'coneqsa[console]'"]


def test_house_and_redis_together_are_refused_and_a_bad_token_is_named():
    r = _run("from coneqsa.cli import main; main(['console', '--house', '2', '--redis', 'redis://u:pw@127.0.0.1:1'])")
    assert r.returncode == 1 and "give one of them" in r.stderr and "pw" not in r.stderr, r.stderr
    r = _run("from coneqsa.cli import main; main(['console', '--port', '0', '--duration', '0'])",
             env={**os.environ, "CONEQSA_CONSOLE_TOKEN": "short"})
    assert r.returncode == 1 and "CONEQSA_CONSOLE_TOKEN: token: at least 16" in r.stderr, r.stderr


@pytest.mark.slow  # builds the agent and serves for a few seconds
def test_the_readme_command_serves_a_built_in_house_and_stops_on_ctrl_c():
    httpx = pytest.importorskip("httpx", reason="the test extra is not installed")
    p = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "console", "--house", "1", "--port", "0",
                          "--duration", "30"], text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         env={k: v for k, v in os.environ.items()
                              if k not in ("CONEQSA_REDIS", "CONEQSA_CONSOLE_TOKEN")})
    try:
        head = p.stderr.readline() + p.stderr.readline()
        m = re.search(r"open (http://127\.0\.0\.1:(\d+))/#token=(\S{16,})", head)
        assert m and "built-in house 1 explored by coneqsa" in head, head
        state = httpx.get(f"{m.group(1)}/api/state", timeout=10).json()
        assert state["house"]["seed"] == 1 and state["house"]["source"] == "the agent in this process"
        assert httpx.post(f"{m.group(1)}/api/ask", json={"text": "Is it on?", "choices": ["Yes", "No"]},
                          headers={"x-coneqsa-token": m.group(3)}).status_code == 202
        p.send_signal(2)
        _out, err = p.communicate(timeout=30)
        assert p.returncode == 0 and "console: stopped" in err, err
    finally:
        if p.poll() is None:
            p.kill()
