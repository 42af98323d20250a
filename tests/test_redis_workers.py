"""`coneqsa bench --executor workers` with two `coneqsa worker` processes equals the local bench, even when
one worker is killed mid-episode (its episode is reclaimed and run again)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coneqsa.runtime.redis.testing import LocalRedis

pytestmark = pytest.mark.slow  # Redis workers in subprocesses


def _files(d: Path) -> dict[Path, bytes | dict]:
    """Every output file's bytes; an episode record (``episodes/``) as JSON without its measured wall time."""
    out: dict[Path, bytes | dict] = {}
    for p in sorted(d.rglob("*")):
        if p.is_file() and p.parent.parent.name == "episodes":
            rec = json.loads(p.read_text())
            rec.pop("wall_s")
            out[p.relative_to(d)] = rec
        elif p.is_file():
            out[p.relative_to(d)] = p.read_bytes()
    return out


def test_two_workers_one_killed_mid_episode_give_the_local_bench(tmp_path, redis_server_binary):
    from coneqsa.runtime.redis import connect

    srv = LocalRedis(tmp_path / "redis").start()
    env = {**os.environ, "CONEQSA_REDIS": srv.url}
    cli = [sys.executable, "-m", "coneqsa.cli"]
    args = ["-q", "bench", "--scenes", "2", "--methods", "coneqsa,memory-eqa"]
    workers = [subprocess.Popen([*cli, "worker", "--claim-idle-ms", "1500"], env=env, stderr=subprocess.DEVNULL)
               for _ in range(2)]
    try:
        bench = subprocess.Popen([*cli, *args, "--executor", "workers", "--out", str(tmp_path / "w")], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        client = connect(srv.url)
        victim = None
        deadline = time.monotonic() + 90
        while victim is None and time.monotonic() < deadline and bench.poll() is None:
            if client.exists("coneqsa:jobs") and client.xlen("coneqsa:run:r1:results") < 4:
                busy = [c for c in client.xinfo_consumers("coneqsa:jobs", "workers") if c["pending"] > 0]
                if busy:
                    pid = int(busy[0]["name"].decode().rsplit("-", 1)[1])
                    victim = next(w for w in workers if w.pid == pid)
            time.sleep(0.05)
        assert victim is not None, "no worker was seen mid-episode"
        os.kill(victim.pid, signal.SIGKILL)
        _, err = bench.communicate(timeout=180)
        assert bench.returncode == 0, err
        subprocess.run([*cli, *args, "--out", str(tmp_path / "local")], check=True, env={
            k: v for k, v in env.items() if k != "CONEQSA_REDIS"}, stdout=subprocess.DEVNULL)
    finally:
        for w in workers:
            if w.poll() is None:
                w.send_signal(signal.SIGTERM)
        for w in workers:
            try:
                w.wait(timeout=20)
            except subprocess.TimeoutExpired:
                w.kill()
        srv.stop()
    local, remote = _files(tmp_path / "local"), _files(tmp_path / "w")
    assert Path("summary.json") in local and local.keys() == remote.keys()
    assert [f for f in local if local[f] != remote[f]] == []
