"""The Redis password is never printed nor written: every output (stdout, stderr, the files of the output
folder, the worker's log) of an interrupted, a resumed and a failed bench over a password-protected
redis-server is searched for it. ``redact`` itself is checked on the URL forms that once leaked."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coneqsa.runtime.redis._client import redact
from coneqsa.runtime.redis.testing import LocalRedis, free_port

PASSWORD = "pw-Zq8vX3kLm"  # distinctive, so that finding it anywhere can only be a leak


@pytest.mark.parametrize("url", [
    f"redis://default:{PASSWORD}@127.0.0.1:6379/0",
    f"redis://:{PASSWORD}@127.0.0.1/0",
    f"redis://default:{PASSWORD}@127.0.0.1:notaport/0",  # urlsplit parses it; .port raises
    f"redis://127.0.0.1:6379/0?password={PASSWORD}",  # refused by connect, whose error shows the URL
    f"rediss://u:{PASSWORD}@h:1/0?ssl_cert_reqs=none&password={PASSWORD}",
])
def test_redact_hides_the_password_of_every_form(url):
    shown = redact(url)
    assert PASSWORD not in shown and "***" in shown


def test_redact_leaves_a_url_without_a_password_alone():
    assert redact("redis://127.0.0.1:6379/0") == "redis://127.0.0.1:6379/0"
    assert redact("redis://alice@127.0.0.1:6379/0") == "redis://alice@127.0.0.1:6379/0"


def default_sigint() -> None:
    """In the child before exec: Ctrl-C's default action, as a shell gives it, whatever this process inherited
    (a Python started with SIGINT ignored keeps ignoring it and never raises KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli(*args: str, env: dict[str, str] | None = None, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "coneqsa.cli", *args], text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env={**os.environ, **(env or {})}, **kw)


def _folder_text(folder: Path) -> str:
    return "".join(p.read_text(errors="replace") for p in sorted(folder.rglob("*")) if p.is_file())


@pytest.mark.slow
@pytest.mark.serial
def test_no_output_of_an_interrupted_resumed_or_failed_run_shows_the_password(tmp_path, redis_server_binary):
    data = tmp_path / "four.json"
    gen = subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "generate", "--scenes", "4", "--seed", "1",
                          "--out", str(data)], capture_output=True, text=True, timeout=300)
    assert gen.returncode == 0, gen.stderr
    srv = LocalRedis(tmp_path / "redis", password=PASSWORD).start()
    url, out = srv.url, tmp_path / "b"
    assert PASSWORD in url
    bench = ["bench", "--dataset", str(data), "--methods", "coneqsa,explore-eqa", "--out", str(out),
             "--executor", "workers", "--redis", url]  # on the command line: the hint repeats it
    outputs: dict[str, str] = {}
    worker = _cli("worker", "--claim-idle-ms", "2000", env={"CONEQSA_REDIS": url})
    try:
        proc = _cli(*bench, preexec_fn=default_sigint)
        deadline = time.monotonic() + 300
        while not list(out.glob("episodes/*/*.json")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        so, se = proc.communicate(timeout=120)
        assert proc.returncode == 130, se
        hint = " ".join(se.split())
        assert "resume with: coneqsa bench" in hint and "--resume" in hint and "default:***@" in hint, se
        outputs["interrupted"] = so + se + _folder_text(out)

        resumed = _cli(*bench, "--resume")
        so, se = resumed.communicate(timeout=300)
        assert resumed.returncode == 0, se
        assert (out / "summary.json").exists()
        outputs["resumed"] = so + se + _folder_text(out)

        wrong = url.replace(PASSWORD, PASSWORD[::-1])
        nobody = f"redis://default:{PASSWORD}@127.0.0.1:{free_port()}/0"
        query = f"redis://127.0.0.1:{srv.port}/0?password={PASSWORD}"
        for name, bad, shown in (("wrong password", wrong, "refused the credentials"),
                                 ("no server", nobody, "cannot reach Redis"),
                                 ("password in the query", query, "unknown query parameter")):
            failed = _cli(*[a if a != url else bad for a in bench], "--force")
            so, se = failed.communicate(timeout=300)
            assert failed.returncode == 1 and shown in " ".join(se.split()), (name, se)
            outputs[name] = so + se + _folder_text(out)
            if name == "wrong password":
                assert PASSWORD[::-1] not in outputs[name], name
    finally:
        worker.send_signal(signal.SIGTERM)
        try:
            _, werr = worker.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            worker.kill()
            _, werr = worker.communicate()
        srv.stop()
    outputs["worker"] = werr
    assert re.search(r"worker: serving on redis://default:\*\*\*@", werr), werr
    leaked = [name for name, text in outputs.items() if PASSWORD in text]
    assert not leaked, leaked


def test_the_resume_hint_redacts_both_spellings_of_the_option(monkeypatch):
    from coneqsa.cli import bench
    from coneqsa.cli.console import STATE

    url = f"redis://default:{PASSWORD}@127.0.0.1:6379/0"
    for argv in (("bench", "--redis", url), ("bench", f"--redis={url}")):
        monkeypatch.setattr(STATE, "argv", argv)
        hint = bench._resume_hint()
        assert PASSWORD not in hint and "default:***@127.0.0.1:6379/0" in hint and "--resume" in hint, hint
    monkeypatch.setattr(STATE, "argv", ("bench", "--redis", "redis://127.0.0.1:6379/0"))
    assert bench._resume_hint() == "coneqsa bench --redis redis://127.0.0.1:6379/0 --resume"
